#pragma once
// Tuning of any registered filter's parameters against ground truth with NLopt.
//
// The paper tunes β, ρ, α, ϑ and the fuzzy gains by hand; here every filter, the AFCKF
// and each baseline, is tuned the same way so the comparison is fair: NLopt minimises the
// objective (objective.hpp: the mean over the training trials of a weighted error,
// metric.hpp) over the search space (search_space.hpp: the registry schema, in normalised
// coordinates).
//
// Algorithms (`algorithm`): "GLOBAL+LOCAL", "GLOBAL" or "LOCAL" with GLOBAL one of direct
// (NLopt GN_DIRECT_L), crs2 (GN_CRS2_LM), mlsl (G_MLSL_LDS with LN_BOBYQA as its local
// optimiser) and LOCAL one of bobyqa (LN_BOBYQA) or sbplx (LN_SBPLX). Default
// "direct+bobyqa". Budget: the defaults are evaluated first (evaluation 0); then the
// global phase gets `global_fraction` (default 0.6) of the remaining evaluations and of
// the time, and the local polish starts from the best point seen so far (defaults
// included) with everything that is left. A local-only algorithm starts at the defaults
// with the whole budget. The result is the best point ever evaluated, so it is never worse
// than the defaults on the training set.
//
// Reproducibility: nlopt::srand(seed) before each run; with the same seed, options and
// trials the result is identical for any thread count, as long as the run ends on the
// evaluation budget or convergence (a run cut by `max_time_s` depends on machine speed).

#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "afckf/core/params.hpp"
#include "afckf/core/registry.hpp"
#include "afckf/core/types.hpp"
#include "afckf/tuning/metric.hpp"
#include "afckf/tuning/objective.hpp"
#include "afckf/tuning/search_space.hpp"

namespace afckf::tuning {

struct TunerOptions {
  ObjectiveOptions objective;
  /// See the header comment; default "direct+bobyqa".
  std::string algorithm = "direct+bobyqa";
  /// Evaluation budget, defaults included (≥ 2).
  int max_evals = 800;
  /// Wall-clock budget, s (> 0). A run cut by it is not reproducible across machines.
  double max_time_s = 300.0;
  /// Share of the budget (evaluations and time) for the global phase, in (0, 1).
  double global_fraction = 0.6;
  /// Seed of NLopt's random numbers (crs2, mlsl).
  std::uint64_t seed = 1;
  /// Narrowing of the search space (see SearchSpace).
  std::vector<std::string> free_names;
  std::vector<std::string> fixes;
  std::vector<std::string> bounds;
  /// The start point: the values of the parameters that are not free and where the search of
  /// the free ones starts (evaluation 0). Nullopt (the default): the filter's defaults. Must be
  /// of the tuned filter's schema (FilterInfo::validate); `fixes` apply on top of it.
  std::optional<ParamSet> start;
  /// Parameters held at the start point's value, never searched (SearchSpace's `held`): the
  /// command line's `--set FILTER.param=value`. Default none.
  std::vector<std::string> held;
  /// Show a progress line (afckf::Progress, on stderr; the command line passes
  /// stderr_is_terminal(), so logs stay clean).
  bool show_progress = false;
  /// Prefix of the progress line, e.g. the filter name.
  std::string progress_label;
  /// No search: only the start point (`start` with the fixes) is evaluated, on the
  /// training and test trials; `best` is the start point. Default false.
  bool evaluate_only = false;

  /// Empty when usable; else a message naming the offending field.
  std::string validate() const;
};

/// One objective evaluation of a run.
struct TraceEntry {
  int evaluation = 0;  ///< 0: the defaults
  double objective = 0.0;
  double best = 0.0;  ///< best so far, this entry included
  double elapsed_s = 0.0;
  std::string phase;  ///< "defaults", "global" or "local"
};

/// Results of a run (Ceres-style Summary).
struct Summary {
  std::string filter;
  std::string algorithm;
  std::string metric;
  std::vector<double> weights;
  std::string aggregate = "trials";  ///< aggregate_name of the objective's aggregate
  std::string init;
  std::uint64_t seed = 0;
  int max_evals = 0;
  double max_time_s = 0.0;
  std::vector<std::string> train_trials, test_trials;
  std::vector<SearchDimension> free_parameters;

  ParamSet initial;  ///< the start point (TunerOptions::start, or the defaults, with the fixes)
  /// What the start point takes from outside the defaults (the command line's --params, --set,
  /// --calibration; describe_parameter_origins' form), "" when nothing: the reports' "defaults"
  /// are then the start point's values, and they say so. Set by the caller, not by tune().
  std::string start;
  ParamSet best;     ///< best parameters found (== initial when nothing better was seen)
  double initial_train = 0.0, best_train = 0.0;
  std::optional<double> initial_test, best_test;  ///< when test trials were given
  /// False when that value is the penalty (Evaluation::valid): a set the filter refuses, or
  /// a failed run (an estimate not finite or not unit). tune() never returns a summary whose
  /// best training value is invalid, so `best` is always a set that ran.
  bool initial_train_valid = true, initial_test_valid = true, best_test_valid = true;
  std::string initial_train_invalid_reason;  ///< Evaluation::invalid_reason of the start point
  std::vector<double> initial_train_per_trial, best_train_per_trial;
  std::vector<double> initial_test_per_trial, best_test_per_trial;

