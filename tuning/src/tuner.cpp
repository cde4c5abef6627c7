// The NLopt driver: the budget split between the phases and the record of every evaluation.
#include "afckf/tuning/tuner.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>

#include "afckf/core/error.hpp"
#include "afckf/core/progress.hpp"
#include "format.hpp"
#include "nlopt_phase.hpp"

namespace afckf::tuning {

std::string TunerOptions::validate() const {
  if (std::string why = objective.validate(); !why.empty()) return why;
  if (max_evals < 2)
    return "max_evals must be >= 2 (the defaults and at least one trial point), got " + std::to_string(max_evals);
  if (!std::isfinite(max_time_s) || max_time_s <= 0.0) return "max_time_s must be finite and > 0";
  if (!(global_fraction > 0.0 && global_fraction < 1.0)) return "global_fraction must be in (0, 1)";
  return {};
}

namespace {

using Clock = std::chrono::steady_clock;

/// Everything the NLopt callback needs; records every evaluation.
class Run {
 public:
  Run(const SearchSpace& space, const Objective& objective, const TunerOptions& options, Summary& summary)
      : space_(space),
        objective_(objective),
        options_(options),
        summary_(summary),
        start_(Clock::now()),
        progress_(options.progress_label.empty() ? "" : options.progress_label + ": ", options.show_progress) {}

  double elapsed() const { return std::chrono::duration<double>(Clock::now() - start_).count(); }
  double time_left() const { return options_.max_time_s - elapsed(); }
  int evaluations() const { return static_cast<int>(summary_.trace.size()); }
  int evaluations_left() const { return options_.max_evals - evaluations(); }
  const std::vector<double>& best_unit() const { return best_unit_; }
  bool best_valid() const { return best_valid_; }

  void set_phase(std::string phase) {
    phase_ = std::move(phase);
    stop_reason_ = "forced stop";
  }
  const std::string& stop_reason() const { return stop_reason_; }

  /// Evaluates `params` exactly (the defaults: not through the unit mapping).
  void evaluate_params(const ParamSet& params) {
    const Evaluation e = objective_.evaluate(params, 0.0);
    record(e, params, space_.unit_point(params));
  }

  double evaluate_unit(const std::vector<double>& u) {
    // When the whole run's budget is spent: nlopt::forced_stop makes NLopt's C++ wrapper
    // stop the optimiser and throw it again from optimize() (without our message, hence
    // stop_reason).
    if (evaluations_left() <= 0) {
      stop_reason_ = "stopped: evaluation budget reached";
      throw nlopt::forced_stop();
    }
    if (time_left() <= 0.0) {
      stop_reason_ = "stopped: time budget reached";
      throw nlopt::forced_stop();
    }
    const ParamSet params = space_.params_at(u);
    const Evaluation e = objective_.evaluate(params, SearchSpace::distance_outside(u));
    record(e, params, u);
    return e.value;
  }

  static double callback(const std::vector<double>& u, std::vector<double>& /*grad: derivative-free*/, void* data) {
    return static_cast<Run*>(data)->evaluate_unit(u);
  }

  void finish_progress() { progress_.done(); }

 private:
  void record(const Evaluation& e, const ParamSet& params, const std::vector<double>& u) {
    const bool first = summary_.trace.empty();
    if (!e.valid) ++summary_.invalid_evaluations;
    // A valid point beats any invalid one (a failed run's penalty is no score); among equals,
    // strictly better only: ties keep the earlier point, so the result is deterministic.
    if (first || (e.valid && !best_valid_) || (e.valid == best_valid_ && e.value < summary_.best_train)) {
      best_valid_ = e.valid;
      summary_.best_train = e.value;
      summary_.best = params;
      summary_.best_train_per_trial = e.per_trial;
      best_unit_ = u;
    }
    if (first) {
      summary_.initial_train_valid = e.valid;
      summary_.initial_train_invalid_reason = e.invalid_reason;
      summary_.initial_train = e.value;
      summary_.initial_train_per_trial = e.per_trial;
    }
    TraceEntry entry;
    entry.evaluation = static_cast<int>(summary_.trace.size());
    entry.objective = e.value;
    entry.best = summary_.best_train;
    entry.elapsed_s = elapsed();
    entry.phase = phase_;
    summary_.trace.push_back(entry);
    if (phase_ == "global") ++summary_.global_evaluations;
    if (phase_ == "local") ++summary_.local_evaluations;
    show_progress(entry.elapsed_s);
  }

