#pragma once
// Helpers shared by the tests of the AFCKF parts (tests/test_afckf_*.cpp).
#include <algorithm>
#include <cmath>
#include <vector>

#include "afckf/core/runner.hpp"
#include "afckf/core/synthetic.hpp"
#include "afckf/filters/afckf.hpp"

namespace afckf::test {

/// Inclination (roll/pitch) error between two attitudes, degrees (BROAD definition).
inline double inclination_error_deg(const Quat& estimate, const Quat& truth) {
  const Quat e = quat_multiply(estimate, quat_conjugate(truth));
  const double c = std::min(1.0, std::sqrt(e.w() * e.w() + e.z() * e.z()));
  return 2.0 * std::acos(c) * kDegPerRad;
}

/// Heading error between two attitudes, degrees (BROAD definition).
inline double heading_error_deg(const Quat& estimate, const Quat& truth) {
  const Quat e = quat_multiply(estimate, quat_conjugate(truth));
  return 2.0 * std::atan(std::abs(e.z()) / std::abs(e.w())) * kDegPerRad;
}

/// Runs `filter` from `q0` over the trial; returns the estimate after each sample. A wrong
/// start is an estimate (Start::kEstimated, as `--init first` starts); the truth is given.
inline std::vector<Quat> run_afckf(Afckf& filter, const Trial& trial, const Quat& q0, Start start = Start::kGiven) {
  return run_estimator(filter, trial, q0, start);
}

/// Largest inclination error over samples [from, end), degrees.
inline double max_inclination_error_deg(const std::vector<Quat>& est, const Trial& trial, std::size_t from) {
  double worst = 0.0;
  for (std::size_t i = from; i < est.size(); ++i)
    worst = std::max(worst, inclination_error_deg(est[i], trial.truth[i]));
  return worst;
}

/// Consumer-MEMS noise levels used by the realistic tests (close to the defaults).
inline void realistic_noise(SyntheticOptions& o) {
  o.gyro_noise_rad_s = 0.002;
  o.acc_noise_m_s2 = 0.05;
  o.mag_noise_uT = 0.5;
}

/// 15 s at 200 Hz of gentle hand-held-like rotation (0.2-0.3 rad/s about every axis) with
/// realistic noise, starting level at identity: the set-up of the convergence tests.
inline Trial gentle_motion_trial() {
  SyntheticOptions o;
  o.duration_s = 15.0;
  o.rate_hz = 200.0;
  o.body_rate_rad_s = [](double t) {
    return Vec3(0.3 * std::sin(0.9 * t), 0.25 * std::cos(0.6 * t), 0.2 * std::sin(0.3 * t));
  };
  realistic_noise(o);
  return make_synthetic_trial(o);
}

}  // namespace afckf::test
