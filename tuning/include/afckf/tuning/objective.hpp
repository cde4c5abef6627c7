#pragma once
// The tuning objective over a fixed set of trials:
//
//   objective(p) = (1/N) Σ_trials  e(trial, p)        (mean over the trials)
//
// with e the metric's weighted error (metric.hpp). The mean (not the plain sum) over
// trials keeps train, test and held-out folds of different sizes on one scale. Per-trial
// errors are computed in parallel and summed in trial order, so the value does not depend
// on the thread count (bitwise).
//
// Parameter sets the filter rejects (FilterInfo::validate), failed runs (an estimate not
// finite or not unit, metrics.hpp) and non-finite errors get the finite penalty `invalid_penalty` plus the normalised distance outside the bounds, so the
// optimiser is steered back and never crashes.

#include <memory>
#include <string>
#include <vector>

#include "afckf/core/parallel.hpp"
#include "afckf/core/params.hpp"
#include "afckf/core/registry.hpp"
#include "afckf/core/runner.hpp"
#include "afckf/core/types.hpp"
#include "afckf/tuning/metric.hpp"

namespace afckf::tuning {

/// The weighted error of `filter` with `params` on one trial: equal to
/// trial_error(compute_metrics(trial, run_filter(filter, params, trial, init)), ...) (the
/// same MetricsAccumulator), but streamed (no estimate vector) and computing only the sums
/// the metric needs. Throws like FilterInfo::make on invalid parameters, and afckf::Error
/// without truth or when an evaluated estimate is not finite or not unit (a failed run,
/// metrics.hpp), which Objective::evaluate turns into the penalty.
double evaluate_trial(const FilterInfo& filter, const ParamSet& params, const Trial& trial, InitMode init,
                      Metric metric, const std::vector<double>& weights);

/// How the objective is computed. Plain struct with documented defaults (Ceres style).
struct ObjectiveOptions {
  Metric metric = Metric::kPaper;
  /// One weight per metric component (≥ 0, finite, not all 0); empty: default_weights.
  std::vector<double> weights;
  /// Initial attitude of every run: from the first acc/mag sample (no truth used) or the
  /// true first attitude (the paper's set-up).
  InitMode init = InitMode::kFirstSample;
  /// Worker threads for the trials of one evaluation (0: all cores). The value does not
  /// depend on it.
  unsigned threads = 0;
  /// Objective of an invalid or non-finite parameter set (plus the distance outside the
  /// bounds); far above any attitude error in degrees, finite so optimisers cope.
  double invalid_penalty = 1e6;

  /// Empty when usable; else a message naming the offending field.
  std::string validate() const;
  /// The weights in use (defaults when `weights` is empty).
  std::vector<double> effective_weights() const;
};

/// Result of one objective evaluation.
struct Evaluation {
  double value = 0.0;             ///< mean weighted error over trials, or the penalty
  bool valid = true;              ///< false when the penalty was returned
  std::string invalid_reason;     ///< validate()'s message or "non-finite error in <trial>"
  std::vector<double> per_trial;  ///< weighted error per trial (empty when invalid)
};

/// The objective over a fixed set of trials. Keeps a pool of worker threads; evaluate()
/// is not re-entrant (one caller at a time).
class Objective {
 public:
  /// Throws afckf::Error when the options are invalid, there are no trials, or a trial has
  /// no ground truth. The trials must outlive the objective.
  Objective(const FilterInfo& filter, std::vector<const Trial*> trials, ObjectiveOptions options);
  Objective(const Objective&) = delete;
  Objective& operator=(const Objective&) = delete;

  /// The objective at `params` (a complete set for the filter's schema). `distance_outside`
  /// is added to the penalty when the set is invalid.
  Evaluation evaluate(const ParamSet& params, double distance_outside = 0.0) const;

  std::size_t trial_count() const { return trials_.size(); }
  const ObjectiveOptions& options() const { return options_; }

 private:
  const FilterInfo& filter_;
  std::vector<const Trial*> trials_;
  ObjectiveOptions options_;
  std::vector<double> weights_;
  std::unique_ptr<ThreadPool> pool_;  // parallel_for is not const; evaluate() is
};

}  // namespace afckf::tuning
