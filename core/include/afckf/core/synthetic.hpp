#pragma once
// Synthetic trials with exact ground truth, for tests, the demo job and benchmarks:
// the truth is integrated exactly from a body-rate profile (q_k = q_{k−1} ⊗ exp(ω(t_k)Δt),
// the same step the filters take), and the sensors are ideal readings of that truth plus
// optional seeded errors. Deterministic for a given seed on every platform (own
// Box–Muller normal draws from std::mt19937_64).

#include <cstdint>
#include <functional>
#include <memory>

#include "afckf/core/types.hpp"

namespace afckf {

struct SyntheticOptions {
  std::string name = "synthetic";
  double duration_s = 10.0;                  ///< s
  double rate_hz = 200.0;                    ///< IMU rate, Hz
  int mag_every = 1;                         ///< a fresh magnetometer sample every N IMU samples (≥ 1)
  bool with_mag = true;                      ///< false gives a 6D trial
  Quat initial_attitude = Quat::Identity();  ///< body → ENU at t = 0
  /// Body angular rate, rad/s, as a function of time; zero when empty.
  std::function<Vec3(double)> body_rate_rad_s;
  /// Linear acceleration of the body in ENU, m/s², as a function of time; zero when empty.
  std::function<Vec3(double)> linear_acc_enu_m_s2;
  /// Extra field in ENU added to the earth field (magnetic disturbance); zero when empty.
  std::function<Vec3(double)> mag_disturbance_enu;
  Vec3 gravity_enu_m_s2 = Vec3(0, 0, -kStandardGravity);  ///< gravity vector (points down)
  Vec3 earth_field_enu_uT = Vec3(0.0, 19.06, -45.13);     ///< Delft: 49 µT, 67° dip, declination 0
  Vec3 gyro_bias_rad_s = Vec3::Zero();
  double gyro_noise_rad_s = 0.0;  ///< sigma per sample
  double acc_noise_m_s2 = 0.0;    ///< sigma per sample
  double mag_noise_uT = 0.0;      ///< sigma per sample
  std::uint64_t seed = 1;
};

Trial make_synthetic_trial(const SyntheticOptions& options);

/// Deterministic standard-normal generator (Box–Muller on mt19937_64).
class NormalSource {
 public:
  explicit NormalSource(std::uint64_t seed);
  double operator()();
  Vec3 vec3(double sigma);
  double uniform01();  ///< in [0, 1)

 private:
  struct Impl;
  std::shared_ptr<Impl> impl_;
  double spare_ = 0.0;
  bool has_spare_ = false;
};

}  // namespace afckf
