#pragma once
// The evaluation step: a filter with its values, on a trial, from a start, to estimates and
// error metrics. Every command (eval, broad, paper, ablate, sweep), the tuner's objective
// and the Python module score runs through evaluate() or score_estimates(), so a run is
// made and scored one way everywhere: the same reset, the same sample order, the same
// arithmetic (MetricsAccumulator), and one failure policy.
//
// Failure policy. A filter that cannot run on the trial (FilterInfo::make refuses the
// values the trial's sensor description resolves, "<filter>: <reason>") or whose estimates
// fail (metrics.hpp: non-finite or not unit) gives an EvalResult whose metrics are failed
// (ErrorMetrics::failed(), every number NaN) with the reason in EvalResult::failure(); the
// caller reports it in that run's row (status filter_failed) and goes on with the others.
// What is wrong with the job itself, not the filter (no ground truth, arrays of different
// lengths, no sample marked for evaluation) throws afckf::Error: it is the caller's input.
//
// A recording without ground truth (a flight log, a phone's CSV) can still be run for its
// estimates: EvalJob::require_truth false makes evaluate() run the filter the same way and
// return EvalResult::scored false, metrics all NaN (nothing to score against) but for
// samples (the evaluated ones) and failed_samples (their estimates usable_estimate refuses,
// which fail the run as for a scored one). `afckf eval --estimates` writes such a run's
// estimates and marks its row no_truth.

#include <string>
#include <vector>

#include "afckf/core/metrics.hpp"
#include "afckf/core/registry.hpp"
#include "afckf/core/runner.hpp"
#include "afckf/core/types.hpp"

namespace afckf {

/// One run: `filter` with `params` (resolved against the trial's sensor by make()) on
/// `trial`, started from the attitude of `init` (start_of(init) says given or estimated).
struct EvalJob {
  const FilterInfo& filter;
  const ParamSet& params;
  const Trial& trial;
  InitMode init = InitMode::kFirstSample;
  /// The metrics to compute (the tuner asks for one group only); the others stay 0.
  MetricSelection metrics = {};
  /// Keep one estimate per sample in EvalResult::estimates (for files, figures); else the
  /// run is streamed and keeps none.
  bool keep_estimates = false;
  /// When set, filled with the estimator's diagnostics per sample (runner.hpp); the
  /// estimates are the same as without it.
  DiagnosticTrace* trace = nullptr;
  /// A trial without ground truth throws (true, the default) or is run unscored (false; see
  /// the top of this header).
  bool require_truth = true;
};

struct EvalResult {
  /// Over the samples the trial marks for evaluation; failed() when the run failed
  /// (ErrorMetrics::refused holds the filter's refusal).
  ErrorMetrics metrics;
  /// One per sample when EvalJob::keep_estimates (empty when the filter refused the trial).
  std::vector<Quat> estimates;
  /// False when the trial had no ground truth (EvalJob::require_truth false): the metrics
  /// are NaN but for samples and failed_samples.
  bool scored = true;

  bool failed() const { return metrics.failed(); }
  /// Empty when the run was scored; else why not: the filter's refusal ("<filter>: ...") or
  /// "run failed (N of M estimates non-finite or not unit)".
  std::string failure() const;
};

/// Runs and scores `job` (see the top of this header for what throws and what fails).
EvalResult evaluate(const EvalJob& job);

}  // namespace afckf
