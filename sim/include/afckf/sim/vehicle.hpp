#pragma once
// The quadcopter: a Parrot Bebop 2 as modelled by Sun et al. (open-source model
// SihaoSun/INDI_Quadrotor_FTC, Bebop2Model/: `Bebop2_guido_parameters.mat`, `simParams.m`,
// `simpleAeroModel.m`; numbers collected in sim/README.md).
//
// Body frame FLU (x forward, y left, z up). Rotor layout, seen from above:
//
//        front (+x)
//     1 (CCW)   2 (CW)          1: (+x, +y)   2: (+x, −y)
//          \   /                3: (−x, −y)   4: (−x, +y)
//           [ ]                 CCW = spins about +z_B (spin sign +1): its air drag
//          /   \                pushes the body about −z_B.
//     4 (CW)    3 (CCW)
//
// Rotor i produces thrust T_i = k_f Ω_i² along +z_B at (x_i, y_i, 0), reaction torque
// −s_i k_τ Ω_i² about z_B, and carries axial angular momentum s_i I_p Ω_i. Each speed
// follows a first-order lag towards its command, with a slew-rate limit and speed limits.
// A failed rotor has lost its propeller: no thrust, no drag torque, no momentum.

#include <array>
#include <string>

#include <Eigen/Core>

#include "afckf/core/rotation.hpp"
#include "afckf/sim/rigid_body.hpp"

namespace afckf::sim {

inline constexpr int kRotorCount = 4;

struct VehicleParams {
  /// Mass of the flying vehicle, kg. 0.374 from Sun's Bebop 2 model (sim/README.md).
  double mass_kg = 0.374;
  /// Inertia about the CoM, kg·m², from the same model. The product term is entered as the
  /// tensor element J_xz = J_zx (its sign depends on the source's body frame; at 2 % of
  /// J_zz it hardly matters).
  double inertia_xx_kg_m2 = 1.4476e-3;
  double inertia_yy_kg_m2 = 1.2554e-3;
  double inertia_zz_kg_m2 = 2.5203e-3;
  double inertia_xz_kg_m2 = 2.30e-5;
  /// Rotor hub offsets from the CoM, m: x = ±0.0875, y = ±0.115 (rectangular frame).
  double rotor_arm_x_m = 0.0875;
  double rotor_arm_y_m = 0.115;
  /// Axial inertia of one propeller (+ motor bell), kg·m²: 8e-6 (Sun's model). Its
  /// transverse inertia (4.2e-6) is part of the body inertia above.
  double propeller_inertia_kg_m2 = 8e-6;
  /// Thrust coefficient k_f, N/(rad/s)²: 1.9035e-6 (`simParams.m`).
  double thrust_coefficient = 1.9035e-6;
  /// Drag-torque coefficient k_τ, N·m/(rad/s)²: 1.92e-8 (`simParams.m`).
  double torque_coefficient = 1.92e-8;
  /// Rotor speed limits, rad/s: 0–1200 (Sun's model).
  double rotor_speed_min_rad_s = 0.0;
  double rotor_speed_max_rad_s = 1200.0;
  /// First-order motor time constant, s: 1/30 (Sun's model).
  double rotor_time_constant_s = 1.0 / 30.0;
  /// Slew-rate limit of the rotor speed, rad/s²: 5e4 (Sun's model).
  double rotor_acceleration_max_rad_s2 = 5e4;
  /// Body rotational drag τ = −c ∘ ω ∘ |ω|, N·m·s² per axis. Roll/pitch 5e-5 as in
  /// `simpleAeroModel.m`. Yaw: Sun's model has 1e-4, which with the damaged-rotor drag
  /// balance gives 19.2 rad/s; the paper's flight spun at about 15.5 rad/s, which needs
  /// about 1.5e-4 (sim/README.md: c_z = k_τ/k_f·m g / r² at ρ = 0). We take 1.5e-4 so
  /// the simulated damaged flight spins like the paper's.
  double body_drag_roll = 5e-5;
  double body_drag_pitch = 5e-5;
  double body_drag_yaw = 1.5e-4;
  /// Translational (rotor + fuselage) drag, linear in the air-relative velocity, N·s/m.
  /// Not in the sources; 0.1 is the order of the rotor drag of a sub-kilogram quadcopter.
  /// It only matters for wind gusts and fast translations.
  double translational_drag_n_s_m = 0.1;
  /// Gravitational acceleration, m/s² (standard gravity).
  double gravity_m_s2 = kStandardGravity;

