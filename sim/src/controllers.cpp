#include "afckf/sim/controllers.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include <Eigen/LU>

namespace afckf::sim {

namespace {

// Largest λ in [0, 1] with lower <= base + λ·delta <= upper for every entry (base inside).
template <int N>
double feasible_fraction(const Eigen::Matrix<double, N, 1>& base, const Eigen::Matrix<double, N, 1>& delta,
                         double lower, double upper) {
  double lambda = 1.0;
  for (int i = 0; i < N; ++i) {
    const double end = base[i] + delta[i];
    if (end > upper && delta[i] > 0.0) lambda = std::min(lambda, (upper - base[i]) / delta[i]);
    if (end < lower && delta[i] < 0.0) lambda = std::min(lambda, (lower - base[i]) / delta[i]);
  }
  return std::clamp(lambda, 0.0, 1.0);
}

// Rotor speed for a thrust, within the speed limits.
double speed_for_thrust(const VehicleModel& model, double thrust) {
  const auto& p = model.params;
  return std::clamp(std::sqrt(std::max(thrust, 0.0) / p.thrust_coefficient), p.rotor_speed_min_rad_s,
                    p.rotor_speed_max_rad_s);
}

Vec3 rotor_momentum(const VehicleModel& model, const VehicleVector& x) {
  double h = 0.0;
  for (int i = 0; i < kRotorCount; ++i)
    h += model.spin_sign[i] * model.params.propeller_inertia_kg_m2 * x[kRotorSpeed + i];
  return {0.0, 0.0, h};
}

// Torque that realises ω̇_d: τ = J ω̇_d + ω × (J ω + h) + c ∘ ω ∘ |ω| (NDI of the Euler
// equation; ḣ, which only acts about z_B, is left out).
Vec3 inverse_dynamics_torque(const VehicleModel& model, const Vec3& rate, const Vec3& h, const Vec3& angular_accel) {
  return model.inertia * angular_accel + rate.cross(model.inertia * rate + h) +
         model.body_drag.cwiseProduct(rate.cwiseProduct(rate.cwiseAbs()));
}

}  // namespace

Vec3 position_loop_force(const PositionLoopParams& params, double gravity, const Vec3& position, const Vec3& velocity,
                         const FlightReference& ref, double dt, Vec3* integral) {
  const double kp = params.natural_frequency_rad_s * params.natural_frequency_rad_s;
  const double kd = 2.0 * params.damping_ratio * params.natural_frequency_rad_s;
  const Vec3 position_error = ref.position_m - position;
  const Vec3 velocity_error = ref.velocity_m_s - velocity;
  *integral += params.integral_gain * dt * position_error;
  *integral = integral->cwiseMax(-params.integral_limit_m_s2).cwiseMin(params.integral_limit_m_s2);
  const Vec3 accel = ref.acceleration_m_s2 + kp * position_error + kd * velocity_error + *integral;
  Vec3 force = params.controller_mass_kg * (accel + Vec3(0.0, 0.0, gravity));
  // Never ask for less than 30 % of the weight upwards, nor for more tilt than allowed.
  force.z() = std::max(force.z(), 0.3 * params.controller_mass_kg * gravity);
  const double horizontal = force.head<2>().norm();
  const double horizontal_max = force.z() * std::tan(params.max_tilt_rad);
  if (horizontal > horizontal_max) force.head<2>() *= horizontal_max / horizontal;
  return force;
}

// ---- Healthy vehicle ------------------------------------------------------------------

HealthyController::HealthyController(const VehicleModel& model, const HealthyControllerParams& params)
    : model_(&model), params_(params) {
  Eigen::Matrix4d allocation;
  const double kappa = model.params.torque_coefficient / model.params.thrust_coefficient;
  for (int i = 0; i < kRotorCount; ++i) {
    const Vec3& r = model.rotor_position_m[i];
    allocation.col(i) << 1.0, r.y(), -r.x(), -model.spin_sign[i] * kappa;
  }
  allocation_inverse_ = allocation.inverse();
}

std::array<double, kRotorCount> HealthyController::update(const VehicleVector& x, const FlightReference& ref,
                                                          double dt) {
  const VehicleModel& model = *model_;
  const Quat attitude = vehicle_attitude(x).normalized();
  const Mat3 rotation = attitude.toRotationMatrix();
  const Vec3 rate = x.segment<3>(kRate);
  const Vec3 force = position_loop_force(params_.position, model.params.gravity_m_s2, x.segment<3>(kPos),
                                         x.segment<3>(kVel), ref, dt, &integral_);

  // Desired attitude: z_B along the force, x_B towards the reference yaw.
  const Vec3 z_desired = force.normalized();
  const Vec3 x_course(std::cos(ref.yaw_rad), std::sin(ref.yaw_rad), 0.0);
  const Vec3 y_desired = z_desired.cross(x_course).normalized();
  Mat3 rotation_desired;
  rotation_desired << y_desired.cross(z_desired), y_desired, z_desired;
  const Quat q_desired = from_rotation_matrix(rotation_desired);
  // Body-frame attitude error q_e = q* ⊗ q_d, as a rotation vector.
  const Vec3 error = quat_log(quat_multiply(quat_conjugate(attitude), q_desired));
  const Vec3 rate_desired = rotation.transpose() * Vec3(0.0, 0.0, ref.yaw_rate_rad_s);
  const double wa = params_.attitude_frequency_rad_s, wy = params_.yaw_frequency_rad_s;
  const Vec3 kp(wa * wa, wa * wa, wy * wy);
  const Vec3 kd(2.0 * params_.attitude_damping * wa, 2.0 * params_.attitude_damping * wa,
                2.0 * params_.yaw_damping * wy);
  const Vec3 angular_accel = kp.cwiseProduct(error) + kd.cwiseProduct(rate_desired - rate);
  const Vec3 torque = inverse_dynamics_torque(model, rate, rotor_momentum(model, x), angular_accel);
  const double thrust = std::max(force.dot(rotation.col(2)), 0.0);

  // Allocation with priorities: collective thrust, then roll/pitch, yaw given up first.
  using V4 = Eigen::Vector4d;
  const V4 base = allocation_inverse_ * V4(thrust, 0.0, 0.0, 0.0);
  const V4 roll_pitch = allocation_inverse_ * V4(0.0, torque.x(), torque.y(), 0.0);
  const V4 yaw = allocation_inverse_ * V4(0.0, 0.0, 0.0, torque.z());
  const double lambda_rp = feasible_fraction<4>(base, roll_pitch, 0.0, model.thrust_max_n);
  const double lambda_yaw =
      lambda_rp < 1.0 ? 0.0 : feasible_fraction<4>(V4(base + roll_pitch), yaw, 0.0, model.thrust_max_n);
  const V4 thrusts = base + lambda_rp * roll_pitch + lambda_yaw * yaw;

  std::array<double, kRotorCount> command{};
  for (int i = 0; i < kRotorCount; ++i)
    command[i] = speed_for_thrust(model, std::clamp(thrusts[i], 0.0, model.thrust_max_n));
  return command;
}

}  // namespace afckf::sim
