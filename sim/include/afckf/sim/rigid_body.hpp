#pragma once
// Rigid-body dynamics and the fixed-step RK4 integrator of the simulator.
//
// State: position and velocity of the centre of mass in ENU (m, m/s), attitude q (body →
// ENU, Hamilton, the project convention of core/rotation.hpp) and the body angular rate ω
// (body frame, rad/s). The body frame of the vehicle is FLU (x forward, y left, z up), so
// the thrust points along +z_B and a level vehicle at rest feels +g on z_B.
//
// Equations (Newton–Euler with an internal angular momentum h, e.g. spinning propellers):
//   ṗ = v,   m v̇ = F_E,   q̇ = ½ q ⊗ [0, ω],
//   J ω̇ = τ_B − ω × (J ω + h) − ḣ            (h, ḣ in body axes)
// Exposed as free functions so the tests can check conservation laws on the bare integrator.

#include <Eigen/Core>

#include "afckf/core/rotation.hpp"

namespace afckf::sim {

/// Flat rigid-body state x = [p(3), v(3), q_wxyz(4), ω(3)], the layout RK4 works on.
using RigidBodyVector = Eigen::Matrix<double, 13, 1>;

struct RigidBodyState {
  Vec3 position_m = Vec3::Zero();    ///< centre of mass, ENU, m
  Vec3 velocity_m_s = Vec3::Zero();  ///< centre of mass, ENU, m/s
  Quat attitude = Quat::Identity();  ///< body → ENU
  Vec3 rate_rad_s = Vec3::Zero();    ///< body angular rate, body axes, rad/s
};

RigidBodyVector to_vector(const RigidBodyState& s);
RigidBodyState from_vector(const RigidBodyVector& x);

struct RigidBodyParams {
  double mass_kg = 1.0;
  Mat3 inertia_kg_m2 = Mat3::Identity();  ///< J about the centre of mass, body axes
};

/// Loads applied over one step (held constant across the RK4 stages).
struct RigidBodyLoads {
  Vec3 force_enu_n = Vec3::Zero();                  ///< total external force incl. gravity, ENU, N
  Vec3 torque_body_n_m = Vec3::Zero();              ///< total external torque about the CoM, body, N·m
  Vec3 internal_momentum_body = Vec3::Zero();       ///< h: angular momentum of internal rotors, N·m·s
  Vec3 internal_momentum_rate_body = Vec3::Zero();  ///< ḣ, N·m
};

/// q̇ = ½ q ⊗ [0, ω] as a [w, x, y, z] vector (q given as a [w, x, y, z] vector).
inline Vec4 quaternion_rate(const Vec4& q_wxyz, const Vec3& rate_body) {
  const double w = q_wxyz[0], x = q_wxyz[1], y = q_wxyz[2], z = q_wxyz[3];
  const double p = rate_body.x(), q = rate_body.y(), r = rate_body.z();
  return 0.5 * Vec4(-x * p - y * q - z * r, w * p + y * r - z * q, w * q - x * r + z * p, w * r + x * q - y * p);
}

/// Body angular acceleration from the Euler equation J ω̇ = τ − ω×(Jω + h) − ḣ.
inline Vec3 angular_acceleration(const Mat3& inertia, const Mat3& inertia_inverse, const Vec3& rate, const Vec3& torque,
                                 const Vec3& h, const Vec3& h_rate) {
  return inertia_inverse * (torque - rate.cross(inertia * rate + h) - h_rate);
}

/// ẋ of the bare rigid body.
RigidBodyVector rigid_body_derivative(const RigidBodyVector& x, const RigidBodyParams& body,
                                      const Mat3& inertia_inverse, const RigidBodyLoads& loads);

/// One classical fourth-order Runge–Kutta step of ẋ = f(x) (f autonomous over the step:
/// inputs are held, zero-order hold, which is what a digital controller does).
template <class Vector, class Derivative>
Vector rk4_step(const Vector& x, double dt, Derivative&& f) {
  const Vector k1 = f(x);
  const Vector k2 = f(Vector(x + (0.5 * dt) * k1));
  const Vector k3 = f(Vector(x + (0.5 * dt) * k2));
  const Vector k4 = f(Vector(x + dt * k3));
  return x + (dt / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
}

/// One RK4 step of the bare rigid body; the quaternion is renormalised after the step
/// (RK4 does not preserve |q| = 1 exactly; the projection is the usual remedy).
RigidBodyState rigid_body_rk4_step(const RigidBodyState& s, const RigidBodyParams& body, const RigidBodyLoads& loads,
                                   double dt);

/// Kinetic energy of rotation ½ ωᵀJω, J.
double rotational_energy(const RigidBodyState& s, const RigidBodyParams& body);
/// Angular momentum about the CoM in ENU, R J ω, N·m·s (constant when torque-free).
Vec3 angular_momentum_enu(const RigidBodyState& s, const RigidBodyParams& body);

}  // namespace afckf::sim
