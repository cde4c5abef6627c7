#include "afckf/tuning/objective.hpp"

#include <algorithm>
#include <cmath>

#include "afckf/core/error.hpp"
#include "afckf/core/text.hpp"
#include "format.hpp"

namespace afckf::tuning {

double evaluate_trial(const FilterInfo& filter, const ParamSet& params, const Trial& trial, InitMode init,
                      Metric metric, const std::vector<double>& weights) {
  if (!trial.has_truth() || trial.truth.size() != trial.samples.size())
    throw Error(trial.name + ": no ground truth for every sample, cannot compute errors");
  // The steps of run_filter + compute_metrics, streamed: no estimate vector.
  const auto estimator = filter.make(params, trial.sensor);
  estimator->reset(initial_attitude(trial, init));
  MetricsAccumulator accumulator(metric_selection(metric));
  for (std::size_t i = 0; i < trial.size(); ++i) {
    estimator->update(trial.samples[i]);
    if (trial.evaluated(i)) accumulator.add(estimator->attitude(), trial.truth[i]);
  }
  if (accumulator.samples() == 0) throw Error(trial.name + ": no samples marked for evaluation");
  const ErrorMetrics m = accumulator.result();
  // A failed run is no score (its metrics are NaN): Objective::evaluate penalises it.
  if (m.failed()) throw Error("run " + failure_text(m));
  return trial_error(m, metric, weights);
}

std::vector<double> ObjectiveOptions::effective_weights() const {
  return weights.empty() ? default_weights(metric) : weights;
}

std::string ObjectiveOptions::validate() const {
  const auto components = metric_components(metric);
  if (!weights.empty()) {
    if (weights.size() != components.size())
      return "metric " + metric_name(metric) + " takes " + std::to_string(components.size()) + " weight(s) (" +
             join(components, ", ") + "), got " + std::to_string(weights.size());
    bool any_positive = false;
    for (double w : weights) {
      if (!std::isfinite(w) || w < 0.0) return "weights must be finite and >= 0, got " + detail::join_numbers(weights);
      any_positive = any_positive || w > 0.0;
    }
    if (!any_positive) return "at least one weight must be > 0";
  }
  if (!std::isfinite(invalid_penalty) || invalid_penalty <= 0.0) return "invalid_penalty must be finite and > 0";
  return {};
}

namespace {

/// Throws afckf::Error unless `trial` can be tuned on: truth for every sample and at least
/// one sample marked for evaluation.
void check_tunable(const Trial* t) {
  if (t == nullptr) throw Error("tuning: null trial");
  if (!t->has_truth())
    throw Error((t->source.empty() ? t->name : t->source) + ": has no ground truth, cannot be used for tuning");
  if (t->truth.size() != t->samples.size()) throw Error(t->name + ": truth and samples differ in length");
  bool any_evaluated = false;
  for (std::size_t i = 0; i < t->size() && !any_evaluated; ++i) any_evaluated = t->evaluated(i);
  if (!any_evaluated) throw Error(t->name + ": no samples marked for evaluation");
}

}  // namespace

Objective::Objective(const FilterInfo& filter, std::vector<const Trial*> trials, ObjectiveOptions options)
    : filter_(filter), trials_(std::move(trials)), options_(std::move(options)) {
  if (const std::string why = options_.validate(); !why.empty()) throw Error("objective options: " + why);
  if (trials_.empty()) throw Error("tuning " + filter_.name + ": no trials to evaluate on");
  for (const Trial* t : trials_) check_tunable(t);
  weights_ = options_.effective_weights();
  // No more threads than trials: a thread per trial is the most one evaluation can use.
  const unsigned threads = std::min<unsigned>(thread_count(options_.threads), static_cast<unsigned>(trials_.size()));
  pool_ = std::make_unique<ThreadPool>(threads);
}

Evaluation Objective::evaluate(const ParamSet& params, double distance_outside) const {
  Evaluation out;
  auto penalty = [&](std::string reason) {
    out.valid = false;
    out.invalid_reason = std::move(reason);
    out.value = options_.invalid_penalty + (std::isfinite(distance_outside) ? std::abs(distance_outside) : 0.0);
    out.per_trial.clear();
    return out;
  };
  const std::string reason = filter_.validate(params);
  if (!reason.empty()) return penalty(reason);

  std::vector<double> errors(trials_.size(), 0.0);
  std::vector<std::string> failures(trials_.size());
  pool_->parallel_for(trials_.size(), [&](std::size_t i) {
    // A failing trial is recorded, not thrown: the optimiser gets the penalty instead.
    try {
      errors[i] = evaluate_trial(filter_, params, *trials_[i], options_.init, options_.metric, weights_);
    } catch (const std::exception& e) {
      failures[i] = e.what();
    } catch (...) {
      failures[i] = "unknown exception";
    }
  });
  // Reduction in trial order: the value does not depend on the thread count.
  double sum = 0.0;
  for (std::size_t i = 0; i < trials_.size(); ++i) {
    if (!failures[i].empty()) return penalty(trials_[i]->name + ": " + failures[i]);
    if (!std::isfinite(errors[i])) return penalty("non-finite error in " + trials_[i]->name);
    sum += errors[i];
  }
  out.value = sum / static_cast<double>(trials_.size());
  out.per_trial = std::move(errors);
  if (!std::isfinite(out.value)) return penalty("non-finite objective");
  return out;
}

}  // namespace afckf::tuning
