// afckf tune: tune filter parameters against ground truth with NLopt.
#include <unistd.h>

#include <boost/program_options.hpp>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <sstream>

#include "afckf/core/io.hpp"
#include "afckf/filters/builtin.hpp"
#include "afckf/tuning/tuner.hpp"
#include "cli_common.hpp"
#include "commands.hpp"
#include "trial_source.hpp"

namespace po = boost::program_options;

namespace afckf::cli {

namespace {

std::vector<const Trial*> pointers(const std::vector<Trial>& trials) {
  std::vector<const Trial*> out;
  for (const auto& t : trials) out.push_back(&t);
  return out;
}

std::string summary_table(const std::vector<tuning::Summary>& runs) {
  std::ostringstream os;
  os << "| filter | train defaults | train tuned | train gain | test defaults | test tuned | test gain | "
        "evaluations | time s |\n|---|---:|---:|---:|---:|---:|---:|---:|---:|\n";
  for (const auto& r : runs) {
    os << "| " << r.filter << " | " << fixed(r.initial_train, 4) << " | " << fixed(r.best_train, 4) << " | "
       << fixed(100.0 * r.train_improvement(), 2) << " % | ";
    if (r.best_test)
      os << fixed(*r.initial_test, 4) << " | " << fixed(*r.best_test, 4) << " | "
         << fixed(100.0 * *r.test_improvement(), 2) << " % | ";
    else
      os << "– | – | – | ";
    os << r.evaluations << " | " << fixed(r.elapsed_s, 1) << " |\n";
  }
  return os.str();
}

}  // namespace

int cmd_tune(int argc, char** argv) {
  po::options_description opts(
      "afckf tune: tune filter parameters against ground truth with NLopt\n\n"
      "Objective: mean over the training trials of the metric's weighted error, degrees (paper:\n"
      "w_roll RMS roll + w_pitch RMS pitch + w_yaw RMS yaw; broad-total; broad-heading-inclination:\n"
      "w_h heading + w_i inclination RMSE; inclination). Free parameters: every tunable one of the\n"
      "registry schema, searched in normalised [0,1] coordinates (log-scale ones through log).\n"
      "Budget: the defaults are evaluated first; the global phase gets --global-fraction of the\n"
      "remaining evaluations and time, the local polish (from the best point so far) the rest.\n"
      "Trial SPECs: FILE.csv, FILE.hdf5, sim:SCENARIO:SEED[:DURATION_S], sim:SCENARIO:A-B[:DURATION_S].\n"
      "Writes DIR/NAME.ini (read by `afckf eval --params NAME=FILE` / `--params-dir DIR`),\n"
      "DIR/NAME.trace.csv, DIR/NAME.report.md, and DIR/summary.md with --all.\n\nOptions");
  std::vector<std::string> filters, train_specs, test_specs, fixes, free_lists, bounds;
  std::string metric = "paper", weights, algorithm = "direct+bobyqa", init = "first", out;
  int max_evals = 800, folds = 0;
  double max_time = 480.0, global_fraction = 0.6;
  std::uint64_t seed = 1;
  unsigned threads = 0;
  opts.add_options()("help,h", "show this help")(
      "filter", po::value(&filters)->multitoken(), "filter(s) to tune, NAME[,NAME...]")(
      "all", "tune every registered filter on the same trials, one after the other")(
      "train", po::value(&train_specs)->multitoken(), "training trial SPECs (required)")(
      "test", po::value(&test_specs)->multitoken(), "held-out test trial SPECs (reported, never tuned on)")(
      "metric", po::value(&metric)->default_value("paper"),
      "paper | broad-total | broad-heading-inclination | inclination")(
      "weights", po::value(&weights), "weights of the metric's components, a,b,c (default all 1)")(
      "algorithm", po::value(&algorithm)->default_value("direct+bobyqa"),
      "GLOBAL+LOCAL, GLOBAL or LOCAL; GLOBAL: direct (GN_DIRECT_L), crs2 (GN_CRS2_LM), mlsl (G_MLSL_LDS "
      "with BOBYQA); LOCAL: bobyqa (LN_BOBYQA), sbplx (LN_SBPLX)")(
      "max-evals", po::value(&max_evals)->default_value(800),
      "objective evaluations per tuning run (defaults included)")(
      "max-time", po::value(&max_time)->default_value(480.0),
      "wall-clock budget in s for all tuning runs of the command: with --all or several filters each "
      "gets the time still left divided by the filters still to tune; with --folds K each filter's share "
      "is split over its K+1 runs")(
      "global-fraction", po::value(&global_fraction)->default_value(0.6),
      "share of evaluations and time for the global phase")(
      "seed", po::value(&seed)->default_value(1), "seed of NLopt's random numbers (nlopt::srand)")(
      "threads", po::value(&threads)->default_value(0),
      "worker threads over trials (0: all cores); the result does not depend on it")(
      "init", po::value(&init)->default_value("first"), "initial attitude: 'first' (acc/mag) or 'truth'")(
      "fix", po::value(&fixes)->multitoken(), "name=value: hold a parameter at a value (repeatable)")(
      "free", po::value(&free_lists)->multitoken(),
      "name[,name...]: free exactly these parameters (may include non-tunable ones)")(
      "bounds", po::value(&bounds)->multitoken(), "name=LO:HI: narrow a free parameter's range (repeatable)")(
      "folds", po::value(&folds)->default_value(0),
      "K >= 2: also K-fold cross-validation over the training trials (tune on K-1 folds, evaluate on "
      "the held-out one, report the mean held-out objective)")(
      "out", po::value(&out), "output directory (required)");
  po::variables_map vm;
  if (!parse_options(argc, argv, opts, vm)) return 0;  // --help printed
  const bool all = vm.count("all") != 0;
  if (all && !filters.empty()) throw std::invalid_argument("give either --all or --filter, not both");
  if (!all && filters.empty()) throw std::invalid_argument("--filter NAME or --all is required");
  if (train_specs.empty()) throw std::invalid_argument("--train SPEC... is required");
  if (out.empty()) throw std::invalid_argument("--out DIR is required");
  if (folds == 1 || folds < 0) throw std::invalid_argument("--folds must be 0 (off) or >= 2");
  if (!(max_time > 0.0)) throw std::invalid_argument("--max-time must be > 0");

  const Registry& registry = builtin_registry();
  const auto names = all ? registry.names() : resolve_filters(registry, filters);

  tuning::TunerOptions options;
  options.objective.metric = tuning::parse_metric(metric);
  if (!weights.empty()) options.objective.weights = tuning::parse_weights(weights);
  options.objective.init = parse_init_mode(init);
  options.objective.threads = threads;
  options.algorithm = algorithm;
  options.max_evals = max_evals;
  options.global_fraction = global_fraction;
  options.seed = seed;
  options.free_names = split_list(free_lists);
  options.fixes = fixes;
  options.bounds = bounds;
  options.progress = &std::cerr;
  options.progress_is_terminal = ::isatty(::fileno(stderr)) != 0;
  options.max_time_s = max_time;  // checked here; replaced per run below
  std::string why;
  if (!options.IsValid(&why)) throw std::invalid_argument(why);

  const auto load_start = std::chrono::steady_clock::now();
  const std::vector<Trial> train = load_trial_specs(train_specs, threads);
  const std::vector<Trial> test = load_trial_specs(test_specs, threads);
  const double load_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - load_start).count();
  std::cerr << "afckf tune: " << train.size() << " training and " << test.size() << " test trials loaded in "
            << fixed(load_s, 1) << " s\n";
  if (folds > 0 && static_cast<std::size_t>(folds) > train.size())
    throw std::invalid_argument("--folds " + std::to_string(folds) + " exceeds the number of training trials (" +
                                std::to_string(train.size()) + ")");
  std::filesystem::create_directories(out);

