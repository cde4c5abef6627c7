#pragma once
// Error metrics (docs/cli.md, "Metrics"), over the samples a trial marks for evaluation.
//
// Paper (Tables I–IV): per-axis Z-Y-X Euler-angle errors e = wrap(est − ref) in degrees;
// RMS = sqrt(mean e²) and variance = mean (e − mean e)² (population variance).
// BROAD: q_err = q_est ⊗ q_ref* (earth frame); total 2·acos|w|, heading 2·atan(|z|/|w|),
// inclination 2·acos(sqrt(w² + z²)); RMSE of each, degrees.
//
// Failed runs: an evaluated sample whose estimate is not finite, or whose norm is off 1 by
// more than kEstimateNormTolerance, is a failed estimate, never a score (acos(min(1, NaN))
// would be 0°). MetricsAccumulator counts such samples in ErrorMetrics::failed_samples, and
// when there is one every metric of the result is NaN, so a consumer that reads a number
// reads no error at all. Consumers test ErrorMetrics::failed() and show failure_text() or
// metrics_status() instead of numbers: `afckf eval`/`broad` mark the row (status
// filter_failed, exit 0, as the sweep's rows) in every format, a table cell or mean it
// enters reads "failed" (`broad`, `paper`, `ablate`), the tuner's objective gives the
// parameter set its penalty and never returns it as the result, and afckf.metrics in
// Python reports status filter_failed with the count.

#include <array>
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "afckf/core/types.hpp"

namespace afckf {

struct AxisTriple {
  double roll = 0.0, pitch = 0.0, yaw = 0.0;
};

/// Tolerance on |q| − 1 of an estimate (that of truth quaternions, kTruthNormTolerance in
/// io.hpp): a filter's attitude is a unit quaternion to round-off, one further off is broken.
inline constexpr double kEstimateNormTolerance = 1e-3;

/// True when `estimate` can be scored: finite, and of unit norm within kEstimateNormTolerance.
bool usable_estimate(const Quat& estimate);

struct ErrorMetrics {
  std::size_t samples = 0;            ///< samples evaluated
  std::size_t failed_samples = 0;     ///< of them, with an estimate usable_estimate refuses
  AxisTriple euler_rms_deg;           ///< paper: RMS of Euler-angle errors, deg
  AxisTriple euler_var_deg2;          ///< paper: variance of Euler-angle errors, deg²
  double total_rmse_deg = 0.0;        ///< BROAD
  double heading_rmse_deg = 0.0;      ///< BROAD
  double inclination_rmse_deg = 0.0;  ///< BROAD
  /// Non-empty when the filter could not run on the trial at all: why, "<filter>: <reason>"
  /// (evaluation.hpp); then every metric is NaN and samples and failed_samples are 0.
  std::string refused;

  /// Some estimate failed, or the filter refused the trial: every metric above is NaN (see
  /// the top of this header).
  bool failed() const { return failed_samples > 0 || !refused.empty(); }
};

/// One metric as every output names it: the CSV column, the JSON key, the key of
/// afckf.metrics in Python and the `metric` cell of a long-format row are all `name`.
struct MetricField {
  const char* name;     ///< e.g. "total_rmse_deg"; the unit is its last word
  const char* unit;     ///< "deg" or "deg2"
  const char* meaning;  ///< one line: what is measured, and whose metric it is
  double (*value)(const ErrorMetrics&);
};

/// The nine metrics of ErrorMetrics, in the order of every output: roll, pitch and yaw RMS,
/// their variances (the paper's Tables I–IV), then BROAD's total, heading and inclination
/// RMSE. The one list of metric names; a writer that names metrics iterates over it.
const std::array<MetricField, 9>& metric_fields();

/// The field called `name`, or nullptr when no metric has that name.
const MetricField* find_metric_field(const std::string& name);

/// The metrics of a run that failed because the filter refused the trial: `reason` in
/// `refused`, every metric NaN, no sample counted (what evaluate() gives, evaluation.hpp).
ErrorMetrics refused_metrics(std::string reason);

/// What outputs show for a failed run: "failed (N of M estimates non-finite or not unit)",
/// or "failed: <filter>: <reason>" when the filter refused the trial.
std::string failure_text(const ErrorMetrics& metrics);
/// The status of a run in the outputs' status field: "ok", or "filter_failed" when failed
/// (the word the sweep's results use for a filter that gave no metrics).
std::string metrics_status(const ErrorMetrics& metrics);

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

  /// Adds one evaluated sample; an estimate usable_estimate refuses counts as failed.
  void add(const Quat& estimate, const Quat& truth);
  /// Adds sample i of `trial` when its evaluation mask marks it (trial.evaluated(i)).
  void add(const Trial& trial, std::size_t i, const Quat& estimate) {
    if (trial.evaluated(i)) add(estimate, trial.truth[i]);
  }

  /// Samples added so far.
  std::size_t samples() const { return n_; }
  /// Samples added so far whose estimate failed.
  std::size_t failed_samples() const { return failed_; }
  /// The metrics of the samples added so far (all NaN when one failed). Throws
  /// afckf::Error when none was added.
  ErrorMetrics result() const;

 private:
  MetricSelection selection_;
  double sum_[3] = {0, 0, 0}, sum_sq_[3] = {0, 0, 0};
  double total_sq_ = 0, heading_sq_ = 0, inclination_sq_ = 0;
  std::vector<std::array<double, 3>> euler_deg_;  // for the variance's second pass
  std::size_t n_ = 0;
  std::size_t failed_ = 0;
};

/// Metrics of `estimates` against the trial's truth over its evaluation mask (failed when an
/// evaluated estimate is not finite or not unit, see the top of this header). Throws
/// afckf::Error when the trial has no truth or the sizes differ.
ErrorMetrics compute_metrics(const Trial& trial, const std::vector<Quat>& estimates);

/// The same over arrays: estimates[i] against truth[i] where `evaluated` is empty or
/// evaluated[i] != 0 (truth is read only there). Throws afckf::Error when the sizes differ
/// or no sample is marked.
ErrorMetrics score_estimates(const std::vector<Quat>& estimates, const std::vector<Quat>& truth,
                             const std::vector<std::uint8_t>& evaluated = {});

}  // namespace afckf
