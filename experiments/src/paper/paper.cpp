#include "paper/paper.hpp"

#include <algorithm>
#include <filesystem>
#include <ostream>
#include <sstream>

#include "afckf/bench/step_timing.hpp"
#include "afckf/core/error.hpp"
#include "afckf/core/evaluation.hpp"
#include "afckf/core/io.hpp"
#include "afckf/core/output.hpp"
#include "afckf/core/rotation.hpp"
#include "afckf/core/text.hpp"
#include "common/comparison.hpp"
#include "common/plot.hpp"
#include "common/run_info.hpp"
#include "common/usage_error.hpp"

namespace fs = std::filesystem;

namespace afckf::cli::paper {

namespace {
constexpr std::array<const char*, 3> kAxisNames = {"yaw", "pitch", "roll"};  ///< the tables' row order
}  // namespace

const std::vector<ScenarioSpec>& scenarios() {
  static const std::vector<ScenarioSpec> specs = {
      {"damaged-rotor", "damaged rotor", "I", "II", 2},
      {"healthy", "without damaged rotor", "III", "IV", 5},
  };
  return specs;
}

std::string Settings::validate() const {
  if (seeds < 1) return "--seeds must be at least 1";
  if (duration < 0) return "--duration must be positive (or 0 for the default)";
  if (timing_reps < 1 || timing_min_s <= 0) return "--timing-* must be positive";
  return {};
}

SeedSetup seed_setup(const Settings& settings, const Registry& registry, const std::vector<std::string>& names,
                     std::ostream& log) {
  const FilterOptions& options = settings.filter_options;
  const unsigned seeds = settings.seeds;
  SeedSetup setup{std::vector<std::map<std::string, ParamSet>>(seeds, options.parameters(registry, names)),
                  std::vector<std::optional<Calibration>>(seeds), false};
  const std::vector<std::string>& calibration = options.calibration;
  if (calibration.empty()) return setup;
  setup.per_seed = std::any_of(calibration.begin(), calibration.end(),
                               [](const std::string& c) { return c.find("{seed}") != std::string::npos; });
  for (unsigned i = 0; i < seeds; ++i) {
    if (i > 0 && !setup.per_seed) {
      setup.params[i] = setup.params[0];
      setup.calibration[i] = setup.calibration[0];
      continue;
    }
    std::vector<std::string> paths;
    for (const auto& c : calibration) paths.push_back(expand_placeholder(c, "{seed}", std::to_string(i + 1)));
    setup.calibration[i] = load_calibration_option(paths, registry, setup.params[i], log);
  }
  const Calibration& first = *setup.calibration[0];
  if (!setup.per_seed && seeds > 1 && (first.gyro || first.acc || first.mag))
    log << "afckf paper: warning: " << options.calibration_list()
        << " hold(s) sensor constants, but the simulator draws each seed's sensor errors anew: they fit the "
           "flight they were identified on only (put {seed} in the name for one file per seed)\n";
  return setup;
}

std::vector<std::pair<std::string, std::string>> simulator_overrides(double duration,
                                                                     const std::vector<std::string>& sim_sets) {
  std::vector<std::pair<std::string, std::string>> overrides;
  if (duration > 0) overrides.emplace_back("duration_s", format_exact(duration));
  for (const auto& s : sim_sets) {
    const auto eq = s.find('=');
    if (eq == std::string::npos) throw UsageError("--sim '" + s + "': expected key=value");
    overrides.emplace_back(s.substr(0, eq), s.substr(eq + 1));
  }
  return overrides;
}

std::vector<sim::SimulationOutput> simulate_flights(const ScenarioSpec& spec, const SeedSetup& setup,
                                                    const std::vector<std::pair<std::string, std::string>>& overrides,
                                                    unsigned threads, Progress& progress) {
  const std::size_t seeds = setup.params.size();
  std::vector<sim::SimulationOutput> flights(seeds);
  progress.update("simulating " + spec.name + " (" + std::to_string(seeds) + " seeds)");
  parallel_for(seeds, threads, [&](std::size_t i) {
    flights[i] = sim::simulate(spec.name, i + 1, overrides);
    if (setup.calibration[i]) apply_calibration(flights[i].trial, *setup.calibration[i]);
    progress.complete(i, seeds, spec.name + " seeds simulated");
  });
  return flights;
}

ScenarioRuns run_filters(const ScenarioSpec& spec, const std::vector<sim::SimulationOutput>& flights,
                         const Registry& registry, const std::vector<std::string>& names, const SeedSetup& setup,
                         InitMode mode, unsigned threads, Progress& progress) {
  const std::size_t seeds = flights.size();
  ScenarioRuns out{std::vector<Run>(seeds), std::vector<std::vector<Quat>>(names.size())};
  for (std::size_t i = 0; i < seeds; ++i) out.runs[i] = {i + 1, std::vector<ErrorMetrics>(names.size())};
  parallel_for(seeds * names.size(), threads, [&](std::size_t job) {
    const std::size_t s = job / names.size(), f = job % names.size();
    const Trial& trial = flights[s].trial;
    // The first seed's estimates are kept for the figures.
    EvalResult run = evaluate({.filter = registry.get(names[f]),
                               .params = setup.params[s].at(names[f]),
                               .trial = trial,
                               .init = mode,
                               .keep_estimates = s == 0});
    out.runs[s].per_filter[f] = run.metrics;
    if (s == 0) out.first_seed_estimates[f] = std::move(run.estimates);
    progress.complete(job, seeds * names.size(),
                      spec.name + " runs (seed " + std::to_string(s + 1) + ", " + names[f] + ")");
  });
  return out;
}

std::array<AxisTable, 2> axis_tables(const ScenarioSpec& spec, const std::vector<std::string>& names,
                                     const std::vector<Run>& runs) {
  AxisTable rms{spec.rms_table, "RMS error (deg) [case: " + spec.label + "]", names, {}};
  AxisTable var{spec.var_table, "variance (deg²) [case: " + spec.label + "]", names, {}};
  for (std::size_t f = 0; f < names.size(); ++f) {
    std::vector<double> r[3], v[3];
    for (const auto& run : runs) {
      const auto& m = run.per_filter[f];
      r[0].push_back(m.euler_rms_deg.yaw), r[1].push_back(m.euler_rms_deg.pitch), r[2].push_back(m.euler_rms_deg.roll);
      v[0].push_back(m.euler_var_deg2.yaw), v[1].push_back(m.euler_var_deg2.pitch),
          v[2].push_back(m.euler_var_deg2.roll);
    }
    for (int a = 0; a < 3; ++a) {
      rms.rows[a].push_back(spread_of(r[a]));
      var.rows[a].push_back(spread_of(v[a]));
    }
  }
  return {rms, var};
}

std::string write_seed_comparisons(const std::string& out, const ScenarioSpec& spec,
                                   const std::vector<std::string>& names, const std::vector<Run>& runs,
                                   const RunMetadata& meta) {
  std::string section = "### Is the difference real? (" + spec.label + ", over " + std::to_string(runs.size()) +
                        " seeds)\n\n";
  if (runs.size() < 2) return section + "One seed: nothing to compare over (give --seeds 2 or more).\n\n";
  std::vector<std::string> files;
  for (const char* axis : {"yaw_rms_deg", "pitch_rms_deg", "roll_rms_deg"}) {
    const MetricField& metric = *find_metric_field(axis);
    std::vector<std::vector<double>> values(runs.size(), std::vector<double>(names.size()));
    for (std::size_t r = 0; r < runs.size(); ++r)
      for (std::size_t f = 0; f < names.size(); ++f) values[r][f] = metric.value(runs[r].per_filter[f]);
    Comparison c = compare_filters(axis, names, values);
    c.items = "seeds";
    const std::string base = (fs::path(out) / ("comparison_" + spec.name + "_" + axis)).string();
    const std::string md = write_comparison_files(base, c, meta);
    if (files.empty()) section += md + "\n";
    files.push_back("`" + fs::path(base).filename().string() + ".md`");
  }
  return section + "(also " + join(files, ", ") + ", each with `.csv` and `.json`)\n\n";
}

std::string write_axis_table(const std::string& out, const AxisTable& t) {
  const std::string base = (fs::path(out) / ("table_" + t.id)).string();
  const std::string md = table_markdown(t, 2) + "\n" + paper_table_markdown(paper_table(t.id), t.caption);
  write_file_atomic(base + ".md", md);
  write_file_atomic(base + ".csv", table_csv(t));
  write_file_atomic(base + ".tex", table_latex(t, 2));
  return "## Table " + t.id + " — " + t.caption + "\n\n" + md + "\n(`table_" + t.id + ".md`, `.csv`, `.tex`)\n\n";
}

std::string flight_statistics(const ScenarioSpec& spec, const std::vector<sim::SimulationOutput>& flights) {
  std::ostringstream index;
  index << "Simulated " << spec.name << " flights: mean yaw rate over the spinning phase ";
  for (std::size_t i = 0; i < flights.size(); ++i) {
    double rate = 0.0;
    for (const auto& [k, v] : flights[i].truth_constants)
      if (k == "mean_yaw_rate_rad_s") rate = v;
    index << (i ? ", " : "") << fixed(rate, 2);
  }
  index << " rad/s (seeds 1.." << flights.size() << ").\n\n";
  return index.str();
}

namespace {

/// Each filter's error of axis `a` (0 yaw, 1 pitch, 2 roll) in degrees against time, at
/// most about 4000 rows.
struct ErrorSeries {
  std::vector<double> t;
  std::vector<std::vector<double>> values;  ///< [filter][row]
};

ErrorSeries error_series(std::size_t filters, const Trial& trial, const std::vector<std::vector<Quat>>& estimates,
                         int a) {
  const std::size_t stride = std::max<std::size_t>(1, trial.size() / 4000);
  ErrorSeries s;
  s.values.resize(filters);
  for (std::size_t i = 0; i < trial.size(); i += stride) {
    s.t.push_back(trial.samples[i].t);
    for (std::size_t f = 0; f < filters; ++f) {
      const AxisTriple e = euler_errors(estimates[f][i], trial.truth[i]);
      s.values[f].push_back((a == 0 ? e.yaw : a == 1 ? e.pitch : e.roll) * kDegPerRad);
    }
  }
  return s;
}

/// t_s and one column per filter.
std::string error_figure_csv(const std::vector<std::string>& names, const ErrorSeries& s) {
  std::ostringstream csv;
  csv << "t_s";
  for (const auto& n : names) csv << "," << n;
  csv << "\n";
  for (std::size_t i = 0; i < s.t.size(); ++i) {
    csv << format_exact(s.t[i]);
    for (const auto& v : s.values) csv << "," << format_exact(v[i]);
    csv << "\n";
  }
  return csv.str();
}

/// The figure of one axis: every filter in its style, the y range the emphasised filters
/// set (the others it clips named), the evaluated phase shaded.
LinePlot error_plot(const std::string& title, const std::string& axis, const std::string& csv,
                    const std::vector<std::string>& names, const ErrorSeries& s, const Trial& trial) {
  LinePlot plot;
  plot.title = title;
  plot.x_label = "time (s)";
  plot.y_label = axis + " error (deg)";
  plot.data_csv = csv;
  plot.series = names;
  const YRange range = robust_y_range(names, s.values);
  plot.y_min = range.lo;
  plot.y_max = range.hi;
  plot.off_scale = range.off_scale;
  plot.hidden = range.hidden;
  std::vector<double> t;
  std::vector<bool> mask;
  for (std::size_t i = 0; i < trial.size(); ++i) {
    t.push_back(trial.samples[i].t);
    mask.push_back(trial.evaluated(i));
  }
  // Shading the whole plot would say nothing and dim every line.
  if (std::all_of(mask.begin(), mask.end(), [](bool m) { return m; })) plot.note = "evaluated: the whole flight";
  else plot.shaded = marked_intervals(t, mask);
  return plot;
}

}  // namespace

std::string write_error_figures(const std::string& out, const ScenarioSpec& spec, const std::vector<std::string>& names,
                                const Trial& trial, const std::vector<std::vector<Quat>>& estimates,
                                std::ostream& log) {
  std::ostringstream index;
  for (int a = 0; a < 3; ++a) {
    const int fig = spec.first_figure + a;
    const std::string axis = kAxisNames[a];
    const std::string base =
        (fs::path(out) / ("fig" + std::to_string(fig) + "_" + spec.name + "_" + axis + "_error")).string();
    const ErrorSeries series = error_series(names.size(), trial, estimates, a);
    write_file_atomic(base + ".csv", error_figure_csv(names, series));
    const std::string title =
        "Fig. " + std::to_string(fig) + ": " + axis + " estimate error [case: " + spec.label + "] (simulated, seed 1)";
    const std::string file = fs::path(base).filename().string();
    try {
      const LinePlot plot = error_plot(title, axis, base + ".csv", names, series, trial);
      render_line_plot(plot, base);
      index << "![" << title << "](" << file << ".png)\n\n`" << file << ".png`, `.svg`, data `.csv`"
            << (plot.off_scale.empty() && plot.hidden.empty()
                    ? ""
                    : "; " + off_scale_note(plot.off_scale, plot.hidden) + " (all in the data)")
            << "\n\n";
    } catch (const RenderError& e) {
      log << "afckf paper: warning: " << e.what() << "\n";
      index << "Figure " << fig << " not rendered: " << e.what() << " (data `" << file << ".csv`)\n\n";
    }
  }
  return index.str();
}

Json scenario_json(const std::vector<std::string>& names, const std::vector<Run>& runs,
                   const std::array<AxisTable, 2>& tables) {
  Json scenario;
  scenario["runs"] = Json::array();
  for (const Run& run : runs) {
    Json filters = Json::object();
    for (std::size_t f = 0; f < names.size(); ++f) filters[names[f]] = metrics_json(run.per_filter[f]);
    scenario["runs"].push_back(Json{{"seed", run.seed}, {"filters", std::move(filters)}});
  }
  Json& json_tables = scenario["tables"] = Json::object();
  for (const AxisTable& t : tables) {
    Json& table = json_tables[t.id] = Json::object();
    for (std::size_t f = 0; f < names.size(); ++f) {
      Json& cell = table[names[f]] = Json::object();
      for (int a = 0; a < 3; ++a) {
        const Spread& s = t.rows[a][f];
        // A failed seed makes mean, min and max NaN (null); failed_seeds says why.
        cell[kAxisNames[a]] = Json{{"mean", s.mean}, {"min", s.min}, {"max", s.max}, {"failed_seeds", s.failed}};
      }
    }
  }
  return scenario;
}

std::vector<TimingRow> time_filters(const Registry& registry, const std::vector<std::string>& names, const Trial& trial,
                                    const Settings& settings, const SeedSetup& setup) {
  std::vector<TimingRow> timing;
  for (const auto& t :
       bench::measure_step_times(registry, names, trial, settings.timing_min_s, settings.timing_reps, setup.params[0]))
    timing.push_back({t.filter, t.ns_per_sample});
  return timing;
}

std::string write_timing_tables(const std::string& out, const std::vector<TimingRow>& timing) {
  const std::string tv = timing_markdown(timing);
  write_file_atomic((fs::path(out) / "table_V.md").string(), tv);
  write_file_atomic((fs::path(out) / "table_V.csv").string(), timing_csv(timing));
  write_file_atomic((fs::path(out) / "table_V.tex").string(), timing_latex(timing));
  return "## Table V — execution time\n\n" + tv +
         "\nThe paper's times are from its own implementation and computer; compare ratios, not absolute values.\n\n";
}

std::string index_header(const Settings& s, const std::vector<std::string>& names,
                         const std::vector<std::pair<std::string, std::string>>& overrides, const SeedSetup& setup) {
  const FilterOptions& options = s.filter_options;
  const bool per_seed_calibration = setup.per_seed;
  const std::string changed = describe_parameter_origins(setup.params.at(0), names);
  std::ostringstream index;
  index << "# Paper reproduction: Solanki & de Visser 2022, Tables I–V and Figures 2–7\n\n"
        << "**Our numbers come from simulated flights** (`afckf simulate`: a Bebop 2 model with one rotor lost, and "
           "healthy), not from the paper's real flights, whose logs are not public. The paper's published numbers are "
           "shown beside ours, labelled as such.\n\n"
        << "- written " << utc_timestamp() << " by `afckf paper`, commit " << source_commit() << "\n"
        << "- machine: " << machine_description() << "\n"
        << "- seeds 1.." << s.seeds << " per scenario; flight length "
        << (s.duration > 0 ? format_exact(s.duration) + " s" : "scenario default") << "; initialisation: " << s.init
        << "; parameters: " << (changed.empty() ? "defaults" : changed)
        << (per_seed_calibration && !changed.empty() ? " (seed 1; the calibration's constants differ per seed)" : "")
        << "\n";
  if (!options.calibration.empty())
    index << "- calibration: `" << options.calibration_list() << "` applied to every flight"
          << (per_seed_calibration ? " ({seed} = the flight's seed)" : "") << "\n";
  for (const auto& [k, v] : overrides) index << "- simulator override: " << k << " = " << v << "\n";
  index << "- filters: " << join(names, ", ")
        << " (the paper's Madgwick, Complementary and Kalman filters are `madgwick`, `valenti` and `roetenberg`)\n\n";
  return index.str();
}

Json timing_json(const std::vector<TimingRow>& timing) {
  Json rows = Json::array();
  for (const TimingRow& t : timing) rows.push_back(Json{{"filter", t.filter}, {"ns_per_step", t.ns_per_sample}});
  return rows;
}

}  // namespace afckf::cli::paper
