// afckf paper: the paper's comparison on simulated flights — Tables I–V and Figures 2–7.
#include <boost/program_options.hpp>
#include <algorithm>
#include <chrono>
#include <filesystem>
#include <iostream>
#include <optional>
#include <sstream>

#include "afckf/bench/step_timing.hpp"
#include "afckf/core/io.hpp"
#include "afckf/filters/builtin.hpp"
#include "afckf/sim/simulator.hpp"
#include "cli_common.hpp"
#include "commands.hpp"
#include "plot.hpp"
#include "report.hpp"
#include "run_info.hpp"

namespace po = boost::program_options;
namespace fs = std::filesystem;

namespace afckf::cli {

namespace {

struct ScenarioSpec {
  std::string name;
  std::string label;       ///< "damaged rotor" / "without damaged rotor"
  std::string rms_table;   ///< paper table id for RMS
  std::string var_table;   ///< paper table id for variance
  int first_figure;        ///< paper figure number of the yaw error
};
const ScenarioSpec kScenarios[] = {
    {"damaged-rotor", "damaged rotor", "I", "II", 2},
    {"healthy", "without damaged rotor", "III", "IV", 5},
};

struct Run {
  std::uint64_t seed = 0;
  std::vector<ErrorMetrics> per_filter;  ///< in filter order
};

std::string json_number(double v) { return std::isfinite(v) ? format_exact(v) : "null"; }

std::string metrics_json(const ErrorMetrics& m) {
  std::ostringstream os;
  os << "{\"samples\":" << m.samples << ",\"euler_rms_deg\":{\"roll\":" << json_number(m.euler_rms_deg.roll)
     << ",\"pitch\":" << json_number(m.euler_rms_deg.pitch) << ",\"yaw\":" << json_number(m.euler_rms_deg.yaw)
     << "},\"euler_var_deg2\":{\"roll\":" << json_number(m.euler_var_deg2.roll) << ",\"pitch\":"
     << json_number(m.euler_var_deg2.pitch) << ",\"yaw\":" << json_number(m.euler_var_deg2.yaw)
     << "},\"broad_rmse_deg\":{\"total\":" << json_number(m.total_rmse_deg) << ",\"heading\":"
     << json_number(m.heading_rmse_deg) << ",\"inclination\":" << json_number(m.inclination_rmse_deg) << "}}";
  return os.str();
}

std::string spread_json(const Spread& s) {
  return "{\"mean\":" + json_number(s.mean) + ",\"min\":" + json_number(s.min) + ",\"max\":" + json_number(s.max) + "}";
}

}  // namespace

int cmd_paper(int argc, char** argv) {
  po::options_description opts(
      "afckf paper: simulate the paper's flights (damaged rotor and healthy) over several seeds, run every filter, "
      "and write Tables I–V and Figures 2–7 with the paper's published numbers beside ours");
  std::string out = "results/paper", init = "truth";
  std::vector<std::string> sim_sets;
  FilterOptions filter_options;
  unsigned seeds = 5, threads = 0;
  double duration = 0.0, timing_min_s = 0.2;
  int timing_reps = 5;
  opts.add_options()("help,h", "show this help")("out", po::value(&out)->default_value("results/paper"), "output folder")(
      "seeds", po::value(&seeds)->default_value(5), "simulated flights per scenario (seeds 1..N)")(
      "duration", po::value(&duration)->default_value(0.0), "flight length, s (0: the scenario's default, 60 s)")(
      "sim", po::value(&sim_sets)->multitoken(), "simulator overrides key=value for both scenarios (see afckf simulate --list)")(
      "init", po::value(&init)->default_value("truth"),
      "initial attitude: 'truth' (the paper's set-up, default) or 'first' (from the first acc/mag sample)")(
      "timing-min-time", po::value(&timing_min_s)->default_value(0.2), "Table V: minimum seconds per timed pass")(
      "timing-repetitions", po::value(&timing_reps)->default_value(5), "Table V: timed passes per filter (median reported)")(
      "threads", po::value(&threads)->default_value(0), "worker threads (0: all cores); results do not depend on it");
  filter_options.add_to(opts,
                        "The simulator draws each seed's sensor errors anew, so write one file per seed and put "
                        "{seed} in the name (cal_{seed}.ini: seed N gets cal_N.ini, for both scenarios).");
  po::variables_map vm;
  if (!parse_options(argc, argv, opts, vm)) return 0;  // --help printed
  if (seeds < 1) throw std::invalid_argument("--seeds must be at least 1");
  if (duration < 0) throw std::invalid_argument("--duration must be positive (or 0 for the default)");
  if (timing_reps < 1 || timing_min_s <= 0) throw std::invalid_argument("--timing-* must be positive");
  const auto started = std::chrono::steady_clock::now();
  const InitMode mode = parse_init_mode(init);
  const Registry& registry = builtin_registry();
  const auto names = filter_options.names(registry);
  const auto base_param_sets = filter_options.parameters(registry, names);
  // Parameters and calibration per seed: with --calibration the filters' ω₁, ω₂ may come
  // from each seed's file. Every file is read (and checked) before anything is simulated.
  std::vector<std::map<std::string, ParamSet>> seed_params(seeds, base_param_sets);
  std::vector<std::optional<Calibration>> seed_calibration(seeds);
  const std::vector<std::string>& calibration = filter_options.calibration;
  const bool per_seed_calibration =
      std::any_of(calibration.begin(), calibration.end(), [](const std::string& c) { return c.find("{seed}") != std::string::npos; });
  const std::string calibration_files = filter_options.calibration_list();
  if (!calibration.empty()) {
    for (unsigned i = 0; i < seeds; ++i) {
      if (i > 0 && !per_seed_calibration) {
        seed_params[i] = seed_params[0];
        seed_calibration[i] = seed_calibration[0];
        continue;
      }
      std::vector<std::string> paths;
      for (const auto& c : calibration) paths.push_back(expand_placeholder(c, "{seed}", std::to_string(i + 1)));
      seed_calibration[i] = load_calibration_option(paths, registry, filter_options, seed_params[i], std::cerr);
    }
    const Calibration& first = *seed_calibration[0];
    if (!per_seed_calibration && seeds > 1 && (first.gyro || first.acc || first.mag))
      std::cerr << "afckf paper: warning: " << calibration_files
                << " hold(s) sensor constants, but the simulator draws each seed's sensor errors anew: they fit the "
                   "flight they were identified on only (put {seed} in the name for one file per seed)\n";
  }
  std::vector<std::pair<std::string, std::string>> overrides;
  if (duration > 0) overrides.emplace_back("duration_s", format_exact(duration));
  for (const auto& s : sim_sets) {
    const auto eq = s.find('=');
    if (eq == std::string::npos) throw std::invalid_argument("--sim '" + s + "': expected key=value");
    overrides.emplace_back(s.substr(0, eq), s.substr(eq + 1));
  }
  fs::create_directories(out);
  Progress progress("[paper] ");

  std::ostringstream index, json;
  index << "# Paper reproduction: Solanki & de Visser 2022, Tables I–V and Figures 2–7\n\n"
        << "**Our numbers come from simulated flights** (`afckf simulate`: a Bebop 2 model with one rotor lost, and "
           "healthy), not from the paper's real flights, whose logs are not public. The paper's published numbers are "
           "shown beside ours, labelled as such.\n\n"
        << "- written " << utc_timestamp() << " by `afckf paper`, commit " << source_commit() << "\n"
        << "- machine: " << machine_description() << "\n"
        << "- seeds 1.." << seeds << " per scenario; flight length " << (duration > 0 ? format_exact(duration) + " s" : "scenario default")
        << "; initialisation: " << init << "; parameters: " << (filter_options.params_dir.empty() ? "defaults" : "from " + filter_options.params_dir) << "\n";
  if (!calibration.empty())
    index << "- calibration: `" << calibration_files << "` applied to every flight"
          << (per_seed_calibration ? " ({seed} = the flight's seed)" : "") << "\n";
  for (const auto& [k, v] : overrides) index << "- simulator override: " << k << " = " << v << "\n";
  index << "- filters: ";
  for (std::size_t f = 0; f < names.size(); ++f) index << (f ? ", " : "") << names[f];
  index << " (the paper's Madgwick, Complementary and Kalman filters are `madgwick`, `valenti` and `roetenberg`)\n\n";
  json << "{\"settings\":{\"seeds\":" << seeds << ",\"duration_s\":" << json_number(duration) << ",\"init\":\"" << init
       << "\",\"commit\":\"" << source_commit() << "\"},\"scenarios\":{";

  Trial timing_trial;
  for (std::size_t sc = 0; sc < std::size(kScenarios); ++sc) {
    const ScenarioSpec& spec = kScenarios[sc];
    // Simulate every seed (in parallel; each flight is deterministic in its seed).
    std::vector<sim::SimulationOutput> flights(seeds);
    std::atomic<unsigned> simulated{0};
    progress.update("simulating " + spec.name + " (" + std::to_string(seeds) + " seeds)");
    parallel_for(seeds, threads, [&](std::size_t i) {
      flights[i] = sim::simulate(spec.name, i + 1, overrides);
      if (seed_calibration[i]) apply_calibration(flights[i].trial, *seed_calibration[i]);
      progress.update("simulated " + spec.name + " seed " + std::to_string(++simulated) + "/" + std::to_string(seeds));
    });
    if (sc == 0) timing_trial = flights[0].trial;

    // Every filter on every flight.
    std::vector<Run> runs(seeds);
    for (unsigned i = 0; i < seeds; ++i) runs[i] = {i + 1, std::vector<ErrorMetrics>(names.size())};
    std::vector<std::vector<Quat>> first_seed_estimates(names.size());
    std::atomic<std::size_t> done{0};
    parallel_for(seeds * names.size(), threads, [&](std::size_t job) {
      const std::size_t s = job / names.size(), f = job % names.size();
      const Trial& trial = flights[s].trial;
      auto est = run_filter(registry.get(names[f]), seed_params[s].at(names[f]), trial, mode);
      runs[s].per_filter[f] = compute_metrics(trial, est);
      if (s == 0) first_seed_estimates[f] = std::move(est);
      progress.update(spec.name + ": " + std::to_string(++done) + "/" + std::to_string(seeds * names.size()) +
                      " runs (seed " + std::to_string(s + 1) + ", " + names[f] + ")");
    });

    // Tables: rows yaw, pitch, roll; mean over seeds with min–max.
    AxisTable rms{spec.rms_table, "RMS error (deg) [case: " + spec.label + "]", names, {}};
    AxisTable var{spec.var_table, "variance (deg²) [case: " + spec.label + "]", names, {}};
    for (std::size_t f = 0; f < names.size(); ++f) {
      std::vector<double> r[3], v[3];
      for (const auto& run : runs) {
        const auto& m = run.per_filter[f];
        r[0].push_back(m.euler_rms_deg.yaw), r[1].push_back(m.euler_rms_deg.pitch), r[2].push_back(m.euler_rms_deg.roll);
        v[0].push_back(m.euler_var_deg2.yaw), v[1].push_back(m.euler_var_deg2.pitch), v[2].push_back(m.euler_var_deg2.roll);
      }
      for (int a = 0; a < 3; ++a) {
        rms.rows[a].push_back(spread_of(r[a]));
        var.rows[a].push_back(spread_of(v[a]));
      }
    }
    for (const AxisTable* t : {&rms, &var}) {
      const std::string base = (fs::path(out) / ("table_" + t->id)).string();
      const std::string md = table_markdown(*t, 2) + "\n" + paper_table_markdown(paper_table(t->id), t->caption);
      write_file_atomic(base + ".md", md);
      write_file_atomic(base + ".csv", table_csv(*t));
      write_file_atomic(base + ".tex", table_latex(*t, 2));
      index << "## Table " << t->id << " — " << t->caption << "\n\n" << md << "\n(`table_" << t->id << ".md`, `.csv`, `.tex`)\n\n";
    }
    // Flight statistics of the first seed, so a reader can judge the simulation.
    index << "Simulated " << spec.name << " flights: mean yaw rate over the spinning phase ";
    for (unsigned i = 0; i < seeds; ++i) {
      double rate = 0.0;
      for (const auto& [k, v] : flights[i].truth_constants)
        if (k == "mean_yaw_rate_rad_s") rate = v;
      index << (i ? ", " : "") << fixed(rate, 2);
    }
    index << " rad/s (seeds 1.." << seeds << ").\n\n";

    // Figures: error against time for each axis, first seed.
    const Trial& trial = flights[0].trial;
    const std::size_t stride = std::max<std::size_t>(1, trial.size() / 4000);
    const char* axis_names[3] = {"yaw", "pitch", "roll"};
    for (int a = 0; a < 3; ++a) {
      const int fig = spec.first_figure + a;
      const std::string base = (fs::path(out) / ("fig" + std::to_string(fig) + "_" + spec.name + "_" + axis_names[a] + "_error")).string();
      std::ostringstream csv;
      csv << "t_s";
      for (const auto& n : names) csv << "," << n;
      csv << "\n";
      for (std::size_t i = 0; i < trial.size(); i += stride) {
        csv << format_exact(trial.samples[i].t);
        for (std::size_t f = 0; f < names.size(); ++f) {
          const AxisTriple e = euler_errors(first_seed_estimates[f][i], trial.truth[i]);
          const double v = a == 0 ? e.yaw : a == 1 ? e.pitch : e.roll;
          csv << "," << format_exact(v * kDegPerRad);
        }
        csv << "\n";
      }
      write_file_atomic(base + ".csv", csv.str());
      std::string error;
      const std::string title = "Fig. " + std::to_string(fig) + ": " + axis_names[a] + " estimate error [case: " + spec.label +
                                "] (simulated, seed 1)";
      const bool ok = render_line_plot({title, "time (s)", std::string(axis_names[a]) + " error (deg)", base + ".csv", names}, base, error);
      const std::string file = fs::path(base).filename().string();
      if (ok) index << "![" << title << "](" << file << ".png)\n\n`" << file << ".png`, `.svg`, data `.csv`\n\n";
      else {
        std::cerr << "afckf paper: warning: " << error << "\n";
        index << "Figure " << fig << " not rendered: " << error << " (data `" << file << ".csv`)\n\n";
      }
    }

    json << (sc ? "," : "") << "\"" << spec.name << "\":{\"runs\":[";
    for (std::size_t s = 0; s < runs.size(); ++s) {
      json << (s ? "," : "") << "{\"seed\":" << runs[s].seed << ",\"filters\":{";
      for (std::size_t f = 0; f < names.size(); ++f) json << (f ? "," : "") << "\"" << names[f] << "\":" << metrics_json(runs[s].per_filter[f]);
      json << "}}";
    }
    json << "],\"tables\":{";
    for (const AxisTable* t : {&rms, &var}) {
      json << (t == &var ? "," : "") << "\"" << t->id << "\":{";
      for (std::size_t f = 0; f < names.size(); ++f) {
        json << (f ? "," : "") << "\"" << names[f] << "\":{";
        for (int a = 0; a < 3; ++a) json << (a ? "," : "") << "\"" << axis_names[a] << "\":" << spread_json(t->rows[a][f]);
        json << "}";
      }
      json << "}";
    }
    json << "}}";
  }
  json << "}";

  // Table V: per-step time, same measurement code as afckf_bench (Google Benchmark), with
  // the parameters the tables used (seed 1's when the calibration set them per seed).
  progress.update("timing every filter (Table V)");
  std::vector<TimingRow> timing;
  for (const auto& t : bench::measure_step_times(registry, names, timing_trial, timing_min_s, timing_reps, seed_params[0]))
    timing.push_back({t.filter, t.ns_per_sample});
  progress.done();
  const std::string tv = timing_markdown(timing);
  write_file_atomic((fs::path(out) / "table_V.md").string(), tv);
  write_file_atomic((fs::path(out) / "table_V.csv").string(), timing_csv(timing));
  write_file_atomic((fs::path(out) / "table_V.tex").string(), timing_latex(timing));
  index << "## Table V — execution time\n\n" << tv
        << "\nThe paper's times are from its own implementation and computer; compare ratios, not absolute values.\n\n";
  json << ",\"table_V\":[";
  for (std::size_t i = 0; i < timing.size(); ++i)
    json << (i ? "," : "") << "{\"filter\":\"" << timing[i].filter << "\",\"ns_per_step\":" << json_number(timing[i].ns_per_sample) << "}";
  json << "]}\n";
  write_file_atomic((fs::path(out) / "results.json").string(), json.str());
  const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
  index << "`results.json` holds every number (per seed, per filter). Run time: " << fixed(elapsed, 1) << " s.\n";
  write_file_atomic((fs::path(out) / "README.md").string(), index.str());

  // The two RMS tables on stdout: what a person looks at first.
  std::cout << read_file((fs::path(out) / "table_I.md").string()) << "\n"
            << read_file((fs::path(out) / "table_III.md").string()) << "\n" << tv << "\nwrote " << out
            << "/README.md with every table and figure (" << fixed(elapsed, 1) << " s)\n";
  return 0;
}

}  // namespace afckf::cli
