#include "afckf/filters/gyro.hpp"

#include <cmath>

namespace afckf {

std::string GyroIntegrationParams::validate() const {
  for (double b : {gyro_bias_x_rad_s, gyro_bias_y_rad_s, gyro_bias_z_rad_s})
    if (!std::isfinite(b)) return "gyro_bias_*_rad_s must be finite";
  return {};
}

GyroIntegration::GyroIntegration(const GyroIntegrationParams& params,
                                 const SensorDescription& sensor)
    : params_(params),
      nominal_dt_(nominal_step_seconds(sensor)),
      bias_rad_s_(params.gyro_bias_x_rad_s, params.gyro_bias_y_rad_s, params.gyro_bias_z_rad_s) {
  reset(Quat::Identity());
}

void GyroIntegration::reset(const Quat& q0) {
  state_ = GyroIntegrationState{};
  state_.attitude = safe_normalized(q0, Quat::Identity());
}

void GyroIntegration::update(const MargSample& sample) {
  const double dt = step_seconds(sample.t, state_.t_prev, nominal_dt_);
  state_.t_prev = sample.t;
  if (!sample.gyr.allFinite()) return;  // skip an unusable gyro sample: hold the attitude
  const Vec3 rate = sample.gyr - bias_rad_s_;
  const Quat next = quat_multiply(state_.attitude, quat_exp(rate * dt));
  state_.attitude = safe_normalized(next, state_.attitude);
}

FilterInfo gyro_integration_info() {
  using P = GyroIntegrationParams;
  auto bias = [](const char* axis) {
    return ParamSpec{std::string("gyro_bias_") + axis + "_rad_s", 0.0, -0.5, 0.5,
                     ParamScale::kLinear, "rad/s",
                     std::string("constant gyro bias subtracted on ") + axis, false, true};
  };
  return make_filter_info<P, GyroIntegration>(
      "gyro", "strapdown integration of the gyroscope (exact axis-angle step)",
      "reference estimator", false,
      {{&P::gyro_bias_x_rad_s, bias("x")},
       {&P::gyro_bias_y_rad_s, bias("y")},
       {&P::gyro_bias_z_rad_s, bias("z")}});
}

}  // namespace afckf
