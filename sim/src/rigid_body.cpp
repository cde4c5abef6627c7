#include "afckf/sim/rigid_body.hpp"

namespace afckf::sim {

RigidBodyVector to_vector(const RigidBodyState& s) {
  RigidBodyVector x;
  x.segment<3>(0) = s.position_m;
  x.segment<3>(3) = s.velocity_m_s;
  x.segment<4>(6) = to_wxyz(s.attitude);
  x.segment<3>(10) = s.rate_rad_s;
  return x;
}

RigidBodyState from_vector(const RigidBodyVector& x) {
  RigidBodyState s;
  s.position_m = x.segment<3>(0);
  s.velocity_m_s = x.segment<3>(3);
  s.attitude = from_wxyz(x.segment<4>(6));
  s.rate_rad_s = x.segment<3>(10);
  return s;
}

RigidBodyVector rigid_body_derivative(const RigidBodyVector& x, const RigidBodyParams& body,
                                      const Mat3& inertia_inverse, const RigidBodyLoads& loads) {
  RigidBodyVector dx;
  const Vec3 rate = x.segment<3>(10);
  dx.segment<3>(0) = x.segment<3>(3);
  dx.segment<3>(3) = loads.force_enu_n / body.mass_kg;
  dx.segment<4>(6) = quaternion_rate(x.segment<4>(6), rate);
  dx.segment<3>(10) = angular_acceleration(body.inertia_kg_m2, inertia_inverse, rate, loads.torque_body_n_m,
                                           loads.internal_momentum_body, loads.internal_momentum_rate_body);
  return dx;
}

RigidBodyState rigid_body_rk4_step(const RigidBodyState& s, const RigidBodyParams& body, const RigidBodyLoads& loads,
                                   double dt) {
  const Mat3 inertia_inverse = body.inertia_kg_m2.inverse();
  RigidBodyVector x = rk4_step(to_vector(s), dt, [&](const RigidBodyVector& y) {
    return rigid_body_derivative(y, body, inertia_inverse, loads);
  });
  x.segment<4>(6).normalize();
  return from_vector(x);
}

double rotational_energy(const RigidBodyState& s, const RigidBodyParams& body) {
  return 0.5 * s.rate_rad_s.dot(body.inertia_kg_m2 * s.rate_rad_s);
}

Vec3 angular_momentum_enu(const RigidBodyState& s, const RigidBodyParams& body) {
  return rotate_body_to_earth(s.attitude, body.inertia_kg_m2 * s.rate_rad_s);
}

}  // namespace afckf::sim
