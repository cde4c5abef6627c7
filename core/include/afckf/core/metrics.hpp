#pragma once
// Error metrics (README, "Metrics"), over the samples a trial marks for evaluation.
//
// Paper (Tables I–IV): per-axis Z-Y-X Euler-angle errors e = wrap(est − ref) in degrees;
// RMS = sqrt(mean e²) and variance = mean (e − mean e)² (population variance).
// BROAD: q_err = q_est ⊗ q_ref* (earth frame); total 2·acos|w|, heading 2·atan(|z|/|w|),
// inclination 2·acos(sqrt(w² + z²)); RMSE of each, degrees.

#include <array>
#include <cstddef>
#include <vector>

#include "afckf/core/types.hpp"

namespace afckf {

struct AxisTriple {
  double roll = 0.0, pitch = 0.0, yaw = 0.0;
};

struct ErrorMetrics {
  std::size_t samples = 0;            ///< samples evaluated
  AxisTriple euler_rms_deg;           ///< paper: RMS of Euler-angle errors, deg
  AxisTriple euler_var_deg2;          ///< paper: variance of Euler-angle errors, deg²
  double total_rmse_deg = 0.0;        ///< BROAD
  double heading_rmse_deg = 0.0;      ///< BROAD
  double inclination_rmse_deg = 0.0;  ///< BROAD
};

/// BROAD error angles of one sample, radians.
struct BroadErrors {
  double total = 0.0, heading = 0.0, inclination = 0.0;
};
BroadErrors broad_errors(const Quat& estimate, const Quat& reference);

/// Euler errors of one sample (est − ref, wrapped), radians.
AxisTriple euler_errors(const Quat& estimate, const Quat& reference);

/// Which groups of ErrorMetrics a MetricsAccumulator computes; the others stay 0. A caller
/// that needs one number (the tuner's objective) skips the work of the rest.
struct MetricSelection {
  bool euler_rms = true;       ///< euler_rms_deg
  bool euler_variance = true;  ///< euler_var_deg2 (keeps 3 doubles per sample, see below)
  bool broad = true;           ///< total, heading and inclination RMSE
};

/// The metrics of a stream of (estimate, truth) pairs, fed one sample at a time, so a run
/// need not keep its estimates. compute_metrics is this class over a trial's samples, so
/// every command and the tuner share one arithmetic: each sum is taken in sample order,
/// and the variance is the two-pass one, mean (e − mean e)², over the Euler errors kept
/// from the first pass (the same values a second pass would recompute).
class MetricsAccumulator {
 public:
  explicit MetricsAccumulator(MetricSelection selection = {});

  /// Adds one evaluated sample.
  void add(const Quat& estimate, const Quat& truth);
  /// Adds sample i of `trial` when its evaluation mask marks it (trial.evaluated(i)).
  void add(const Trial& trial, std::size_t i, const Quat& estimate) {
    if (trial.evaluated(i)) add(estimate, trial.truth[i]);
  }

  /// Samples added so far.
  std::size_t samples() const { return n_; }
  /// The metrics of the samples added so far. Throws std::invalid_argument when none was.
  ErrorMetrics result() const;

 private:
  MetricSelection selection_;
  double sum_[3] = {0, 0, 0}, sum_sq_[3] = {0, 0, 0};
  double total_sq_ = 0, heading_sq_ = 0, inclination_sq_ = 0;
  std::vector<std::array<double, 3>> euler_deg_;  // for the variance's second pass
  std::size_t n_ = 0;
};

/// Metrics of `estimates` against the trial's truth over its evaluation mask. Throws
/// std::invalid_argument when the trial has no truth or the sizes differ.
ErrorMetrics compute_metrics(const Trial& trial, const std::vector<Quat>& estimates);

}  // namespace afckf
