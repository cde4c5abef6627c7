#include "afckf/core/synthetic.hpp"

#include <cmath>
#include <memory>
#include <random>

namespace afckf {

struct NormalSource::Impl {
  std::mt19937_64 engine;
};

NormalSource::NormalSource(std::uint64_t seed) : impl_(std::make_shared<Impl>()) { impl_->engine.seed(seed); }

double NormalSource::uniform01() {
  // 53 random bits → [0, 1), identical on every platform (unlike std distributions).
  return static_cast<double>(impl_->engine() >> 11) * (1.0 / 9007199254740992.0);
}

double NormalSource::operator()() {
  if (has_spare_) {
    has_spare_ = false;
    return spare_;
  }
  double u1 = uniform01();
  while (u1 <= 0.0) u1 = uniform01();
  const double u2 = uniform01();
  const double r = std::sqrt(-2.0 * std::log(u1));
  spare_ = r * std::sin(2.0 * kPi * u2);
  has_spare_ = true;
  return r * std::cos(2.0 * kPi * u2);
}

Vec3 NormalSource::vec3(double sigma) {
  const double a = (*this)(), b = (*this)(), c = (*this)();
  return sigma * Vec3(a, b, c);
}

Trial make_synthetic_trial(const SyntheticOptions& o) {
  Trial trial;
  trial.name = o.name;
  trial.source = "synthetic";
  const std::size_t n = static_cast<std::size_t>(std::llround(o.duration_s * o.rate_hz)) + 1;
  const double dt = 1.0 / o.rate_hz;
  NormalSource gyro_noise(o.seed * 3 + 1), acc_noise(o.seed * 3 + 2), mag_noise(o.seed * 3 + 3);
  Quat q = o.initial_attitude.normalized();
  Vec3 mag_held = Vec3::Zero();
  trial.samples.reserve(n);
  trial.truth.reserve(n);
  for (std::size_t k = 0; k < n; ++k) {
    const double t = static_cast<double>(k) * dt;
    const Vec3 rate = o.body_rate_rad_s ? o.body_rate_rad_s(t) : Vec3::Zero();
    if (k > 0) q = (q * quat_exp(rate * dt)).normalized();
    const Vec3 lin = o.linear_acc_enu_m_s2 ? o.linear_acc_enu_m_s2(t) : Vec3::Zero();
    MargSample s;
    s.t = t;
    s.gyr = rate + o.gyro_bias_rad_s + gyro_noise.vec3(o.gyro_noise_rad_s);
    s.acc = rotate_earth_to_body(q, lin - o.gravity_enu_m_s2) + acc_noise.vec3(o.acc_noise_m_s2);
    if (o.with_mag) {
      if (k % static_cast<std::size_t>(std::max(1, o.mag_every)) == 0) {
        const Vec3 field = o.earth_field_enu_uT + (o.mag_disturbance_enu ? o.mag_disturbance_enu(t) : Vec3::Zero());
        mag_held = rotate_earth_to_body(q, field) + mag_noise.vec3(o.mag_noise_uT);
        s.mag_fresh = true;
      }
      s.mag = mag_held;
    }
    trial.samples.push_back(s);
    trial.truth.push_back(q);
  }
  auto& d = trial.sensor;
  d.imu_rate_hz = o.rate_hz;
  d.has_mag = o.with_mag;
  d.mag_rate_hz = o.with_mag ? o.rate_hz / std::max(1, o.mag_every) : 0.0;
  d.gyro_noise_rad_s = o.gyro_noise_rad_s;
  d.acc_noise_m_s2 = o.acc_noise_m_s2;
  d.mag_noise = o.with_mag ? o.mag_noise_uT : 0.0;
  d.gravity_m_s2 = o.gravity_enu_m_s2.norm();
  if (o.with_mag) {
    d.earth_field_enu = o.earth_field_enu_uT;
    d.field_norm = o.earth_field_enu_uT.norm();
  }
  return trial;
}

}  // namespace afckf