  const auto command_start = std::chrono::steady_clock::now();
  auto seconds_used = [&] {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - command_start).count();
  };
  std::vector<tuning::Summary> results;
  for (std::size_t f = 0; f < names.size(); ++f) {
    const FilterInfo& info = registry.get(names[f]);
    // The time still left, shared equally by the filters still to tune: a filter that
    // stops early on its evaluation budget leaves its time to the others.
    const double share = std::max(1.0, (max_time - seconds_used()) / static_cast<double>(names.size() - f));
    const int runs = folds > 0 ? folds + 1 : 1;
    tuning::TunerOptions run_options = options;
    run_options.max_time_s = share / runs;
    run_options.progress_label = info.name;

    std::string cv_report;
    if (folds > 0) {
      const auto cv = tuning::cross_validate(info, pointers(train), folds, run_options);
      cv_report = cv.Report();
      std::cout << info.name << ": " << folds << "-fold mean held-out objective " << fixed(cv.mean_initial_heldout, 4)
                << " -> " << fixed(cv.mean_best_heldout, 4) << "\n";
    }
    tuning::Summary summary = tuning::tune(info, pointers(train), pointers(test), run_options);
    const std::filesystem::path dir(out);
    write_file_atomic((dir / (info.name + ".ini")).string(), summary.BestIni());
    write_file_atomic((dir / (info.name + ".trace.csv")).string(), summary.TraceCsv());
    write_file_atomic((dir / (info.name + ".report.md")).string(),
                      summary.FullReport() + (cv_report.empty() ? "" : "\n" + cv_report));
    std::cout << summary.BriefReport() << "\n" << std::flush;
    results.push_back(std::move(summary));
  }
  if (names.size() > 1) {
    std::ostringstream os;
    os << "# Tuning summary\n\nMetric " << metric << ", algorithm " << algorithm << ", " << max_evals
       << " evaluations and a shared " << fixed(max_time, 0) << " s budget, seed " << seed << ", init " << init
       << "; train: " << train.size() << " trials, test: " << test.size() << " trials. Total "
       << fixed(seconds_used(), 1) << " s.\n\n"
       << summary_table(results);
    write_file_atomic((std::filesystem::path(out) / "summary.md").string(), os.str());
    std::cout << "\n" << summary_table(results);
  }
  return 0;
}

}  // namespace afckf::cli
