// afckf eval: run filters on trials and print error metrics.
#include <algorithm>
#include <boost/program_options.hpp>
#include <filesystem>
#include <iostream>
#include <map>
#include <memory>

#include "afckf/core/error.hpp"
#include "afckf/core/evaluation.hpp"
#include "afckf/core/io.hpp"
#include "afckf/core/output.hpp"
#include "afckf/core/progress.hpp"
#include "afckf/core/synthetic.hpp"
#include "afckf/filters/builtin.hpp"
#include "afckf/io/trace.hpp"
#include "common/cli_common.hpp"
#include "common/comparison.hpp"
#include "common/commands.hpp"
#include "common/long_table.hpp"
#include "common/plot.hpp"
#include "common/trial_source.hpp"
#include "common/usage_error.hpp"

namespace po = boost::program_options;

namespace afckf::cli {

namespace {

/// The trial used when no --data is given: made here, so the main job needs no files.
Trial builtin_demo_trial() {
  SyntheticOptions o;
  o.name = "synthetic_demo";
  o.duration_s = 30.0;
  o.rate_hz = 200.0;
  o.body_rate_rad_s = [](double t) {
    return Vec3(0.6 * std::sin(0.7 * t), 0.5 * std::sin(0.45 * t + 1.0), 0.8 * std::cos(0.3 * t));
  };
  o.gyro_bias_rad_s = Vec3(0.004, -0.003, 0.002);
  o.gyro_noise_rad_s = 0.003;
  o.acc_noise_m_s2 = 0.03;
  o.mag_noise_uT = 0.3;
  o.seed = 7;
  return make_synthetic_trial(o);
}

/// Writes DIR/<trial>.<filter>.trace.csv (or .trace.h5, `format` hdf5: afckf/io/trace.hpp)
/// of a run evaluated with a trace (and, with `plot`, renders the CSV one; the chart's script
/// names the trace by its file name, so DIR may be a staging folder).
void write_trace(const Trial& trial, const std::string& filter, const EvalResult& run, const DiagnosticTrace& trace,
                 const std::string& trace_dir, const std::string& format, bool plot) {
  const std::filesystem::path base = std::filesystem::path(trace_dir) / (trial.name + "." + filter + ".trace");
  if (format == "hdf5") {
    write_file_atomic(base.string() + ".h5",
                      format_trace_hdf5(trial, run.estimates, trace, {filter, trial.name, AFCKF_VERSION}));
    return;
  }
  const std::string path = base.string() + ".csv";
  write_file_atomic(path, format_trace_csv(trial, run.estimates, trace));
  if (plot) render_strip_chart(trace_strip_chart(path, {}), path.substr(0, path.size() - 4));
}

/// With --plot and several filters: per trial, DIR/<trial>.compare.png, the errors of every
/// filter that left a trace, overlaid (afckf plot --compare).
void write_comparisons(const std::vector<Trial>& trials, const std::vector<std::string>& filters,
                       const std::string& trace_dir) {
  for (const Trial& trial : trials) {
    if (!trial.has_truth()) continue;  // its traces hold no errors to compare
    std::vector<std::string> traces;
    for (const std::string& f : filters) {
      const auto path = std::filesystem::path(trace_dir) / (trial.name + "." + f + ".trace.csv");
      if (std::filesystem::exists(path)) traces.push_back(path.string());  // a filter that refused left none
    }
    if (traces.size() < 2) continue;
    render_compare_chart(trace_compare_chart(traces),
                         (std::filesystem::path(trace_dir) / (trial.name + ".compare")).string());
  }
}

/// `dir` as a comparable absolute path without a trailing separator.
std::filesystem::path folder_key(const std::string& dir) {
  std::filesystem::path p = std::filesystem::absolute(dir).lexically_normal();
  return p.has_filename() ? p : p.parent_path();
}

/// The staging folders of --estimates and --trace: one when both name the same folder.
struct EvalOutputs {
  std::unique_ptr<OutputDirectory> estimates, trace;
  bool shared = false;  ///< one folder for both: `estimates`