  void show_progress(double now) {
    // A few updates a second: a small objective is evaluated thousands of times a second.
    if (shown_once_ && now - last_shown_s_ < 0.2) return;
    last_shown_s_ = now;
    shown_once_ = true;
    progress_.update(static_cast<std::size_t>(evaluations()), static_cast<std::size_t>(options_.max_evals),
                     phase_ + " best " + detail::fixed(summary_.best_train, 6) + " (defaults " +
                         detail::fixed(summary_.initial_train, 6) + ")");
  }

  const SearchSpace& space_;
  const Objective& objective_;
  const TunerOptions& options_;
  Summary& summary_;
  Clock::time_point start_;
  Progress progress_;
  std::string phase_ = "defaults";
  std::string stop_reason_ = "forced stop";
  std::vector<double> best_unit_;
  bool best_valid_ = false;
  double last_shown_s_ = 0.0;
  bool shown_once_ = false;
};

/// Runs one NLopt phase from the best point so far; returns a description of how it ended.
std::string run_phase(Run& run, nlopt::opt& opt) {
  opt.set_min_objective(&Run::callback, &run);
  std::vector<double> x = run.best_unit();
  double f = 0.0;
  try {
    return detail::nlopt_result_name(opt.optimize(x, f));
  } catch (const nlopt::roundoff_limited&) {
    return "roundoff limited";
  } catch (const nlopt::forced_stop&) {
    return run.stop_reason();
  } catch (const std::exception& e) {
    return std::string("failed: ") + e.what();
  }
}

/// The search space of `options` for `filter`: from options.start (the defaults when none).
/// Throws afckf::Error when the start point is not of the filter's schema or is invalid.
SearchSpace search_space(const FilterInfo& filter, const TunerOptions& options) {
  if (options.start) {
    if (const std::string why = filter.validate(*options.start); !why.empty())
      throw Error("tuning " + filter.name + ": the start point: " + why);
  }
  return SearchSpace(options.start ? *options.start : filter.defaults(), options.free_names, options.fixes,
                     options.bounds, options.held);
}

/// The settings part of a Summary, before any evaluation.
Summary start_summary(const FilterInfo& filter, const std::vector<const Trial*>& train,
                      const std::vector<const Trial*>& test, const TunerOptions& options, const SearchSpace& space) {
  Summary s;
  s.filter = filter.name;
  s.algorithm = options.algorithm;
  s.metric = metric_name(options.objective.metric);
  s.weights = options.objective.effective_weights();
  s.aggregate = aggregate_name(options.objective.aggregate);
  s.init = options.objective.init == InitMode::kTruth ? "truth" : "first";
  s.seed = options.seed;
  s.max_evals = options.max_evals;
  s.max_time_s = options.max_time_s;
  for (const Trial* t : train) s.train_trials.push_back(t->name);
  for (const Trial* t : test) s.test_trials.push_back(t->name);
  s.free_parameters = space.dimensions();
  s.initial = space.base();
  return s;
}

/// The global phase: `global_fraction` of what is left when a local polish follows, all of
/// it otherwise. Returns how it ended ("" when there was no budget for it).
std::string global_phase(Run& run, const detail::AlgorithmChoice& algorithm, const TunerOptions& options, unsigned n) {
  const int budget = algorithm.local ? static_cast<int>(std::lround(options.global_fraction * run.evaluations_left()))
                                     : run.evaluations_left();
  const double seconds = algorithm.local ? options.global_fraction * run.time_left() : run.time_left();
  if (budget <= 0 || seconds <= 0.0) return {};
  run.set_phase("global");
  nlopt::opt opt = detail::make_optimizer(*algorithm.global, n, budget, seconds);
  if (*algorithm.global == nlopt::G_MLSL_LDS) {
    // Each MLSL local search is a short BOBYQA run, so several starts fit the budget.
    nlopt::opt local =
        detail::make_optimizer(nlopt::LN_BOBYQA, n, std::max(static_cast<int>(4 * n + 10), budget / 8), 0.0);
    local.set_xtol_abs(1e-3);
    local.set_ftol_rel(1e-4);
    opt.set_local_optimizer(local);
  }
  return run_phase(run, opt);
}

/// The local phase with everything that is left. Returns how it ended ("" when nothing was).
std::string local_phase(Run& run, const detail::AlgorithmChoice& algorithm, unsigned n) {
  const int budget = run.evaluations_left();
  const double seconds = run.time_left();
  if (budget <= 0 || seconds <= 0.0) return {};
  run.set_phase("local");
  nlopt::opt opt = detail::make_optimizer(*algorithm.local, n, budget, seconds);
  // A polish after a global phase searches near its best point; a local-only run starts
  // wider. Stops when steps shrink below 1e-6 of the normalised range.
  opt.set_initial_step(algorithm.global ? 0.1 : 0.25);
  opt.set_xtol_abs(1e-6);
  return run_phase(run, opt);
}

/// The start and best points on the test trials.
void evaluate_on_test(const FilterInfo& filter, const std::vector<const Trial*>& test, const TunerOptions& options,
                      Summary& s) {
  if (test.empty()) return;
  const Objective test_objective(filter, test, options.objective);
  const Evaluation initial = test_objective.evaluate(s.initial);
  const Evaluation best = test_objective.evaluate(s.best);
  s.initial_test = initial.value;
  s.best_test = best.value;
  s.initial_test_valid = initial.valid;
  s.best_test_valid = best.valid;
  s.initial_test_per_trial = initial.per_trial;
  s.best_test_per_trial = best.per_trial;
}

}  // namespace

Summary tune(const FilterInfo& filter, const std::vector<const Trial*>& train, const std::vector<const Trial*>& test,
             const TunerOptions& options) {
  if (const std::string why = options.validate(); !why.empty()) throw Error("tuning options: " + why);
  const detail::AlgorithmChoice algorithm = detail::parse_algorithm(options.algorithm);
  const SearchSpace space = search_space(filter, options);
  const Objective objective(filter, train, options.objective);
  Summary s = start_summary(filter, train, test, options, space);

  nlopt::srand(static_cast<unsigned long>(options.seed));
  Run run(space, objective, options, s);
  run.evaluate_params(s.initial);  // evaluation 0: the start point (the defaults, with the fixes)
  const unsigned n = options.evaluate_only ? 0u : static_cast<unsigned>(space.size());
  if (n > 0 && algorithm.global) s.global_termination = global_phase(run, algorithm, options, n);
  if (n > 0 && algorithm.local) s.local_termination = local_phase(run, algorithm, n);
  s.evaluations = run.evaluations();
  run.finish_progress();
  // The penalty is no result: a set whose run failed is never handed out as the tuned one.
  if (!run.best_valid())
    throw Error("tuning " + filter.name + ": none of the " + std::to_string(s.evaluations) +
                " parameter sets tried gives a valid objective on the training trials (the defaults: " +
                s.initial_train_invalid_reason + "); no parameters to write");

  evaluate_on_test(filter, test, options, s);
  s.elapsed_s = run.elapsed();
  return s;
}

CrossValidationSummary cross_validate(const FilterInfo& filter, const std::vector<const Trial*>& trials, int folds,
                                      const TunerOptions& options) {
  if (folds < 2 || static_cast<std::size_t>(folds) > trials.size())
    throw Error("--folds " + std::to_string(folds) + ": needs 2 <= K <= number of trials (" +
                std::to_string(trials.size()) + ")");
  CrossValidationSummary cv;
  cv.folds = folds;
  for (int k = 0; k < folds; ++k) {
    std::vector<const Trial*> train, heldout;
    for (std::size_t i = 0; i < trials.size(); ++i)
      (static_cast<int>(i % static_cast<std::size_t>(folds)) == k ? heldout : train).push_back(trials[i]);
    TunerOptions fold_options = options;
    fold_options.progress_label = options.progress_label + (options.progress_label.empty() ? "" : " ") + "fold " +
                                  std::to_string(k + 1) + "/" + std::to_string(folds);
    cv.runs.push_back(tune(filter, train, heldout, fold_options));
    cv.mean_initial_heldout += *cv.runs.back().initial_test / folds;
    cv.mean_best_heldout += *cv.runs.back().best_test / folds;
    cv.initial_heldout_valid = cv.initial_heldout_valid && cv.runs.back().initial_test_valid;
    cv.best_heldout_valid = cv.best_heldout_valid && cv.runs.back().best_test_valid;
  }
  return cv;
}

}  // namespace afckf::tuning

