#include "afckf/core/evaluation.hpp"

#include "afckf/core/error.hpp"

namespace afckf {

std::string EvalResult::failure() const {
  if (!metrics.failed()) return {};
  if (!metrics.refused.empty()) return metrics.refused;
  return "run " + failure_text(metrics);
}

EvalResult evaluate(const EvalJob& job) {
  const Trial& trial = job.trial;
  const bool score = trial.has_truth();
  if (!score && job.require_truth) throw Error(trial.name + ": no ground truth, cannot compute errors");
  if (const std::string why = trial.size_problem(); !why.empty()) throw Error(why);
  if (trial.samples.empty()) throw Error(trial.name + ": trial has no samples");
  bool any_evaluated = false;
  for (std::size_t i = 0; i < trial.size() && !any_evaluated; ++i) any_evaluated = trial.evaluated(i);
  if (!any_evaluated) throw Error(trial.name + ": no samples marked for evaluation");

  EvalResult result;
  result.scored = score;
  std::unique_ptr<Estimator> estimator;
  try {
    estimator = job.filter.make(job.params, trial.sensor);
  } catch (const Error& e) {
    // The values this trial's sensor description resolves are refused: this run fails, the
    // others go on (the failure policy at the top of the header).
    result.metrics = refused_metrics(e.what());
    return result;
  }

  // run_estimator's loop (runner.cpp) with MetricsAccumulator fed as it goes: the same
  // reset, the same order of updates and of sums as compute_metrics over run_filter's
  // estimates, so a streamed score is bitwise the one of the kept estimates.
  estimator->reset(initial_attitude(trial, job.init), start_of(job.init));
  MetricsAccumulator accumulator(job.metrics);
  const bool keep = job.keep_estimates || job.trace != nullptr;
  if (keep) result.estimates.reserve(trial.size());
  std::size_t signal_count = 0;
  if (job.trace != nullptr) {
    const auto signals = estimator->diagnostic_signals();
    job.trace->signals.assign(signals.begin(), signals.end());
    job.trace->values.assign(trial.size() * signals.size(), 0.0);
    signal_count = signals.size();
  }
  std::size_t unscored = 0, unscored_failed = 0;  // without truth: what the accumulator would count
  for (std::size_t i = 0; i < trial.size(); ++i) {
    estimator->update(trial.samples[i]);
    const Quat q = estimator->attitude();
    if (trial.evaluated(i)) {
      if (score) {
        accumulator.add(q, trial.truth[i]);
      } else {
        ++unscored;
        unscored_failed += usable_estimate(q) ? 0 : 1;
      }
    }
    if (keep) result.estimates.push_back(q);
    if (signal_count != 0)
      estimator->read_diagnostics(std::span<double>(job.trace->values.data() + i * signal_count, signal_count));
  }
  if (score) {
    result.metrics = accumulator.result();
  } else {
    // Nothing to score against: every metric NaN (metrics.cpp's one fill, with no refusal),
    // the counts as a scored run has them.
    result.metrics = refused_metrics("");
    result.metrics.samples = unscored;
    result.metrics.failed_samples = unscored_failed;
  }
  return result;
}

}  // namespace afckf
