#pragma once
// Tuning of any registered filter's parameters against ground truth with NLopt.
//
// The paper tunes β, ρ, α, ϑ and the fuzzy gains by hand; here every filter, the AFCKF
// and each baseline, is tuned the same way so the comparison is fair:
//
//   objective(p) = (1/N) Σ_trials  e(trial, p)        (mean over the training trials)
//   e            = Σ_c w_c · RMS_c                    (the metric's components, degrees)
//
// with the metric one of
//   paper                      w_roll·RMS roll + w_pitch·RMS pitch + w_yaw·RMS yaw (Z-Y-X
//                              Euler errors, paper Tables I–IV), default weights 1,1,1;
//   broad-total                w·total RMSE (BROAD), default 1;
//   broad-heading-inclination  w_h·heading RMSE + w_i·inclination RMSE, default 1,1;
//   inclination                w·inclination RMSE, default 1.
// The mean (not the plain sum) over trials keeps train, test and held-out folds of
// different sizes on one scale. Per-trial errors are computed in parallel and summed in
// trial order, so the value does not depend on the thread count (bitwise).
//
// Search space: the registry schema of the filter (bounds, linear/log scale, integer
// flag); by default every `tunable` parameter is free and the others keep their value.
// `fix` and `free` narrow it, `bounds` narrows a range. The optimiser works in normalised
// coordinates u ∈ [0, 1] per free parameter: linear x = lo + u (hi − lo), log
// x = lo (hi/lo)^u; integer parameters are rounded (and clamped into the bounds).
//
// Parameter sets the filter rejects (FilterInfo::validate) and non-finite errors get the
// finite penalty `invalid_penalty` plus the normalised distance outside the bounds, so the
// optimiser is steered back and never crashes.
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
#include <iosfwd>
#include <optional>
#include <string>
#include <vector>

#include "afckf/core/metrics.hpp"
#include "afckf/core/params.hpp"
#include "afckf/core/registry.hpp"
#include "afckf/core/runner.hpp"
#include "afckf/core/types.hpp"

namespace afckf::tuning {

enum class Metric { kPaper, kBroadTotal, kBroadHeadingInclination, kInclination };

/// "paper" | "broad-total" | "broad-heading-inclination" | "inclination"; throws
/// std::invalid_argument listing the valid names.
Metric parse_metric(const std::string& text);
std::string metric_name(Metric metric);
/// Names of the metric's weighted components, in weight order (e.g. roll, pitch, yaw).
std::vector<std::string> metric_components(Metric metric);
/// Default weights (all 1), one per component.
std::vector<double> default_weights(Metric metric);
/// "1,1,0.5" → {1, 1, 0.5}; throws std::invalid_argument on a malformed number.
std::vector<double> parse_weights(const std::string& text);

/// The weighted error of one trial, degrees (see the header comment).
double trial_error(const ErrorMetrics& metrics, Metric metric, const std::vector<double>& weights);

/// The weighted error of `filter` with `params` on one trial: bitwise equal to
/// trial_error(compute_metrics(trial, run_filter(filter, params, trial, init)), ...), but
/// streamed (no estimate vector) and computing only the sums the metric needs. Throws
/// like FilterInfo::make on invalid parameters and std::invalid_argument without truth.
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

  /// True when usable; else false with the reason in *error.
  bool IsValid(std::string* error) const;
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
  /// Throws std::invalid_argument when the options are invalid, there are no trials, or a
  /// trial has no ground truth. The trials must outlive the objective.
  Objective(const FilterInfo& filter, std::vector<const Trial*> trials, ObjectiveOptions options);
  ~Objective();
  Objective(const Objective&) = delete;
  Objective& operator=(const Objective&) = delete;

  /// The objective at `params` (a complete set for the filter's schema). `distance_outside`
  /// is added to the penalty when the set is invalid.
  Evaluation evaluate(const ParamSet& params, double distance_outside = 0.0) const;

  std::size_t trial_count() const { return trials_.size(); }
  const ObjectiveOptions& options() const { return options_; }

 private:
  struct Pool;
  const FilterInfo& filter_;
  std::vector<const Trial*> trials_;
  ObjectiveOptions options_;
  std::vector<double> weights_;
  Pool* pool_;
};

/// One free dimension of the search.
struct SearchDimension {
  std::string name;
  double lower = 0.0;
  double upper = 1.0;
  ParamScale scale = ParamScale::kLinear;
  bool integer = false;
};

/// The free parameters (in schema order) and the values of all the others.
class SearchSpace {
 public:
  /// Builds the space from the filter's schema, starting from `base` (its values are those
  /// of the fixed parameters and the start point of the free ones):
  ///  - free: every `tunable` parameter, or exactly the names in `free_names` when given
  ///    (which may include non-tunable ones);
  ///  - `fixes` ("name=value") set a value and remove the name from the free set;
  ///  - `bounds` ("name=LO:HI") narrow a free parameter's range within its schema bounds.
  /// Throws std::invalid_argument with a clear message on an unknown name (listing the
  /// valid ones), a name both fixed and freed, a malformed entry, a fixed value outside
  /// the schema bounds, or invalid bounds (non-finite, lo ≥ hi, log scale with lo ≤ 0,
  /// outside the schema's, an integer range with no whole number).
  SearchSpace(const ParamSet& base, const std::vector<std::string>& free_names,
              const std::vector<std::string>& fixes, const std::vector<std::string>& bounds);