namespace afckf::tuning {

GroupCrossValidation cross_validate_groups(const FilterInfo& filter, const std::vector<const Trial*>& trials,
                                           const std::vector<std::string>& groups, const TunerOptions& options,
                                           const Summary& in_sample, const FoldCallback& on_fold_done) {
  if (groups.size() != trials.size())
    throw Error("cross_validate_groups: " + std::to_string(trials.size()) + " trials but " +
                std::to_string(groups.size()) + " group labels");
  GroupCrossValidation cv;
  cv.filter = filter.name;
  cv.metric = metric_name(options.objective.metric);
  for (const Trial* t : trials) cv.trials.push_back(t->name);
  if (cv.trials != in_sample.train_trials)
    throw Error("cross_validate_groups: the in-sample run was tuned on other trials than the ones given");
  cv.trial_group = groups;
  cv.in_sample_parameters = in_sample.best;
  for (const auto& g : groups)
    if (std::find(cv.groups.begin(), cv.groups.end(), g) == cv.groups.end()) cv.groups.push_back(g);
  if (cv.groups.size() < 2)
    throw Error("--folds group: the " + std::to_string(trials.size()) + " trials form " +
                std::to_string(cv.groups.size()) + " group (" + (cv.groups.empty() ? "" : cv.groups.front()) +
                "); leaving one group out needs at least 2");

  const double nan = std::numeric_limits<double>::quiet_NaN();
  auto column = [&](const std::vector<double>& per_trial) {
    return per_trial.size() == trials.size() ? per_trial : std::vector<double>(trials.size(), nan);
  };
  cv.defaults = column(in_sample.initial_train_per_trial);
  cv.in_sample = column(in_sample.best_train_per_trial);
  const SearchSpace space = search_space(filter, options);
  cv.evaluate_only = options.evaluate_only || space.size() == 0;
  if (cv.evaluate_only) {
    cv.out_of_group = cv.in_sample;
  } else {
    cv.out_of_group.assign(trials.size(), nan);
    for (std::size_t g = 0; g < cv.groups.size(); ++g) {
      std::vector<const Trial*> train, heldout;
      std::vector<std::size_t> heldout_index;
      for (std::size_t i = 0; i < trials.size(); ++i) {
        if (groups[i] == cv.groups[g]) {
          heldout.push_back(trials[i]);
          heldout_index.push_back(i);
        } else {
          train.push_back(trials[i]);
        }
      }
      TunerOptions group_options = options;
      group_options.progress_label = options.progress_label + (options.progress_label.empty() ? "" : " ") + "without " +
                                     cv.groups[g] + " (" + std::to_string(g + 1) + "/" +
                                     std::to_string(cv.groups.size()) + ")";
      cv.runs.push_back(tune(filter, train, heldout, group_options));
      const std::vector<double> scored = cv.runs.back().best_test_per_trial;
      if (scored.size() == heldout.size())
        for (std::size_t k = 0; k < heldout.size(); ++k) cv.out_of_group[heldout_index[k]] = scored[k];
      if (on_fold_done) on_fold_done(g + 1, cv.groups.size(), cv.groups[g], cv.runs.back());
    }
  }
  const std::vector<std::size_t> index = cv.group_indices();
  auto means = [&](const std::vector<double>& col) {
    const GroupMeans g = group_means(col, index, cv.groups.size());
    return GroupCrossValidation::Means{g.over_values, g.over_groups, g.of_group[g.worst], cv.groups[g.worst]};
  };
  cv.defaults_means = means(cv.defaults);
  cv.in_sample_means = means(cv.in_sample);
  cv.out_of_group_means = means(cv.out_of_group);
  return cv;
}

std::vector<std::size_t> GroupCrossValidation::group_indices() const {
  std::vector<std::size_t> index;
  for (const auto& name : trial_group)
    index.push_back(static_cast<std::size_t>(std::find(groups.begin(), groups.end(), name) - groups.begin()));
  return index;
}

double GroupCrossValidation::group_mean(const std::vector<double>& column, std::size_t g) const {
  return group_means(column, group_indices(), groups.size()).of_group.at(g);
}

double GroupCrossValidation::ratio() const { return out_of_group_means.trials / in_sample_means.trials; }
double GroupCrossValidation::group_ratio() const { return out_of_group_means.groups / in_sample_means.groups; }

}  // namespace afckf::tuning
