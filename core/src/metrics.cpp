#include "afckf/core/metrics.hpp"
#include "afckf/core/error.hpp"

#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>
#include <utility>

namespace afckf {

BroadErrors broad_errors(const Quat& estimate, const Quat& reference) {
  // q_err = q_est ⊗ q_ref*: the error expressed in the earth frame (docs/cli.md, "Metrics").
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

bool usable_estimate(const Quat& estimate) {
  // Written as `<=` so that a NaN norm would fail too, not pass as `> tolerance` is false.
  return estimate.coeffs().allFinite() && std::abs(estimate.norm() - 1.0) <= kEstimateNormTolerance;
}

namespace {

/// Every metric NaN: a failed run has no numbers (the top of metrics.hpp).
void set_not_a_number(ErrorMetrics& m) {
  constexpr double nan = std::numeric_limits<double>::quiet_NaN();
  m.euler_rms_deg = m.euler_var_deg2 = {nan, nan, nan};
  m.total_rmse_deg = m.heading_rmse_deg = m.inclination_rmse_deg = nan;
}

}  // namespace

const std::array<MetricField, 9>& metric_fields() {
  static const std::array<MetricField, 9> fields = {{
      {"roll_rms_deg", "deg", "RMS of the roll error (Z-Y-X Euler angles; the paper's Tables I-IV)",
       [](const ErrorMetrics& m) { return m.euler_rms_deg.roll; }},
      {"pitch_rms_deg", "deg", "RMS of the pitch error (Z-Y-X Euler angles; the paper's Tables I-IV)",
       [](const ErrorMetrics& m) { return m.euler_rms_deg.pitch; }},
      {"yaw_rms_deg", "deg", "RMS of the yaw error (Z-Y-X Euler angles; the paper's Tables I-IV)",
       [](const ErrorMetrics& m) { return m.euler_rms_deg.yaw; }},
      {"roll_var_deg2", "deg2", "population variance of the roll error (the paper's Tables I-IV)",
       [](const ErrorMetrics& m) { return m.euler_var_deg2.roll; }},
      {"pitch_var_deg2", "deg2", "population variance of the pitch error (the paper's Tables I-IV)",
       [](const ErrorMetrics& m) { return m.euler_var_deg2.pitch; }},
      {"yaw_var_deg2", "deg2", "population variance of the yaw error (the paper's Tables I-IV)",
       [](const ErrorMetrics& m) { return m.euler_var_deg2.yaw; }},
      {"total_rmse_deg", "deg", "RMSE of the total attitude error angle (BROAD)",
       [](const ErrorMetrics& m) { return m.total_rmse_deg; }},
      {"heading_rmse_deg", "deg", "RMSE of the heading error, about the vertical (BROAD)",
       [](const ErrorMetrics& m) { return m.heading_rmse_deg; }},
      {"inclination_rmse_deg", "deg", "RMSE of the inclination error, of the vertical (BROAD)",
       [](const ErrorMetrics& m) { return m.inclination_rmse_deg; }},
  }};
  return fields;
}

const MetricField* find_metric_field(const std::string& name) {
  for (const MetricField& f : metric_fields())
    if (name == f.name) return &f;
  return nullptr;
}

ErrorMetrics refused_metrics(std::string reason) {
  ErrorMetrics m;
  set_not_a_number(m);
  m.refused = std::move(reason);
  return m;
}

std::string failure_text(const ErrorMetrics& m) {
  if (!m.refused.empty()) return "failed: " + m.refused;
  return "failed (" + std::to_string(m.failed_samples) + " of " + std::to_string(m.samples) +
         " estimates non-finite or not unit)";
}

std::string metrics_status(const ErrorMetrics& m) { return m.failed() ? "filter_failed" : "ok"; }

MetricsAccumulator::MetricsAccumulator(MetricSelection selection) : selection_(selection) {}

void MetricsAccumulator::add(const Quat& estimate, const Quat& truth) {
  if (!usable_estimate(estimate)) {
    // Counted, not scored: the sums of the others are unchanged, the result is NaN.
    ++failed_;
    ++n_;
    return;
  }
  if (selection_.euler_rms || selection_.euler_variance) {
    const AxisTriple e = euler_errors(estimate, truth);
    const std::array<double, 3> deg = {e.roll * kDegPerRad, e.pitch * kDegPerRad, e.yaw * kDegPerRad};
    for (int k = 0; k < 3; ++k) {
      sum_[k] += deg[k];
      sum_sq_[k] += deg[k] * deg[k];
    }
    if (selection_.euler_variance) euler_deg_.push_back(deg);
  }
  if (selection_.broad) {
    const BroadErrors b = broad_errors(estimate, truth);
    total_sq_ += b.total * b.total;
    heading_sq_ += b.heading * b.heading;
    inclination_sq_ += b.inclination * b.inclination;
  }
  ++n_;
}

ErrorMetrics MetricsAccumulator::result() const {
  if (n_ == 0) throw Error("no samples marked for evaluation");
  ErrorMetrics m;
  m.samples = n_;
  if (failed_ > 0) {
    set_not_a_number(m);
    m.failed_samples = failed_;
    return m;
  }
  const double inv = 1.0 / static_cast<double>(n_);
  if (selection_.euler_rms)
    m.euler_rms_deg = {std::sqrt(sum_sq_[0] * inv), std::sqrt(sum_sq_[1] * inv), std::sqrt(sum_sq_[2] * inv)};
  if (selection_.euler_variance) {
    // Second pass of the two-pass variance (numerically safe), in sample order.
    double mean[3];
    for (int k = 0; k < 3; ++k) mean[k] = sum_[k] * inv;
    double var[3] = {0, 0, 0};
    for (const auto& deg : euler_deg_)
      for (int k = 0; k < 3; ++k) var[k] += (deg[k] - mean[k]) * (deg[k] - mean[k]);
    m.euler_var_deg2 = {var[0] * inv, var[1] * inv, var[2] * inv};
  }
  if (selection_.broad) {
    m.total_rmse_deg = std::sqrt(total_sq_ * inv) * kDegPerRad;
    m.heading_rmse_deg = std::sqrt(heading_sq_ * inv) * kDegPerRad;
    m.inclination_rmse_deg = std::sqrt(inclination_sq_ * inv) * kDegPerRad;
  }
  return m;
}

ErrorMetrics compute_metrics(const Trial& trial, const std::vector<Quat>& estimates) {
  if (!trial.has_truth()) throw Error(trial.name + ": no ground truth, cannot compute errors");
  if (const std::string why = trial.size_problem(); !why.empty()) throw Error(why);
  if (estimates.size() != trial.size())
    throw Error(trial.name + ": " + std::to_string(estimates.size()) + " estimates for " +
                std::to_string(trial.size()) + " samples");
  try {
    return score_estimates(estimates, trial.truth, trial.eval);
  } catch (const Error& e) {
    throw Error(trial.name + ": " + e.what());
  }
}

ErrorMetrics score_estimates(const std::vector<Quat>& estimates, const std::vector<Quat>& truth,
                             const std::vector<std::uint8_t>& evaluated) {
  if (truth.size() != estimates.size())
    throw Error(std::to_string(estimates.size()) + " estimates for " + std::to_string(truth.size()) +
                " reference attitudes");
  if (!evaluated.empty() && evaluated.size() != estimates.size())
    throw Error(std::to_string(evaluated.size()) + " evaluation flags for " + std::to_string(estimates.size()) +
                " estimates");
  MetricsAccumulator accumulator;
  for (std::size_t i = 0; i < estimates.size(); ++i)
    if (evaluated.empty() || evaluated[i] != 0) accumulator.add(estimates[i], truth[i]);
  return accumulator.result();  // throws "no samples marked for evaluation" when none was
}

}  // namespace afckf