  std::size_t size() const { return dims_.size(); }
  const std::vector<SearchDimension>& dimensions() const { return dims_; }
  /// `base` with the fixes applied (the values of every non-free parameter).
  const ParamSet& base() const { return base_; }

  /// Parameter value of dimension k at normalised coordinate u (clamped to [0, 1]).
  double value_at(std::size_t k, double u) const;
  /// Normalised coordinate of a value (clamped to [0, 1]).
  double unit_of(std::size_t k, double value) const;
  /// Complete parameter set at normalised point u (size() entries).
  ParamSet params_at(const std::vector<double>& u) const;
  /// Normalised coordinates of the free parameters of `params`.
  std::vector<double> unit_point(const ParamSet& params) const;
  /// Σ over free parameters of how far u lies outside [0, 1] (0 inside the box).
  static double distance_outside(const std::vector<double>& u);

 private:
  ParamSet base_;
  std::vector<SearchDimension> dims_;
};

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
  /// Progress lines go here (nullptr: none). When `progress_is_terminal`, one line is
  /// updated in place with '\r'; otherwise a line every `progress_interval_s`.
  std::ostream* progress = nullptr;
  bool progress_is_terminal = false;
  double progress_interval_s = 5.0;
  /// Prefix of progress lines, e.g. the filter name.
  std::string progress_label;

  bool IsValid(std::string* error) const;
};

/// One objective evaluation of a run.
struct TraceEntry {
  int evaluation = 0;     ///< 0: the defaults
  double objective = 0.0;
  double best = 0.0;      ///< best so far, this entry included
  double elapsed_s = 0.0;
  std::string phase;      ///< "defaults", "global" or "local"
};

/// Results of a run (Ceres-style Summary).
struct Summary {
  std::string filter;
  std::string algorithm;
  std::string metric;
  std::vector<double> weights;
  std::string init;
  std::uint64_t seed = 0;
  int max_evals = 0;
  double max_time_s = 0.0;
  std::vector<std::string> train_trials, test_trials;
  std::vector<SearchDimension> free_parameters;

  ParamSet initial;  ///< the start point (defaults with the fixes)
  ParamSet best;     ///< best parameters found (== initial when nothing better was seen)
  double initial_train = 0.0, best_train = 0.0;
  std::optional<double> initial_test, best_test;  ///< when test trials were given
  std::vector<double> initial_train_per_trial, best_train_per_trial;
  std::vector<double> initial_test_per_trial, best_test_per_trial;

  int evaluations = 0;         ///< objective evaluations on the training set
  int global_evaluations = 0;
  int local_evaluations = 0;
  int invalid_evaluations = 0; ///< evaluations that returned the penalty
  double elapsed_s = 0.0;
  std::string global_termination;  ///< NLopt's result of the global phase ("" if none)
  std::string local_termination;   ///< NLopt's result of the local phase ("" if none)
  std::vector<TraceEntry> trace;

  /// Relative improvement (initial − best)/initial on train / test, 0 when initial is 0.
  double train_improvement() const;
  std::optional<double> test_improvement() const;

  std::string BriefReport() const;  ///< one line
  std::string FullReport() const;   ///< Markdown: settings, objectives, parameters
  std::string TraceCsv() const;     ///< evaluation,objective,best,elapsed_s,phase
  /// The best parameters in ParamSet::to_ini form with a header comment giving the
  /// objective values, the settings and the seed.
  std::string BestIni() const;
};

/// Tunes `filter` on `train`, and evaluates the start and best points on `test` (may be
/// empty). Throws std::invalid_argument on invalid options or search space; NLopt failures
/// end a phase (its result is recorded) but the best point seen is still returned.
Summary tune(const FilterInfo& filter, const std::vector<const Trial*>& train,
             const std::vector<const Trial*>& test, const TunerOptions& options);

/// K-fold cross-validation over trials: trial i belongs to fold i mod K; each fold is
/// held out once, the filter tuned on the others and evaluated on it.
struct CrossValidationSummary {
  int folds = 0;
  std::vector<Summary> runs;  ///< one per fold; its test set is the held-out fold
  double mean_initial_heldout = 0.0;  ///< mean over folds of the start point's held-out objective
  double mean_best_heldout = 0.0;     ///< mean over folds of the tuned held-out objective
  std::string Report() const;  ///< Markdown table, one row per fold, and the means
};

/// Throws std::invalid_argument unless 2 ≤ folds ≤ trials.size().
CrossValidationSummary cross_validate(const FilterInfo& filter, const std::vector<const Trial*>& trials,
                                      int folds, const TunerOptions& options);

}  // namespace afckf::tuning
