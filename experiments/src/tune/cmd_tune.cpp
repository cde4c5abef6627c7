// afckf tune: tune filter parameters against ground truth with NLopt.
#include <algorithm>
#include <boost/program_options.hpp>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <iostream>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>

#include "afckf/core/error.hpp"
#include "afckf/core/io.hpp"
#include "afckf/core/output.hpp"
#include "afckf/core/progress.hpp"
#include "afckf/core/text.hpp"
#include "afckf/filters/builtin.hpp"
#include "afckf/tuning/tuner.hpp"
#include "common/cli_common.hpp"
#include "common/commands.hpp"
#include "common/trial_groups.hpp"
#include "common/trial_source.hpp"
#include "common/usage_error.hpp"

namespace po = boost::program_options;

namespace afckf::cli {

namespace {

/// The command line of `afckf tune`, as given.
struct TuneArgs {
  /// --filter, --params, --params-dir, --set, --calibration: parsed and applied as by eval.
  FilterOptions filter_options;
  std::vector<std::string> train_specs, test_specs, fixes, free_lists, bounds;
  std::string metric = "paper", weights, algorithm = "direct+bobyqa", init = "first", out;
  std::string folds_text = "0", aggregate = "trials";
  int max_evals = 800, folds = 0;  ///< folds: K of --folds K (0: off or group)
  bool group_folds = false;        ///< --folds group
  bool evaluate_only = false;
  double max_time = 480.0, global_fraction = 0.6;
  std::uint64_t seed = 1;
  unsigned threads = 0;
  bool all = false;
};

po::options_description describe_options(TuneArgs& a) {
  po::options_description opts(
      "afckf tune: tune filter parameters against ground truth with NLopt\n\n"
      "Objective: mean over the training trials (or over groups, --aggregate) of the metric's weighted\n"
      "error, degrees (paper: w_roll RMS roll + w_pitch RMS pitch + w_yaw RMS yaw; broad-total;\n"
      "broad-heading-inclination: w_h heading + w_i inclination RMSE; inclination).\n"
      "Free parameters: every tunable one of the registry schema, searched in normalised [0,1]\n"
      "coordinates (log-scale ones through log).\n"
      "Budget: the start point is evaluated first; the global phase gets --global-fraction of the\n"
      "remaining evaluations and time, the local polish (from the best point so far) the rest.\n"
      "Trial SPECs: FILE.csv, FILE.hdf5, DIR (its .csv/.hdf5/.h5 files), group:GROUP:DIR (the trials\n"
      "DIR/trials.json puts in GROUP), broad and broad:GROUP (the BROAD folder $AFCKF_BROAD_DIR),\n"
      "sim:SCENARIO:SEED[:DURATION_S], sim:SCENARIO:A-B[:DURATION_S]; a file named like a form is ./NAME.\n"
      "Start point: the defaults, over them --params-dir and --params files, --set, and\n"
      "--calibration's omega1_m, omega2_m where none of those gave them (read as `afckf eval` reads\n"
      "them). A parameter given by --set (or --fix) is held at that value and not searched; a file\n"
      "only sets where the search of a free parameter starts (docs/tuning.md). The reports'\n"
      "\"defaults\" are the start point.\n"
      "Writes DIR/NAME.ini (read by `afckf eval --params NAME=FILE` / `--params-dir DIR`),\n"
      "DIR/NAME.trace.csv, DIR/NAME.report.md, and DIR/summary.md with --all.\n\nOptions");
  opts.add_options()("help,h", "show this help");
  a.filter_options.add_to(
      opts,
      "In tune: applied to the training and test trials before tuning; omega1_m/omega2_m are then start "
      "values, not searched unless named in --free (they are not tunable).",
      " In tune: the parameter is held at the value (not searched) in every run; to only start the search "
      "there, give it in a --params file.",
      "filter(s) to tune, NAME[,NAME...]");
  opts.add_options()("all", "tune every registered filter on the same trials, one after the other")(
      "train", po::value(&a.train_specs)->multitoken(), "training trial SPECs (required)")(
      "test", po::value(&a.test_specs)->multitoken(), "held-out test trial SPECs (reported, never tuned on)")(
      "metric", po::value(&a.metric)->default_value("paper"),
      "paper | broad-total | broad-heading-inclination | inclination")(
      "weights", po::value(&a.weights), "weights of the metric's components, a,b,c (default all 1)")(
      "algorithm", po::value(&a.algorithm)->default_value("direct+bobyqa"),
      "GLOBAL+LOCAL, GLOBAL or LOCAL; GLOBAL: direct (GN_DIRECT_L), crs2 (GN_CRS2_LM), mlsl (G_MLSL_LDS "
      "with BOBYQA); LOCAL: bobyqa (LN_BOBYQA), sbplx (LN_SBPLX)")(
      "max-evals", po::value(&a.max_evals)->default_value(800),
      "objective evaluations per tuning run (defaults included)")(
      "max-time", real_value(&a.max_time, 480.0),
      "wall-clock budget in s for all tuning runs of the command: with --all or several filters each "
      "gets the time still left divided by the filters still to tune; with --folds K each filter's share "
      "is split over its K+1 runs (G+1 with --folds group and G groups)")(
      "global-fraction", real_value(&a.global_fraction, 0.6), "share of evaluations and time for the global phase")(
      "seed", po::value(&a.seed)->default_value(1), "seed of NLopt's random numbers (nlopt::srand)")(
      "threads", po::value(&a.threads)->default_value(0),
      "worker threads over trials (0: all cores); the result does not depend on it")(
      "init", po::value(&a.init)->default_value("first"), "initial attitude: 'first' (acc/mag) or 'truth'")(
      "fix", po::value(&a.fixes)->multitoken(),
      "name=value: the same as --set FILTER.name=value for every tuned filter: held at the value "
      "(repeatable; kept as the command-line form of the Python afckf.tune(fix=...))")(
      "free", po::value(&a.free_lists)->multitoken(),
      "name[,name...]: free exactly these parameters (may include non-tunable ones)")(
      "bounds", po::value(&a.bounds)->multitoken(), "name=LO:HI: narrow a free parameter's range (repeatable)")(
      "folds", po::value(&a.folds_text)->default_value("0"),
      "K >= 2: also K-fold cross-validation over the training trials (tune on K-1 folds, evaluate on "
      "the held-out one, report the mean held-out objective); 'group': leave one motion group out at a "
      "time (BROAD motion class, simulated scenario, CSV '# group =' key; see docs/tuning.md), tune on "
      "the others, score on it: in-sample vs out-of-group error per filter and group "
      "(NAME.report.md, cross_validation.csv/.json)")(
      "aggregate", po::value(&a.aggregate)->default_value("trials"),
      "objective over the trials: 'trials' (mean over trials), 'groups' (mean of the group means: every "
      "motion group weighs the same) or 'worst-group' (the largest group mean)")(
      "evaluate-only",
      "tune nothing: score the start point (--params, --set, --fix, --calibration) on the trials; with --folds group, "
      "per group")("out", po::value(&a.out), "output directory (required)");
  return opts;
}

/// Throws UsageError on a missing or contradictory option.
void check_args(const TuneArgs& a) {
  if (a.all && !a.filter_options.filters.empty()) throw UsageError("give either --all or --filter, not both");
  if (!a.all && a.filter_options.filters.empty()) throw UsageError("--filter NAME or --all is required");
  if (a.train_specs.empty()) throw UsageError("--train SPEC... is required");
  if (a.out.empty()) throw UsageError("--out DIR is required");
  if (a.folds == 1 || a.folds < 0) throw UsageError("--folds must be 0 (off), >= 2 or 'group'");
  if (!(a.max_time > 0.0)) throw UsageError("--max-time must be > 0");
}

/// The tuner options of the command line (the time budget is the whole command's; each run
/// gets its share in tune_filter). Throws afckf::Error when they are invalid.
tuning::TunerOptions tuner_options(const TuneArgs& a) {
  tuning::TunerOptions options;
  options.objective.metric = tuning::parse_metric(a.metric);
  if (!a.weights.empty()) options.objective.weights = tuning::parse_weights(a.weights);
  options.objective.init = parse_init_mode(a.init);
  options.objective.threads = a.threads;
  options.algorithm = a.algorithm;
  options.max_evals = a.max_evals;
  options.global_fraction = a.global_fraction;
  options.seed = a.seed;
  options.free_names = split_list(a.free_lists);
  options.fixes = a.fixes;
  options.bounds = a.bounds;
  options.show_progress = stderr_is_terminal();
  options.max_time_s = a.max_time;
  // The aggregate is set once the trials' groups are known (cmd_tune); parsed here so that a
  // misspelt one is refused before any trial is loaded.
  tuning::parse_aggregate(a.aggregate);
  options.evaluate_only = a.evaluate_only;
  if (const std::string why = options.validate(); !why.empty()) throw Error(why);
  return options;
}

std::vector<const Trial*> pointers(const std::vector<Trial>& trials) {
  std::vector<const Trial*> out;
  for (const auto& t : trials) out.push_back(&t);
  return out;
}

/// The result of one filter: its tuning run and, with --folds group, its leave-one-group-out run.
struct FilterResult {
  tuning::Summary summary;
  std::optional<tuning::GroupCrossValidation> groups;
};

/// Tunes one filter (and cross-validates it with --folds), writes NAME.ini, NAME.trace.csv
/// and NAME.report.md to `out` (the staging folder of --out) and prints the one-line report.
FilterResult tune_filter(const FilterInfo& info, const TuneArgs& a, tuning::TunerOptions run_options,
                         const std::vector<Trial>& train, const std::vector<Trial>& test,
                         const std::vector<std::string>& train_groups, const std::string& start,
                         const OutputDirectory& out) {
  run_options.progress_label = info.name;
  std::string cv_report;
  if (a.folds > 0) {
    const auto cv = tuning::cross_validate(info, pointers(train), a.folds, run_options);
    cv_report = cv.report();
    std::cout << info.name << ": " << a.folds << "-fold mean held-out objective "
              << (cv.initial_heldout_valid ? fixed(cv.mean_initial_heldout, 4) : std::string("failed")) << " -> "
              << (cv.best_heldout_valid ? fixed(cv.mean_best_heldout, 4) : std::string("failed")) << "\n";
  }
  FilterResult result{tuning::tune(info, pointers(train), pointers(test), run_options), std::nullopt};
  result.summary.start = start;
  const tuning::Summary& summary = result.summary;
  if (a.group_folds) {
    std::cerr << "afckf tune: " << info.name << ": tuned on all " << train.size() << " trials (in-sample) in "
              << fixed(summary.elapsed_s, 1) << " s; now leaving each group out\n";
    result.groups = tuning::cross_validate_groups(
        info, pointers(train), train_groups, run_options, summary,
        [&](std::size_t done, std::size_t total, const std::string& group, const tuning::Summary& run) {
          std::cerr << "afckf tune: " << info.name << ": group " << done << "/" << total << " (" << group
                    << ") held out: train " << (run.initial_train_valid ? fixed(run.initial_train, 4) : "failed")
                    << " -> " << fixed(run.best_train, 4) << ", held-out "
                    << (run.best_test_valid ? fixed(*run.best_test, 4) : "failed") << ", " << fixed(run.elapsed_s, 1)
                    << " s\n";
        });
    cv_report = result.groups->report();
    const auto& g = *result.groups;
    // A mean over a failed run is no number: "failed", as in the report.
    auto mean = [](double v) { return std::isnan(v) ? std::string("failed") : fixed(v, 4); };
    auto ratio = [](double r) { return std::isfinite(r) ? fixed(r, 3) : std::string("n/a"); };
    std::cout << info.name << ": in-sample " << mean(g.in_sample_means.trials) << ", out-of-group "
              << mean(g.out_of_group_means.trials) << " (mean over trials; ratio " << ratio(g.ratio())
              << "), over groups " << mean(g.in_sample_means.groups) << " -> " << mean(g.out_of_group_means.groups)
              << " (ratio " << ratio(g.group_ratio()) << ")\n";
  }
  write_file_atomic(out.file(info.name + ".ini"), summary.best_ini());
  write_file_atomic(out.file(info.name + ".trace.csv"), summary.trace_csv());
  write_file_atomic(out.file(info.name + ".report.md"),
                    summary.full_report() + (cv_report.empty() ? "" : "\n" + cv_report));
  std::cout << summary.brief_report() << "\n" << std::flush;
  return result;
}

/// A number of the JSON: null when a run in it failed (NaN).
nlohmann::json json_number(double v) { return std::isnan(v) ? nlohmann::json() : nlohmann::json(v); }

nlohmann::json means_json(const tuning::GroupCrossValidation::Means& m) {
  return {{"mean_over_trials", json_number(m.trials)},
          {"mean_over_groups", json_number(m.groups)},
          {"worst_group", {{"name", m.worst_group}, {"mean", json_number(m.worst)}}}};
}

/// DIR/cross_validation.csv and .json: every filter's leave-one-group-out result.
void write_group_results(const TuneArgs& a, const std::vector<FilterResult>& results, const RunMetadata& meta,
                         const OutputDirectory& out) {
  std::ostringstream csv;
  nlohmann::json doc{{"metric", a.metric}, {"aggregate", a.aggregate}, {"max_evals", a.max_evals},
                     {"seed", a.seed},     {"init", a.init},           {"filters", nlohmann::json::array()}};
  bool header = true;
  for (const auto& r : results) {
    const auto& g = *r.groups;
    const std::string body = g.csv();
    const auto first_newline = body.find('\n');
    if (header) csv << "filter," << body.substr(0, first_newline + 1);
    header = false;
    std::istringstream lines(body.substr(first_newline + 1));
    for (std::string line; std::getline(lines, line);) csv << g.filter << "," << line << "\n";
    nlohmann::json f{{"filter", g.filter},
                     {"evaluate_only", g.evaluate_only},
                     {"defaults", means_json(g.defaults_means)},
                     {"in_sample", means_json(g.in_sample_means)},
                     {"out_of_group", means_json(g.out_of_group_means)},
                     {"ratio_over_trials", json_number(g.ratio())},
                     {"ratio_over_groups", json_number(g.group_ratio())},
                     {"groups", nlohmann::json::array()},
                     {"trials", nlohmann::json::array()}};
    for (std::size_t k = 0; k < g.groups.size(); ++k) {
      nlohmann::json members = nlohmann::json::array();
      for (std::size_t i = 0; i < g.trials.size(); ++i)
        if (g.trial_group[i] == g.groups[k]) members.push_back(g.trials[i]);
      f["groups"].push_back({{"name", g.groups[k]},
                             {"trials", members},
                             {"defaults", json_number(g.group_mean(g.defaults, k))},
                             {"in_sample", json_number(g.group_mean(g.in_sample, k))},
                             {"out_of_group", json_number(g.group_mean(g.out_of_group, k))}});
    }
    for (std::size_t i = 0; i < g.trials.size(); ++i)
      f["trials"].push_back({{"name", g.trials[i]},
                             {"group", g.trial_group[i]},
                             {"defaults", json_number(g.defaults[i])},
                             {"in_sample", json_number(g.in_sample[i])},
                             {"out_of_group", json_number(g.out_of_group[i])}});
    doc["filters"].push_back(f);
  }
  write_file_atomic(out.file("cross_validation.csv"), csv.str());
  write_file_atomic(out.file("cross_validation.json"), json_text(with_metadata(meta, nlohmann::ordered_json(doc))));
}

/// The leave-one-group-out table of summary.md, one row per filter.
std::string group_summary_table(const std::vector<FilterResult>& results) {
  std::ostringstream os;
  auto value = [](double v) { return std::isnan(v) ? std::string("failed") : fixed(v, 4); };
  auto ratio = [](double r) { return std::isfinite(r) ? fixed(r, 3) : std::string("n/a"); };
  os << "| filter | in-sample (trials) | out-of-group (trials) | ratio | in-sample (groups) | out-of-group (groups) "
        "| ratio | worst group out-of-group |\n|---|---:|---:|---:|---:|---:|---:|---|\n";
  for (const auto& r : results) {
    const auto& g = *r.groups;
    os << "| " << g.filter << " | " << value(g.in_sample_means.trials) << " | " << value(g.out_of_group_means.trials)
       << " | " << ratio(g.ratio()) << " | " << value(g.in_sample_means.groups) << " | "
       << value(g.out_of_group_means.groups) << " | " << ratio(g.group_ratio()) << " | "
       << g.out_of_group_means.worst_group << " " << value(g.out_of_group_means.worst) << " |\n";
  }
  return os.str();
}

std::string summary_table(const std::vector<tuning::Summary>& runs) {
  std::ostringstream os;
  os << "| filter | train defaults | train tuned | train gain | test defaults | test tuned | test gain | "
        "evaluations | time s |\n|---|---:|---:|---:|---:|---:|---:|---:|---:|\n";
  // A value that is the penalty (a failed run) is no number to print, nor to improve on.
  auto value = [](double v, bool valid) { return valid ? fixed(v, 4) : std::string("failed"); };
  auto gain = [](double fraction) { return std::isfinite(fraction) ? fixed(100.0 * fraction, 2) + " %" : "n/a"; };
  for (const auto& r : runs) {
    os << "| " << r.filter << " | " << value(r.initial_train, r.initial_train_valid) << " | " << fixed(r.best_train, 4)
       << " | " << gain(r.train_improvement()) << " | ";
    if (r.best_test)
      os << value(*r.initial_test, r.initial_test_valid) << " | " << value(*r.best_test, r.best_test_valid) << " | "
         << gain(*r.test_improvement()) << " | ";
    else os << "– | – | – | ";
    os << r.evaluations << " | " << fixed(r.elapsed_s, 1) << " |\n";
  }
  return os.str();
}

/// DIR/summary.md (and the table on stdout) when several filters were tuned.
void write_summary(const TuneArgs& a, const std::vector<FilterResult>& filter_results, std::size_t train_count,
                   std::size_t test_count, double seconds, const OutputDirectory& out) {
  std::vector<tuning::Summary> results;
  for (const auto& r : filter_results) results.push_back(r.summary);
  std::ostringstream os;
  os << "# Tuning summary\n\nMetric " << a.metric << ", algorithm " << a.algorithm << ", " << a.max_evals
     << " evaluations and a shared " << fixed(a.max_time, 0) << " s budget, seed " << a.seed << ", init " << a.init
     << "; train: " << train_count << " trials, test: " << test_count << " trials. Total " << fixed(seconds, 1)
     << " s.\n\n"
     << summary_table(results);
  if (a.group_folds)
    os << "\n## Leave-one-group-out cross-validation\n\nMean weighted error of the set tuned on all training "
          "trials (in-sample) and of each trial's set tuned without its group (out-of-group); per-group "
          "tables in NAME.report.md, every number in cross_validation.csv/.json.\n\n"
       << group_summary_table(filter_results);
  write_file_atomic(out.file("summary.md"), os.str());
  std::cout << "\n" << summary_table(results);
  if (a.group_folds) std::cout << "\n" << group_summary_table(filter_results);
}

/// The parameters of `values` that --set gave (load_parameters applies --set, and only it, as
/// ParamSource::kCommandLine): tune holds them at their values.
std::vector<std::string> set_parameters(const ParamSet& values) {
  std::vector<std::string> names;
  for (const ParamSpec& spec : values.schema())
    if (values.origin(spec.name).source == ParamSource::kCommandLine) names.push_back(spec.name);
  return names;
}

double seconds_since(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

/// The motion groups of the training and test trials together (the objective of either may
/// average over groups), entered into grouped.objective.trial_groups; returns the training
/// trials' groups, in their order. One name, one group: the objective keys groups by trial
/// name. Throws afckf::Error when --folds group finds fewer than 2 groups.
std::vector<std::string> assign_groups(const TuneArgs& a, const std::vector<Trial>& train,
                                       const std::vector<Trial>& test, tuning::TunerOptions& grouped) {
  std::vector<const Trial*> both = pointers(train);
  for (const Trial& t : test) both.push_back(&t);
  const std::vector<std::string> labels = trial_groups(both, std::cerr);
  for (std::size_t i = 0; i < both.size(); ++i) {
    const auto [at, added] = grouped.objective.trial_groups.emplace(both[i]->name, labels[i]);
    if (!added && at->second != labels[i])
      throw Error("trial name " + both[i]->name + " is given twice, in groups " + at->second + " and " + labels[i] +
                  ": the groups are keyed by trial name");
  }
  std::vector<std::string> train_groups(labels.begin(), labels.begin() + static_cast<std::ptrdiff_t>(train.size()));
  std::vector<std::string> distinct = train_groups;
  std::sort(distinct.begin(), distinct.end());
  distinct.erase(std::unique(distinct.begin(), distinct.end()), distinct.end());
  std::cerr << "afckf tune: " << distinct.size() << " groups among the training trials: " << join(distinct, ", ")
            << "\n";
  if (a.group_folds && distinct.size() < 2)
    throw Error("--folds group: the " + std::to_string(train.size()) + " training trials are all in group " +
                (distinct.empty() ? std::string("?") : distinct.front()) +
                "; leaving one group out needs trials of at least 2 groups (see docs/tuning.md for how trials "
                "are grouped)");
  return train_groups;
}

/// Tunes each filter of `names` in turn from its start point; the time still left is shared
/// equally by the filters still to tune, so a filter that stops early on its evaluation
/// budget leaves its time to the others.
std::vector<FilterResult> tune_filters(const TuneArgs& a, const Registry& registry,
                                       const std::vector<std::string>& names,
                                       const std::map<std::string, ParamSet>& starts,
                                       const tuning::TunerOptions& grouped, const std::vector<Trial>& train,
                                       const std::vector<Trial>& test, const std::vector<std::string>& train_groups,
                                       std::chrono::steady_clock::time_point command_start,
                                       const OutputDirectory& out) {
  std::vector<FilterResult> results;
  // With --folds group each filter runs once on all trials and once without each group.
  std::size_t group_count = 0;
  if (a.group_folds) {
    std::vector<std::string> distinct = train_groups;
    std::sort(distinct.begin(), distinct.end());
    group_count = static_cast<std::size_t>(std::unique(distinct.begin(), distinct.end()) - distinct.begin());
  }
  for (std::size_t f = 0; f < names.size(); ++f) {
    const double share =
        std::max(1.0, (a.max_time - seconds_since(command_start)) / static_cast<double>(names.size() - f));
    tuning::TunerOptions run_options = grouped;
    const std::size_t runs = a.folds > 0 ? static_cast<std::size_t>(a.folds) + 1 : a.group_folds ? group_count + 1 : 1;
    run_options.max_time_s = share / static_cast<double>(runs);
    run_options.start = starts.at(names[f]);
    run_options.held = set_parameters(*run_options.start);
    const std::string start = describe_parameter_origins(starts, {names[f]});
    results.push_back(tune_filter(registry.get(names[f]), a, run_options, train, test, train_groups, start, out));
  }
  return results;
}

}  // namespace

int cmd_tune(int argc, char** argv) {
  TuneArgs a;
  const po::options_description opts = describe_options(a);
  po::variables_map vm;
  if (!parse_options(argc, argv, opts, vm)) return 0;  // --help printed
  a.all = vm.count("all") != 0;
  a.evaluate_only = vm.count("evaluate-only") != 0;
  if (a.folds_text == "group") {
    a.group_folds = true;
  } else if (const auto k = parse_integer(a.folds_text, 0, 1'000'000)) {
    a.folds = static_cast<int>(*k);
  } else {
    throw UsageError("--folds '" + excerpt(a.folds_text) + "': expected 0 (off), a number K >= 2 or 'group'");
  }
  check_args(a);
  const Registry& registry = builtin_registry();
  const auto names = a.all ? registry.names() : a.filter_options.names(registry);
  // The start point of each filter, as eval reads its parameters (calibration below).
  std::map<std::string, ParamSet> starts = a.filter_options.parameters(registry, names);
  // Every error of these is an option's (--metric, --weights, --algorithm, --free, --bounds...).
  const tuning::TunerOptions options = as_usage([&] { return tuner_options(a); });
  // --free, --fix, --bounds and --set against each filter's schema, before any trial is read:
  // the search space tune_filter makes later from the same start point and options.
  for (const std::string& name : names)
    as_usage([&] {
      (void)tuning::SearchSpace(starts.at(name), options.free_names, options.fixes, options.bounds,
                                set_parameters(starts.at(name)));
    });
  // Every file goes into a staging folder that replaces --out as a whole at the end.
  OutputDirectory out(a.out);

  const auto load_start = std::chrono::steady_clock::now();
  {
    // The bound on simulated samples holds for the command, training and test trials together.
    std::vector<std::string> all = a.train_specs;
    all.insert(all.end(), a.test_specs.begin(), a.test_specs.end());
    as_usage([&] { check_simulated_samples(all); });  // a malformed sim: spec is the command line's
  }
  std::vector<Trial> train = load_trial_specs(a.train_specs, a.threads);
  std::vector<Trial> test = load_trial_specs(a.test_specs, a.threads);
  std::cerr << "afckf tune: " << train.size() << " training and " << test.size() << " test trials loaded in "
            << fixed(seconds_since(load_start), 1) << " s\n";
  apply_calibration_option(a.filter_options, registry, {&train, &test}, starts, std::cerr);
  tuning::TunerOptions grouped = options;
  grouped.objective.aggregate = tuning::parse_aggregate(a.aggregate);
  std::vector<std::string> train_groups;
  if (a.group_folds || grouped.objective.aggregate != tuning::Aggregate::kTrials)
    train_groups = assign_groups(a, train, test, grouped);
  if (const std::string why = grouped.validate(); !why.empty()) throw Error(why);
  if (a.folds > 0 && static_cast<std::size_t>(a.folds) > train.size())
    throw Error("--folds " + std::to_string(a.folds) + " exceeds the number of training trials (" +
                std::to_string(train.size()) + ")");

  const auto command_start = std::chrono::steady_clock::now();
  const std::vector<FilterResult> results =
      tune_filters(a, registry, names, starts, grouped, train, test, train_groups, command_start, out);
  // The parameters are each filter's start point (its tuned values are in NAME.ini).
  if (a.group_folds) write_group_results(a, results, {"tune", settings_json(vm), parameters_json(starts)}, out);
  if (names.size() > 1) write_summary(a, results, train.size(), test.size(), seconds_since(command_start), out);
  out.commit();
  return 0;
}

}  // namespace afckf::cli