  EvalOutputs(const std::string& estimates_dir, const std::string& trace_dir) {
    if (!estimates_dir.empty() && !trace_dir.empty()) {
      const auto a = folder_key(estimates_dir), b = folder_key(trace_dir);
      // Each folder is replaced as a whole: one inside the other would be lost with it.
      auto inside = [](const std::filesystem::path& outer, const std::filesystem::path& inner) {
        return std::mismatch(outer.begin(), outer.end(), inner.begin(), inner.end()).first == outer.end();
      };
      shared = a == b;
      if (!shared && (inside(a, b) || inside(b, a)))
        throw UsageError("--estimates " + estimates_dir + " and --trace " + trace_dir +
                         ": one folder is inside the other; give the same folder or two separate ones");
    }
    if (!estimates_dir.empty()) estimates = std::make_unique<OutputDirectory>(estimates_dir);
    if (!trace_dir.empty() && !shared) trace = std::make_unique<OutputDirectory>(trace_dir);
  }
  OutputDirectory* estimates_folder() const { return estimates.get(); }
  OutputDirectory* trace_folder() const { return shared ? estimates.get() : trace.get(); }
  void commit() {
    if (estimates) estimates->commit();
    if (trace) trace->commit();
  }
};

/// Per-trial files are named after the trial: two trials of one name would write the same
/// files. Throws afckf::Error naming both sources.
void require_distinct_names(const std::vector<Trial>& trials) {
  std::map<std::string, const Trial*> seen;
  for (const Trial& t : trials) {
    const auto [it, fresh] = seen.emplace(t.name, &t);
    if (!fresh)
      throw Error("trials " + it->second->source + " and " + t.source + " have the same name '" + t.name +
                  "': their --estimates/--trace files would overwrite each other (rename one)");
  }
}

/// The command line of `afckf eval`, as given.
struct EvalArgs {
  std::vector<std::string> data;  ///< --data specs; none: the built-in synthetic trial
  std::string init = "first", format = "md", out, estimates, trace_dir;
  std::string trace_format = "csv";  ///< --trace-format: csv or hdf5
  bool plot = false, show_params = false;
  /// --filter, --params, --params-dir, --set, --calibration.
  FilterOptions filter_options;
  unsigned threads = 0;  ///< 0: all cores
};

po::options_description describe_options(EvalArgs& a) {
  po::options_description opts(
      "afckf eval: run filters on trials and print error metrics (paper Euler RMS/variance and BROAD RMSE)");
  opts.add_options()("help,h", "show this help")(
      "data", po::value(&a.data)->multitoken(),
      (std::string("trial specs: ") + kTrialSpecHelp + "; without it a built-in synthetic trial is used").c_str());
  a.filter_options.add_to(opts, "The same files apply to every trial.");
  opts.add_options()("init", po::value(&a.init)->default_value("first"), kInitHelp)(
      "format", po::value(&a.format)->default_value("md"),
      "output format: md, csv, json (with the run's metadata) or long (CSV, one row per trial, filter and metric, "
      "and each filter's mean over the trials)")("out", po::value(&a.out),
                                                 "write the table to this file instead of stdout")(
      "estimates", po::value(&a.estimates), "write each filter's estimates as DIR/<trial>.<filter>.csv")(
      "trace", po::value(&a.trace_dir),
      "write DIR/<trial>.<filter>.trace.csv per trial and filter: the estimates, the errors against the "
      "truth and the filter's diagnostic signals per sample ('afckf filters' lists them)")(
      "trace-format", po::value(&a.trace_format)->default_value("csv"),
      "csv (17 significant digits, what 'afckf plot' reads) or hdf5: DIR/<trial>.<filter>.trace.h5, one float32 "
      "dataset per column named as the CSV's, attributes columns, filter, trial, format_version, afckf_version")(
      "plot", po::bool_switch(&a.plot), "with --trace: also render each trace with gnuplot (as 'afckf plot') and, with several filters, "
      "DIR/<trial>.compare.png: their errors overlaid (as 'afckf plot --compare')")(
      "show-params", po::bool_switch(&a.show_params),
      "print on stderr every parameter of every filter on every trial with where its value came from "
      "(default, sensor description, calibration, parameter file, --set)")(
      "threads", po::value(&a.threads)->default_value(0), "worker threads (0: all cores); results do not depend on it");
  return opts;
}

/// Throws UsageError for a --trace-format that is not csv or hdf5, or hdf5 with --plot.
void check_trace_format(const EvalArgs& a) {
  if (a.trace_format != "csv" && a.trace_format != "hdf5")
    throw UsageError("--trace-format must be csv or hdf5, got '" + a.trace_format + "'");
  if (a.trace_format == "hdf5" && a.plot)
    throw UsageError(
        "--plot renders CSV traces: give --trace-format csv (or render later with afckf plot on a CSV trace)");
}

/// The trials of --data (or the built-in one). A trial without ground truth is run for its
/// estimates when --estimates or --trace is given (noted on stderr; its rows say
/// no_truth); without either it is an afckf::InputError naming it.
std::vector<Trial> load_eval_trials(const EvalArgs& a) {
  std::vector<Trial> trials;
  if (a.data.empty()) {
    std::cerr << "afckf eval: no --data given: using the built-in synthetic trial\n";
    trials.push_back(builtin_demo_trial());
  } else {
    trials = load_trial_specs(a.data, a.threads);  // files, folders, groups and sim:SCENARIO:SEEDS specs
  }
  const bool writes_runs = !a.estimates.empty() || !a.trace_dir.empty();
  for (const auto& t : trials) {
    if (t.has_truth()) continue;
    if (!writes_runs)
      throw InputError(t.source +
                       ": has no ground truth (q_w..q_z), nothing to evaluate; give --estimates DIR (or "
                       "--trace DIR) to run the filters on it and write their estimates");
    std::cerr << "afckf eval: note: " << t.source
              << " has no ground truth: its estimates are written, no metrics (status no_truth)\n";
  }
  if (writes_runs) require_distinct_names(trials);
  return trials;
}

/// Every filter on every trial, in parallel: the table's rows (trial-major), each failed
/// run's message on stderr (in row order), and the --estimates and --trace files staged in
/// `outputs`.
std::vector<EvalRow> evaluate_all(const EvalArgs& a, const Registry& registry, const std::vector<Trial>& trials,
                                  const std::vector<std::string>& names,
                                  const std::map<std::string, ParamSet>& param_sets, InitMode mode,
                                  const EvalOutputs& outputs) {
  std::vector<EvalRow> rows(trials.size() * names.size());
  std::vector<std::string> failures(rows.size());
  // On a terminal, "N/M trial T filter F done" in job order whatever the thread count.
  Progress progress("afckf eval: ");
  parallel_for(rows.size(), a.threads, [&](std::size_t job) {
    const Trial& trial = trials[job / names.size()];
    const std::string& name = names[job % names.size()];
    DiagnosticTrace trace;
    const EvalResult run = evaluate({.filter = registry.get(name),
                                     .params = param_sets.at(name),
                                     .trial = trial,
                                     .init = mode,
                                     .keep_estimates = !a.estimates.empty(),
                                     .trace = a.trace_dir.empty() ? nullptr : &trace,
                                     .require_truth = false});  // load_eval_trials let only those through that write
    rows[job] = EvalRow{trial.name, name, run.metrics, run.scored};
    if (run.failed()) failures[job] = "afckf eval: " + trial.name + ": " + name + " failed: " + run.failure() + "\n";
    // A filter that refused the trial has no estimates to write; its row says why.
    if (!run.estimates.empty()) {
      if (!a.trace_dir.empty())
        write_trace(trial, name, run, trace, outputs.trace_folder()->path(), a.trace_format, a.plot);
      if (!a.estimates.empty()) {
        std::vector<double> t;
        t.reserve(trial.size());
        for (const auto& s : trial.samples) t.push_back(s.t);
        write_estimates_csv(t, run.estimates, outputs.estimates_folder()->file(trial.name + "." + name + ".csv"));
      }
    }
    progress.complete(job, rows.size(), "trial " + trial.name + " filter " + name + " done");
  });
  progress.done();
  for (const std::string& f : failures) std::cerr << f;
  return rows;
}

}  // namespace

int cmd_eval(int argc, char** argv) { return cmd_eval(argc, argv, builtin_registry()); }

int cmd_eval(int argc, char** argv, const Registry& registry) {
  EvalArgs a;
  const po::options_description opts = describe_options(a);
  po::variables_map vm;
  if (!parse_options(argc, argv, opts, vm)) return 0;  // --help printed
  if (a.format != "md" && a.format != "csv" && a.format != "json" && a.format != "long")
    throw UsageError("--format must be md, csv, json or long, got '" + a.format + "'");
  if (a.plot && a.trace_dir.empty()) throw UsageError("--plot needs --trace DIR");
  check_trace_format(a);
  if (a.plot && !gnuplot_available()) throw Error("--plot: gnuplot is not installed (Debian: gnuplot-nox)");
  const InitMode mode = as_usage([&] { return parse_init_mode(a.init); });
  const auto names = a.filter_options.names(registry);
  auto param_sets = a.filter_options.parameters(registry, names);
  // A sim: spec that does not parse, or too many simulated samples, before any file is read.
  as_usage([&] { check_simulated_samples(a.data); });
  // Staged until every run is done; refused here already when not ours to replace.
  EvalOutputs outputs(a.estimates, a.trace_dir);

  std::vector<Trial> trials = load_eval_trials(a);
  apply_calibration_option(a.filter_options, registry, trials, param_sets, std::cerr);
  if (!a.out.empty()) check_output_file(a.out);  // every input is read by now
  if (a.show_params)
    for (const auto& trial : trials)
      for (const auto& name : names) std::cerr << describe_parameters(registry.get(name), param_sets.at(name), trial);

  const std::vector<EvalRow> rows = evaluate_all(a, registry, trials, names, param_sets, mode, outputs);
  if (a.plot && names.size() > 1) write_comparisons(trials, names, outputs.trace_folder()->path());
  outputs.commit();

  // Several filters on several trials: is the difference real? (comparison.hpp)
  const std::optional<Comparison> compared = compare_rows(rows, *find_metric_field("total_rmse_deg"));
  const nlohmann::ordered_json compared_json = compared ? comparison_json(*compared) : nlohmann::ordered_json();
  const std::string text =
      a.format == "md"     ? format_eval_markdown(rows) + (compared ? "\n" + comparison_markdown(*compared) : "")
      : a.format == "csv"  ? format_eval_csv(rows)
      : a.format == "long" ? format_eval_long(rows)
                           : format_eval_json(rows, {"eval", settings_json(vm), parameters_json(param_sets)},
                                              compared ? &compared_json : nullptr);
  if (a.out.empty()) std::cout << text;
  else write_file_atomic(a.out, text);
  return 0;
}

}  // namespace afckf::cli
