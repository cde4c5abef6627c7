// The reports of a tuning run: one line, Markdown, the trace CSV and the INI eval reads back.
#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

#include "afckf/core/text.hpp"
#include "afckf/tuning/tuner.hpp"
#include "format.hpp"

namespace afckf::tuning {

using detail::fixed;
using detail::join_numbers;
using detail::objective_text;
using detail::percent;

double Summary::train_improvement() const {
  if (!initial_train_valid) return std::numeric_limits<double>::quiet_NaN();
  return initial_train != 0.0 ? (initial_train - best_train) / initial_train : 0.0;
}

std::optional<double> Summary::test_improvement() const {
  if (!initial_test || !best_test) return std::nullopt;
  if (!initial_test_valid || !best_test_valid) return std::numeric_limits<double>::quiet_NaN();
  return *initial_test != 0.0 ? (*initial_test - *best_test) / *initial_test : 0.0;
}

std::string Summary::brief_report() const {
  std::ostringstream os;
  os << filter << ": train " << objective_text(initial_train, initial_train_valid, 4) << " -> "
     << fixed(best_train, 4) << " (improvement " << percent(train_improvement()) << ")";
  if (best_test)
    os << ", test " << objective_text(*initial_test, initial_test_valid, 4) << " -> "
       << objective_text(*best_test, best_test_valid, 4) << " (improvement " << percent(*test_improvement()) << ")";
  if (!initial_train_valid) os << "; the defaults failed: " << initial_train_invalid_reason;
  os << "; " << evaluations << " evaluations in " << fixed(elapsed_s, 1) << " s (" << algorithm << ", metric " << metric
     << ")";
  return os.str();
}

namespace {

void settings_table(const Summary& s, std::ostream& os) {
  os << "| setting | value |\n|---|---|\n";
  const std::string over = s.aggregate == "groups"        ? "mean over groups of the group means"
                           : s.aggregate == "worst-group" ? "largest group mean"
                                                          : "mean over trials";
  os << "| metric | " << s.metric << " (weights " << join_numbers(s.weights) << "; " << over << ", degrees) |\n";
  os << "| algorithm | " << s.algorithm << " |\n";
  os << "| initial attitude | " << s.init << " |\n";
  os << "| seed | " << s.seed << " |\n";
  os << "| evaluation budget | " << s.max_evals << " |\n";
  os << "| time budget | " << fixed(s.max_time_s, 1) << " s |\n";
  os << "| evaluations | " << s.evaluations << " (global " << s.global_evaluations << ", local " << s.local_evaluations
     << ", invalid " << s.invalid_evaluations << ") |\n";
  os << "| elapsed | " << fixed(s.elapsed_s, 2) << " s |\n";
  if (!s.global_termination.empty()) os << "| global phase ended | " << s.global_termination << " |\n";
  if (!s.local_termination.empty()) os << "| local phase ended | " << s.local_termination << " |\n";
  // The "defaults" of the tables below are the start point's values.
  if (!s.start.empty()) os << "| start point (the tables' defaults) | " << s.start << " |\n";
  os << "| train trials | " << join(s.train_trials, ", ") << " |\n";
  if (!s.test_trials.empty()) os << "| test trials | " << join(s.test_trials, ", ") << " |\n";
}

void objective_tables(const Summary& s, std::ostream& os) {
  os << "\n## Objective\n\n| set | defaults | tuned | improvement |\n|---|---:|---:|---:|\n";
  os << "| train | " << objective_text(s.initial_train, s.initial_train_valid, 6) << " | " << fixed(s.best_train, 6)
     << " | " << percent(s.train_improvement()) << " |\n";
  if (s.best_test)
    os << "| test | " << objective_text(*s.initial_test, s.initial_test_valid, 6) << " | "
       << objective_text(*s.best_test, s.best_test_valid, 6) << " | " << percent(*s.test_improvement()) << " |\n";

  os << "\n## Per trial\n\n| set | trial | defaults | tuned |\n|---|---|---:|---:|\n";
  auto rows = [&](const char* set, const std::vector<std::string>& names, const std::vector<double>& a,
                  const std::vector<double>& b) {
    for (std::size_t i = 0; i < names.size(); ++i)
      os << "| " << set << " | " << names[i] << " | " << (i < a.size() ? fixed(a[i], 4) : "invalid") << " | "
         << (i < b.size() ? fixed(b[i], 4) : "invalid") << " |\n";
  };
  rows("train", s.train_trials, s.initial_train_per_trial, s.best_train_per_trial);
  rows("test", s.test_trials, s.initial_test_per_trial, s.best_test_per_trial);
}

void parameter_table(const Summary& s, std::ostream& os) {
  os << "\n## Parameters\n\n| parameter | free | default | tuned | search range | scale | unit |\n"
        "|---|---|---:|---:|---|---|---|\n";
  for (const auto& spec : s.best.schema()) {
    const auto it = std::find_if(s.free_parameters.begin(), s.free_parameters.end(),
                                 [&](const SearchDimension& d) { return d.name == spec.name; });
    const bool is_free = it != s.free_parameters.end();
    os << "| " << spec.name << " | " << (is_free ? "yes" : "no") << " | " << format_exact(s.initial.get(spec.name))
       << " | " << format_exact(s.best.get(spec.name)) << " | "
       << (is_free ? detail::range_text(it->lower, it->upper) : std::string("fixed")) << " | "
       << (spec.scale == ParamScale::kLog ? "log" : "linear")
       << (spec.kind == ParamKind::kInteger   ? ", integer"
           : spec.kind == ParamKind::kBoolean ? ", boolean"
                                              : "")
       << " | " << spec.unit << " |\n";
  }
}

}  // namespace

std::string Summary::full_report() const {
  std::ostringstream os;
  os << "# Tuning report: " << filter << "\n\n" << brief_report() << "\n\n";
  settings_table(*this, os);
  objective_tables(*this, os);
  parameter_table(*this, os);
  return os.str();
}

std::string Summary::trace_csv() const {
  std::ostringstream os;
  os << "evaluation,objective,best,elapsed_s,phase\n";
  for (const auto& e : trace)
    os << e.evaluation << "," << format_exact(e.objective) << "," << format_exact(e.best) << ","
       << fixed(e.elapsed_s, 4) << "," << e.phase << "\n";
  return os.str();
}

std::string Summary::best_ini() const {
  std::ostringstream os;
  os << "afckf tune: filter " << filter << ", metric " << metric << " (weights " << join_numbers(weights) << ")"
     << (aggregate == "trials" ? std::string() : ", aggregate " + aggregate) << ", init " << init << "\n";
  os << "algorithm " << algorithm << ", max evals " << max_evals << ", max time " << fixed(max_time_s, 1) << " s, seed "
     << seed << "\n";
  if (!start.empty()) os << "start point (the defaults below): " << start << "\n";
  os << "train objective: defaults " << (initial_train_valid ? format_exact(initial_train) : "failed") << ", tuned "
     << format_exact(best_train) << " ("
     << train_trials.size() << " trials: " << join(train_trials, " ") << ")\n";
  if (best_test)
    os << "test objective: defaults " << (initial_test_valid ? format_exact(*initial_test) : "failed") << ", tuned "
       << (best_test_valid ? format_exact(*best_test) : "failed") << " ("
       << test_trials.size() << " trials: " << join(test_trials, " ") << ")\n";
  os << evaluations << " evaluations in " << fixed(elapsed_s, 1) << " s";
  return best.to_ini(os.str());
}

std::string CrossValidationSummary::report() const {
  std::ostringstream os;
  os << "## " << folds << "-fold cross-validation over trials (trial i in fold i mod " << folds << ")\n\n";
  os << "| fold | held-out trials | train defaults | train tuned | held-out defaults | held-out tuned |\n"
        "|---:|---|---:|---:|---:|---:|\n";
  for (std::size_t k = 0; k < runs.size(); ++k) {
    const Summary& r = runs[k];
    os << "| " << k + 1 << " | " << join(r.test_trials, ", ") << " | "
       << objective_text(r.initial_train, r.initial_train_valid, 4) << " | " << fixed(r.best_train, 4) << " | "
       << objective_text(*r.initial_test, r.initial_test_valid, 4) << " | "
       << objective_text(*r.best_test, r.best_test_valid, 4) << " |\n";
  }
  const double gain = !initial_heldout_valid || !best_heldout_valid ? std::numeric_limits<double>::quiet_NaN()
                     : mean_initial_heldout != 0.0 ? (mean_initial_heldout - mean_best_heldout) / mean_initial_heldout
                                                   : 0.0;
  os << "\nMean held-out objective: defaults " << objective_text(mean_initial_heldout, initial_heldout_valid, 4)
     << ", tuned " << objective_text(mean_best_heldout, best_heldout_valid, 4) << " (improvement " << percent(gain)
     << ")\n";
  return os.str();
}

namespace {

/// A mean in a report: 4 decimals, or "failed" when a run in it failed (NaN).
std::string mean_text(double v) { return std::isnan(v) ? std::string("failed") : fixed(v, 4); }
/// A number in the CSV: exact, or empty when a run in it failed.
std::string csv_number(double v) { return std::isnan(v) ? std::string() : format_exact(v); }
std::string ratio_text(double r) { return std::isfinite(r) ? fixed(r, 3) : std::string("n/a"); }

}  // namespace

std::string GroupCrossValidation::report() const {
  std::ostringstream os;
  os << "## Leave-one-group-out cross-validation (" << groups.size() << " groups)\n\n";
  if (evaluate_only)
    os << "Nothing is tuned (no free parameter): every column is the start point, scored per group; no "
          "parameter was chosen on any group, so the out-of-group error is the in-sample one.\n\n";
  else
    os << "Each group is held out once: " << filter << " is tuned on the other groups' trials and scored on the "
       << "held-out group's. In-sample: the set tuned on all " << trials.size()
       << " trials, scored on the same trials. Errors: the metric's (" << metric
       << ") weighted error per trial; means over trials and over groups (each group weighs the same).\n\n";
  os << "| mean | defaults | in-sample tuned | out-of-group tuned |\n|---|---:|---:|---:|\n";
  os << "| over " << trials.size() << " trials | " << mean_text(defaults_means.trials) << " | "
     << mean_text(in_sample_means.trials) << " | " << mean_text(out_of_group_means.trials) << " |\n";
  os << "| over " << groups.size() << " groups | " << mean_text(defaults_means.groups) << " | "
     << mean_text(in_sample_means.groups) << " | " << mean_text(out_of_group_means.groups) << " |\n";
  auto worst = [](const Means& m) { return mean_text(m.worst) + " (" + m.worst_group + ")"; };
  os << "| worst group | " << worst(defaults_means) << " | " << worst(in_sample_means) << " | "
     << worst(out_of_group_means) << " |\n\n";
  os << "Out-of-group / in-sample: " << ratio_text(ratio()) << " (mean over trials), " << ratio_text(group_ratio())
     << " (mean over groups).\n\n";
  os << "| group | trials | defaults | in-sample tuned | out-of-group tuned |\n|---|---:|---:|---:|---:|\n";
  for (std::size_t g = 0; g < groups.size(); ++g) {
    const auto n = std::count(trial_group.begin(), trial_group.end(), groups[g]);
    os << "| " << groups[g] << " | " << n << " | " << mean_text(group_mean(defaults, g)) << " | "
       << mean_text(group_mean(in_sample, g)) << " | " << mean_text(group_mean(out_of_group, g)) << " |\n";
  }
  if (runs.empty()) return os.str();
  // The free parameters each held-out run chose: how far the choice moves with the data.
  os << "\nFree parameters tuned without each group (in-sample: tuned on all trials):\n\n| held out |";
  const auto& dims = runs.front().free_parameters;
  for (const auto& d : dims) os << " " << d.name << " |";
  os << "\n|---|" << [&] {
    std::string s;
    for (std::size_t i = 0; i < dims.size(); ++i) s += "---:|";
    return s;
  }() << "\n";
  for (std::size_t g = 0; g <= runs.size(); ++g) {  // the last row: in-sample
    const Summary* r = g < runs.size() ? &runs[g] : nullptr;
    os << "| " << (r ? groups[g] : std::string("(in-sample)")) << " |";
    for (const auto& d : dims) os << " " << (r ? format_exact(r->best.get(d.name)) : format_exact(in_sample_parameters.get(d.name))) << " |";
    os << "\n";
  }
  return os.str();
}

std::string GroupCrossValidation::csv() const {
  std::ostringstream os;
  os << "group,trials,defaults,in_sample,out_of_group\n";
  for (std::size_t g = 0; g < groups.size(); ++g)
    os << groups[g] << "," << std::count(trial_group.begin(), trial_group.end(), groups[g]) << ","
       << csv_number(group_mean(defaults, g)) << "," << csv_number(group_mean(in_sample, g)) << ","
       << csv_number(group_mean(out_of_group, g)) << "\n";
  os << "mean over trials," << trials.size() << "," << csv_number(defaults_means.trials) << ","
     << csv_number(in_sample_means.trials) << "," << csv_number(out_of_group_means.trials) << "\n";
  os << "mean over groups," << trials.size() << "," << csv_number(defaults_means.groups) << ","
     << csv_number(in_sample_means.groups) << "," << csv_number(out_of_group_means.groups) << "\n";
  os << "worst group," << trials.size() << "," << csv_number(defaults_means.worst) << ","
     << csv_number(in_sample_means.worst) << "," << csv_number(out_of_group_means.worst) << "\n";
  return os.str();
}

}  // namespace afckf::tuning