  int evaluations = 0;  ///< objective evaluations on the training set
  int global_evaluations = 0;
  int local_evaluations = 0;
  int invalid_evaluations = 0;  ///< evaluations that returned the penalty
  double elapsed_s = 0.0;
  std::string global_termination;  ///< NLopt's result of the global phase ("" if none)
  std::string local_termination;   ///< NLopt's result of the local phase ("" if none)
  std::vector<TraceEntry> trace;

  /// Relative improvement (initial − best)/initial on train / test, 0 when initial is 0;
  /// NaN when either value is the penalty (no error to improve on; reports print "n/a").
  double train_improvement() const;
  std::optional<double> test_improvement() const;

  std::string brief_report() const;  ///< one line
  std::string full_report() const;   ///< Markdown: settings, objectives, parameters
  std::string trace_csv() const;     ///< evaluation,objective,best,elapsed_s,phase
  /// The best parameters in ParamSet::to_ini form with a header comment giving the
  /// objective values, the settings and the seed.
  std::string best_ini() const;
};

/// Tunes `filter` on `train`, and evaluates the start and best points on `test` (may be
/// empty). Throws afckf::Error on invalid options or search space, and when no point tried
/// (the defaults included) gave a valid objective on `train`; NLopt failures end a phase
/// (its result is recorded) but the best point seen is still returned. A valid point is
/// always preferred to the penalty of an invalid one, whatever their values.
Summary tune(const FilterInfo& filter, const std::vector<const Trial*>& train, const std::vector<const Trial*>& test,
             const TunerOptions& options);

/// K-fold cross-validation over trials: trial i belongs to fold i mod K; each fold is
/// held out once, the filter tuned on the others and evaluated on it.
struct CrossValidationSummary {
  int folds = 0;
  std::vector<Summary> runs;          ///< one per fold; its test set is the held-out fold
  double mean_initial_heldout = 0.0;  ///< mean over folds of the start point's held-out objective
  double mean_best_heldout = 0.0;     ///< mean over folds of the tuned held-out objective
  /// False when a fold's value is the penalty (a failed run): that mean is then no error.
  bool initial_heldout_valid = true, best_heldout_valid = true;
  std::string report() const;         ///< Markdown table, one row per fold, and the means
};

/// Throws afckf::Error unless 2 ≤ folds ≤ trials.size().
CrossValidationSummary cross_validate(const FilterInfo& filter, const std::vector<const Trial*>& trials, int folds,
                                      const TunerOptions& options);

/// Leave-one-group-out cross-validation: how a parameter choice does on a kind of motion
/// it was not chosen on. Each group (a motion class, a simulated scenario) is held out
/// once: the filter is tuned on the other groups and scored on it. Next to that the
/// in-sample error (the set tuned on every trial, scored on the same trials) and the
/// start point's. Errors are the metric's weighted error per trial (ObjectiveOptions;
/// whatever `aggregate` the tuner minimised, the means here are plain means).
struct GroupCrossValidation {
  /// Means of one column: over trials, over groups (each group weighs the same) and the
  /// largest group mean. NaN when a run in it failed (reports print "failed").
  struct Means {
    double trials = 0.0, groups = 0.0, worst = 0.0;
    std::string worst_group;
  };
  std::string filter, metric;
  bool evaluate_only = false;             ///< nothing free: every column is the start point
  std::vector<std::string> trials;        ///< trial names, in order
  std::vector<std::string> trial_group;   ///< group of each trial
  std::vector<std::string> groups;        ///< distinct groups, in the order of their first trial
  std::vector<Summary> runs;              ///< one per group (tuned without it, tested on it); empty when evaluate_only
  ParamSet in_sample_parameters;          ///< the set tuned on all trials
  /// Per trial: the start point, the set tuned on all trials, the set tuned without the
  /// trial's group. NaN where that run failed.
  std::vector<double> defaults, in_sample, out_of_group;
  Means defaults_means, in_sample_means, out_of_group_means;

  /// out-of-group / in-sample mean over trials (NaN when either is no number).
  double ratio() const;
  /// The same with the means over groups.
  double group_ratio() const;
  /// Mean of `column` (defaults, in_sample or out_of_group) over group g's trials.
  double group_mean(const std::vector<double>& column, std::size_t g) const;
  /// The index in `groups` of each trial's group.
  std::vector<std::size_t> group_indices() const;
  /// Markdown: the means and their ratio, one row per group, and the free parameters each
  /// held-out run chose next to the in-sample ones.
  std::string report() const;
  /// group,trials,defaults,in_sample,out_of_group rows, then "mean over trials",
  /// "mean over groups" and "worst group" rows (format_exact numbers; empty when failed).
  std::string csv() const;
};

/// Leave-one-group-out cross-validation of `filter`. `groups[i]` is trial i's group;
/// `in_sample` is tune(filter, trials, ..., options) on the same trials (the caller has it
/// already: its per-trial training errors are the in-sample and start-point columns).
/// With options.evaluate_only, or when the search space has no free parameter, nothing is
/// tuned per group: no parameter is chosen on any group, so the out-of-group error is the
/// in-sample one. Throws afckf::Error when the sizes differ, in_sample was run on other
/// trials, or the trials form fewer than 2 groups.
/// `on_fold_done` (may be empty) is called after each group's run: (done, total, group, run).
using FoldCallback = std::function<void(std::size_t, std::size_t, const std::string&, const Summary&)>;
GroupCrossValidation cross_validate_groups(const FilterInfo& filter, const std::vector<const Trial*>& trials,
                                           const std::vector<std::string>& groups, const TunerOptions& options,
                                           const Summary& in_sample, const FoldCallback& on_fold_done = {});

}  // namespace afckf::tuning
