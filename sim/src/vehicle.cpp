#include "afckf/sim/vehicle.hpp"

#include <algorithm>
#include <cmath>

#include <Eigen/LU>

namespace afckf::sim {

std::string VehicleParams::validate() const {
  auto positive = [](double v) { return std::isfinite(v) && v > 0.0; };
  if (!positive(mass_kg)) return "mass_kg must be > 0";
  if (!positive(inertia_xx_kg_m2) || !positive(inertia_yy_kg_m2) || !positive(inertia_zz_kg_m2))
    return "inertia_xx/yy/zz_kg_m2 must be > 0";
  if (!std::isfinite(inertia_xz_kg_m2) || inertia_xz_kg_m2 * inertia_xz_kg_m2 >= inertia_xx_kg_m2 * inertia_zz_kg_m2)
    return "inertia_xz_kg_m2 makes the inertia indefinite";
  if (!positive(rotor_arm_x_m) || !positive(rotor_arm_y_m)) return "rotor_arm_x/y_m must be > 0";
  if (!(propeller_inertia_kg_m2 >= 0.0)) return "propeller_inertia_kg_m2 must be >= 0";
  if (!positive(thrust_coefficient)) return "thrust_coefficient must be > 0";
  if (!positive(torque_coefficient)) return "torque_coefficient must be > 0";
  if (!(rotor_speed_min_rad_s >= 0.0) || !(rotor_speed_max_rad_s > rotor_speed_min_rad_s))
    return "rotor_speed_min/max_rad_s must satisfy 0 <= min < max";
  if (!positive(rotor_time_constant_s)) return "rotor_time_constant_s must be > 0";
  if (!positive(rotor_acceleration_max_rad_s2)) return "rotor_acceleration_max_rad_s2 must be > 0";
  if (!(body_drag_roll >= 0.0) || !(body_drag_pitch >= 0.0) || !(body_drag_yaw >= 0.0))
    return "body_drag_roll/pitch/yaw must be >= 0";
  if (!(translational_drag_n_s_m >= 0.0)) return "translational_drag_n_s_m must be >= 0";
  if (!positive(gravity_m_s2)) return "gravity_m_s2 must be > 0";
  return "";
}

VehicleModel::VehicleModel(const VehicleParams& p) : params(p) {
  inertia << p.inertia_xx_kg_m2, 0.0, p.inertia_xz_kg_m2,  //
      0.0, p.inertia_yy_kg_m2, 0.0,                        //
      p.inertia_xz_kg_m2, 0.0, p.inertia_zz_kg_m2;
  inertia_inverse = inertia.inverse();
  const double ax = p.rotor_arm_x_m, ay = p.rotor_arm_y_m;
  rotor_position_m = {Vec3(ax, ay, 0.0), Vec3(ax, -ay, 0.0), Vec3(-ax, -ay, 0.0), Vec3(-ax, ay, 0.0)};
  spin_sign = {+1.0, -1.0, +1.0, -1.0};
  thrust_max_n = p.thrust_coefficient * p.rotor_speed_max_rad_s * p.rotor_speed_max_rad_s;
  body_drag = Vec3(p.body_drag_roll, p.body_drag_pitch, p.body_drag_yaw);
}

double rotor_speed_rate(const VehicleModel& model, double speed, double command, bool alive) {
  if (!alive) return 0.0;
  const auto& p = model.params;
  const double target = std::clamp(command, p.rotor_speed_min_rad_s, p.rotor_speed_max_rad_s);
  return std::clamp((target - speed) / p.rotor_time_constant_s, -p.rotor_acceleration_max_rad_s2,
                    p.rotor_acceleration_max_rad_s2);
}

VehicleVector vehicle_derivative(const VehicleModel& model, const VehicleVector& x, const VehicleInputs& in,
                                 VehicleLoads* loads) {
  const auto& p = model.params;
  const Vec4 q_wxyz = x.segment<4>(kQuat);
  const Mat3 rotation = Quat(q_wxyz[0], q_wxyz[1], q_wxyz[2], q_wxyz[3]).normalized().toRotationMatrix();
  const Vec3 velocity = x.segment<3>(kVel);
  const Vec3 rate = x.segment<3>(kRate);

  double thrust = 0.0;
  Vec3 torque = Vec3::Zero();
  double momentum_z = 0.0, momentum_rate_z = 0.0;
  VehicleVector dx;
  for (int i = 0; i < kRotorCount; ++i) {
    const double speed = x[kRotorSpeed + i];
    const double speed_rate = rotor_speed_rate(model, speed, in.rotor_speed_command_rad_s[i], in.rotor_alive[i]);
    dx[kRotorSpeed + i] = speed_rate;
    dx[kRotorAngle + i] = in.rotor_alive[i] ? model.spin_sign[i] * speed : 0.0;
    if (!in.rotor_alive[i]) continue;
    const double thrust_i = p.thrust_coefficient * speed * speed;
    thrust += thrust_i;
    const Vec3& r = model.rotor_position_m[i];
    // r × (0, 0, T): thrust moment; reaction of the propeller's air drag about z_B.
    torque.x() += r.y() * thrust_i;
    torque.y() -= r.x() * thrust_i;
    torque.z() -= model.spin_sign[i] * p.torque_coefficient * speed * speed;
    momentum_z += model.spin_sign[i] * p.propeller_inertia_kg_m2 * speed;
    momentum_rate_z += model.spin_sign[i] * p.propeller_inertia_kg_m2 * speed_rate;
  }
  // Body rotational drag −c ∘ ω ∘ |ω| (simpleAeroModel.m).
  torque -= model.body_drag.cwiseProduct(rate.cwiseProduct(rate.cwiseAbs()));

  const Vec3 thrust_enu = rotation.col(2) * thrust;
  const Vec3 drag_enu = p.translational_drag_n_s_m * (in.wind_enu_m_s - velocity);
  const Vec3 gravity_enu(0.0, 0.0, -p.mass_kg * p.gravity_m_s2);
  const Vec3 accel = (thrust_enu + drag_enu + gravity_enu) / p.mass_kg;
  const Vec3 h(0.0, 0.0, momentum_z), h_rate(0.0, 0.0, momentum_rate_z);
  const Vec3 angular_accel = angular_acceleration(model.inertia, model.inertia_inverse, rate, torque, h, h_rate);

  dx.segment<3>(kPos) = velocity;
  dx.segment<3>(kVel) = accel;
  dx.segment<4>(kQuat) = quaternion_rate(q_wxyz, rate);
  dx.segment<3>(kRate) = angular_accel;
  if (loads != nullptr) {
    loads->acceleration_enu_m_s2 = accel;
    loads->angular_acceleration_rad_s2 = angular_accel;
    loads->specific_force_body_m_s2 = rotation.transpose() * ((thrust_enu + drag_enu) / p.mass_kg);
    loads->total_thrust_n = thrust;
    loads->torque_body_n_m = torque;
    loads->rotor_momentum_body = h;
  }
  return dx;
}

VehicleVector vehicle_rk4_step(const VehicleModel& model, const VehicleVector& x, const VehicleInputs& in, double dt) {
  VehicleVector next =
      rk4_step(x, dt, [&](const VehicleVector& y) { return vehicle_derivative(model, y, in, nullptr); });
  next.segment<4>(kQuat).normalize();
  for (int i = 0; i < kRotorCount; ++i) {
    next[kRotorSpeed + i] = in.rotor_alive[i] ? std::clamp(next[kRotorSpeed + i], model.params.rotor_speed_min_rad_s,
                                                           model.params.rotor_speed_max_rad_s)
                                              : 0.0;
    next[kRotorAngle + i] = std::remainder(next[kRotorAngle + i], 2.0 * kPi);
  }
  return next;
}

VehicleVector hover_state(const VehicleModel& model, const Vec3& position, const Quat& attitude) {
  VehicleVector x = VehicleVector::Zero();
  x.segment<3>(kPos) = position;
  x.segment<4>(kQuat) = to_wxyz(attitude.normalized());
  const double thrust_each = model.params.mass_kg * model.params.gravity_m_s2 / kRotorCount;
  const double speed = std::sqrt(thrust_each / model.params.thrust_coefficient);
  for (int i = 0; i < kRotorCount; ++i) x[kRotorSpeed + i] = speed;
  return x;
}

namespace {

// Residual of the relaxed-hover conditions for u = (n_x, n_y, r, T_pair).
Eigen::Vector4d relaxed_hover_residual(const VehicleModel& model, int failed, int opposite, double rho,
                                       const Eigen::Vector4d& u) {
  const auto& p = model.params;
  const double nz2 = 1.0 - u[0] * u[0] - u[1] * u[1];
  const Vec3 n(u[0], u[1], std::sqrt(std::max(nz2, 1e-12)));
  const Vec3 rate = u[2] * n;
  const double pair_thrust = u[3];
  Vec3 torque = Vec3::Zero();
  double momentum_z = 0.0, total_thrust = 0.0;
  for (int i = 0; i < kRotorCount; ++i) {
    if (i == failed) continue;
    const double thrust_i = (i == opposite ? rho : 1.0) * pair_thrust;
    const double speed = std::sqrt(std::max(thrust_i, 0.0) / p.thrust_coefficient);
    const Vec3& r = model.rotor_position_m[i];
    torque += Vec3(r.y() * thrust_i, -r.x() * thrust_i, -model.spin_sign[i] * p.torque_coefficient * speed * speed);
    momentum_z += model.spin_sign[i] * p.propeller_inertia_kg_m2 * speed;
    total_thrust += thrust_i;
  }
  torque -= model.body_drag.cwiseProduct(rate.cwiseProduct(rate.cwiseAbs()));
  const Vec3 gyroscopic = rate.cross(model.inertia * rate + Vec3(0.0, 0.0, momentum_z));
  const Vec3 balance = torque - gyroscopic;
  // Thrust along z_B averages to T n_z along n (vertical in hover).
  const double vertical = total_thrust * n.z() - p.mass_kg * p.gravity_m_s2;
  // Scale the force equation to torque-like magnitudes for a well-conditioned Jacobian.
  return {balance.x(), balance.y(), balance.z(), 0.01 * vertical};
}

}  // namespace

RelaxedHover solve_relaxed_hover(const VehicleModel& model, int failed_rotor, double rho) {
  const auto& p = model.params;
  RelaxedHover out;
  out.failed_rotor = failed_rotor;
  out.opposite_rotor = (failed_rotor + 2) % kRotorCount;
  // Initial guess: level spin with the yaw drag balancing the net drag torque.
  const double weight = p.mass_kg * p.gravity_m_s2;
  const double pair_thrust0 = weight / (2.0 + rho);
  // Net reaction torque: the pair spins opposite to the failed rotor, the opposite rotor
  // like it, so the body turns against the failed rotor's spin direction.
  const double yaw_sign = model.spin_sign[failed_rotor];  // pair has −s_f; reaction −s·k_τΩ²
  const double yaw_torque = p.torque_coefficient / p.thrust_coefficient * pair_thrust0 * (2.0 - rho);
  const double r0 = yaw_sign * std::sqrt(yaw_torque / std::max(p.body_drag_yaw, 1e-9));
  Eigen::Vector4d u(0.0, 0.0, r0, pair_thrust0);
  for (int iteration = 0; iteration < 100; ++iteration) {
    const Eigen::Vector4d f = relaxed_hover_residual(model, failed_rotor, out.opposite_rotor, rho, u);
    if (f.norm() < 1e-13) {
      out.converged = true;
      break;
    }
    Eigen::Matrix4d jacobian;
    for (int j = 0; j < 4; ++j) {
      const double h = 1e-7 * std::max(1.0, std::abs(u[j]));
      Eigen::Vector4d up = u, um = u;
      up[j] += h;
      um[j] -= h;
      jacobian.col(j) = (relaxed_hover_residual(model, failed_rotor, out.opposite_rotor, rho, up) -
                         relaxed_hover_residual(model, failed_rotor, out.opposite_rotor, rho, um)) /
                        (2.0 * h);
    }
    Eigen::Vector4d step = jacobian.fullPivLu().solve(-f);
    // Damped Newton: keep the axis inside the hemisphere and the step modest.
    const double scale = std::min(1.0, 0.2 / std::max(1e-12, step.head<2>().norm()));
    u += scale * step;
  }
  const double nz = std::sqrt(std::max(1.0 - u[0] * u[0] - u[1] * u[1], 0.0));
  out.primary_axis_body = Vec3(u[0], u[1], nz).normalized();
  out.yaw_rate_rad_s = u[2];
  out.pair_thrust_n = u[3];
  out.opposite_thrust_n = rho * u[3];
  out.tilt_rad = std::acos(std::clamp(out.primary_axis_body.z(), -1.0, 1.0));
  if (!std::isfinite(u.sum()) || u[3] <= 0.0 || u[3] > model.thrust_max_n || out.opposite_thrust_n > model.thrust_max_n)
    out.converged = false;
  return out;
}

double motor_current_a(const VehicleModel& model, double rotor_speed_rad_s, double efficiency,
                       double battery_voltage_v) {
  const double power_w =
      model.params.torque_coefficient * std::abs(rotor_speed_rad_s) * rotor_speed_rad_s * rotor_speed_rad_s;
  return power_w / (efficiency * battery_voltage_v);
}

}  // namespace afckf::sim