  /// Empty, or the first offending field.
  std::string validate() const;
};

/// Constants derived once from VehicleParams.
struct VehicleModel {
  explicit VehicleModel(const VehicleParams& params);

  VehicleParams params;
  Mat3 inertia = Mat3::Identity();
  Mat3 inertia_inverse = Mat3::Identity();
  std::array<Vec3, kRotorCount> rotor_position_m{};  ///< hub positions, body frame
  std::array<double, kRotorCount> spin_sign{};       ///< +1 CCW about z_B, −1 CW
  double thrust_max_n = 0.0;                         ///< per rotor, at the speed limit
  Vec3 body_drag = Vec3::Zero();
};

/// Everything that is integrated: rigid body (13) + rotor speeds (4) + rotor angles (4).
using VehicleVector = Eigen::Matrix<double, 21, 1>;

struct VehicleInputs {
  std::array<double, kRotorCount> rotor_speed_command_rad_s{};  ///< held over the step
  std::array<bool, kRotorCount> rotor_alive{true, true, true, true};
  Vec3 wind_enu_m_s = Vec3::Zero();  ///< air velocity, ENU
};

/// Forces and accelerations at a state (for the sensors and the controllers).
struct VehicleLoads {
  Vec3 acceleration_enu_m_s2 = Vec3::Zero();        ///< v̇ of the CoM
  Vec3 angular_acceleration_rad_s2 = Vec3::Zero();  ///< ω̇, body
  Vec3 specific_force_body_m_s2 = Vec3::Zero();     ///< (F − m g)/m in body axes at the CoM
  double total_thrust_n = 0.0;
  Vec3 torque_body_n_m = Vec3::Zero();      ///< rotor + drag torque (no gyroscopic)
  Vec3 rotor_momentum_body = Vec3::Zero();  ///< h = Σ s_i I_p Ω_i ẑ
};

// Layout of VehicleVector.
inline constexpr int kPos = 0, kVel = 3, kQuat = 6, kRate = 10, kRotorSpeed = 13, kRotorAngle = 17;

/// Speed derivative of each rotor: first-order lag, slew-rate limited; 0 when dead.
double rotor_speed_rate(const VehicleModel& model, double speed, double command, bool alive);

/// ẋ and the loads at x.
VehicleVector vehicle_derivative(const VehicleModel& model, const VehicleVector& x, const VehicleInputs& in,
                                 VehicleLoads* loads = nullptr);

/// One RK4 step, quaternion renormalised, rotor speeds clamped to their limits.
VehicleVector vehicle_rk4_step(const VehicleModel& model, const VehicleVector& x, const VehicleInputs& in, double dt);

/// Hover state at `position` with attitude `attitude`: rotor speeds of a level hover.
VehicleVector hover_state(const VehicleModel& model, const Vec3& position, const Quat& attitude);

inline Quat vehicle_attitude(const VehicleVector& x) {
  return Quat(x[kQuat], x[kQuat + 1], x[kQuat + 2], x[kQuat + 3]);
}

/// Relaxed hover of the vehicle with rotor `failed` (0-based) lost (Mueller & D'Andrea,
/// ICRA 2014): constant body rate ω = r n parallel to gravity, the diagonal pair (the two
/// rotors adjacent to the failed one) at equal thrust T, the rotor opposite the failed one
/// at ρ·T. Solved by Newton's method on the full model (torque balance with body drag,
/// gyroscopic terms of body and propellers, and the vertical force balance).
struct RelaxedHover {
  bool converged = false;
  Vec3 primary_axis_body = Vec3::UnitZ();  ///< n, unit, body frame
  double yaw_rate_rad_s = 0.0;             ///< r (signed, about n)
  double pair_thrust_n = 0.0;              ///< thrust of each rotor of the diagonal pair
  double opposite_thrust_n = 0.0;          ///< ρ · pair_thrust_n
  double tilt_rad = 0.0;                   ///< angle between n and z_B
  int failed_rotor = 0;                    ///< 0-based
  int opposite_rotor = 0;                  ///< 0-based
};
RelaxedHover solve_relaxed_hover(const VehicleModel& model, int failed_rotor, double rho);

/// Motor electrical current of one rotor, A: mechanical power k_τ Ω³ over efficiency and
/// battery voltage.
double motor_current_a(const VehicleModel& model, double rotor_speed_rad_s, double efficiency,
                       double battery_voltage_v);

}  // namespace afckf::sim
