#include "afckf/core/metrics.hpp"

#include <cmath>
#include <stdexcept>
#include <string>

namespace afckf {

BroadErrors broad_errors(const Quat& estimate, const Quat& reference) {
  // q_err = q_est ⊗ q_ref*: the error expressed in the earth frame (README, "Metrics").
  const Quat e = quat_multiply(estimate.normalized(), quat_conjugate(reference.normalized()));
  const double w = std::abs(e.w());
  const double z = std::abs(e.z());
  BroadErrors out;
  out.total = 2.0 * std::acos(std::min(1.0, w));
  out.heading = 2.0 * std::atan2(z, w);  // = 2·atan(|z|/|w|), defined at w = 0
  out.inclination = 2.0 * std::acos(std::min(1.0, std::sqrt(e.w() * e.w() + e.z() * e.z())));
  return out;
}

AxisTriple euler_errors(const Quat& estimate, const Quat& reference) {
  const EulerZYX a = euler_from_quat(estimate);
  const EulerZYX b = euler_from_quat(reference);
  return {wrap_pi(a.roll - b.roll), wrap_pi(a.pitch - b.pitch), wrap_pi(a.yaw - b.yaw)};
}

ErrorMetrics compute_metrics(const Trial& trial, const std::vector<Quat>& estimates) {
  if (!trial.has_truth())
    throw std::invalid_argument(trial.name + ": no ground truth, cannot compute errors");
  if (estimates.size() != trial.size())
    throw std::invalid_argument(trial.name + ": " + std::to_string(estimates.size()) +
                                " estimates for " + std::to_string(trial.size()) + " samples");
  // Two passes for the variance (numerically safe); sums in a fixed order.
  double sum[3] = {0, 0, 0}, sum_sq[3] = {0, 0, 0};
  double tot = 0, head = 0, incl = 0;
  std::size_t n = 0;
  for (std::size_t i = 0; i < trial.size(); ++i) {
    if (!trial.evaluated(i)) continue;
    const AxisTriple e = euler_errors(estimates[i], trial.truth[i]);
    const double deg[3] = {e.roll * kDegPerRad, e.pitch * kDegPerRad, e.yaw * kDegPerRad};
    for (int k = 0; k < 3; ++k) {
      sum[k] += deg[k];
      sum_sq[k] += deg[k] * deg[k];
    }
    const BroadErrors b = broad_errors(estimates[i], trial.truth[i]);
    tot += b.total * b.total;
    head += b.heading * b.heading;
    incl += b.inclination * b.inclination;
    ++n;
  }
  ErrorMetrics m;
  m.samples = n;
  if (n == 0) throw std::invalid_argument(trial.name + ": no samples marked for evaluation");
  const double inv = 1.0 / static_cast<double>(n);
  double mean[3];
  for (int k = 0; k < 3; ++k) mean[k] = sum[k] * inv;
  double var[3] = {0, 0, 0};
  for (std::size_t i = 0; i < trial.size(); ++i) {
    if (!trial.evaluated(i)) continue;
    const AxisTriple e = euler_errors(estimates[i], trial.truth[i]);
    const double deg[3] = {e.roll * kDegPerRad, e.pitch * kDegPerRad, e.yaw * kDegPerRad};
    for (int k = 0; k < 3; ++k) var[k] += (deg[k] - mean[k]) * (deg[k] - mean[k]);
  }
  m.euler_rms_deg = {std::sqrt(sum_sq[0] * inv), std::sqrt(sum_sq[1] * inv), std::sqrt(sum_sq[2] * inv)};
  m.euler_var_deg2 = {var[0] * inv, var[1] * inv, var[2] * inv};
  m.total_rmse_deg = std::sqrt(tot * inv) * kDegPerRad;
  m.heading_rmse_deg = std::sqrt(head * inv) * kDegPerRad;
  m.inclination_rmse_deg = std::sqrt(incl * inv) * kDegPerRad;
  return m;
}

}  // namespace afckf
