#pragma once
// The steps of `afckf paper`, each callable on its own (the tests do): settings →
// parameters per seed → simulated flights → filter runs → Tables I–IV → figures → Table V →
// results.json and README.md. cmd_paper() parses the options and calls them in that order.

#include <array>
#include <cstdint>
#include <iosfwd>
#include <map>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "afckf/core/progress.hpp"
#include "afckf/sim/simulator.hpp"
#include "common/cli_common.hpp"
#include "common/metadata.hpp"
#include "common/report.hpp"

namespace afckf::cli::paper {

using Json = nlohmann::ordered_json;

/// One of the paper's two cases and where its tables and figures go.
struct ScenarioSpec {
  std::string name;       ///< simulator scenario, e.g. "damaged-rotor"
  std::string label;      ///< "damaged rotor" / "without damaged rotor"
  std::string rms_table;  ///< paper table id for RMS
  std::string var_table;  ///< paper table id for variance
  int first_figure;       ///< paper figure number of the yaw error
};
/// Damaged rotor (Tables I, II, Figures 2–4), then healthy (Tables III, IV, Figures 5–7).
const std::vector<ScenarioSpec>& scenarios();

/// What the command line of `afckf paper` sets.
struct Settings {
  std::string out = "results/paper";
  std::string init = "truth";
  std::vector<std::string> sim_sets;  ///< simulator overrides key=value
  FilterOptions filter_options;
  unsigned seeds = 5;
  unsigned threads = 0;
  double duration = 0.0;  ///< flight length, s; 0: the scenario's
  double timing_min_s = 0.2;
  int timing_reps = 5;
  /// The command line as parsed (settings_json of metadata.hpp; cmd_paper fills it): the
  /// "settings" of results.json's metadata. Empty when run() is called without one.
  nlohmann::ordered_json command_line = nlohmann::ordered_json::object();

  /// Empty when usable, else what is wrong (error convention).
  std::string validate() const;
};

/// Parameters and calibration of each seed's flights (index seed − 1).
struct SeedSetup {
  std::vector<std::map<std::string, ParamSet>> params;
  std::vector<std::optional<Calibration>> calibration;
  bool per_seed = false;  ///< the --calibration names hold {seed}
};

/// Every seed's parameters and calibration: with --calibration the filters' ω₁, ω₂ may
/// come from each seed's file. Every file is read (and checked) before anything is
/// simulated; warnings go to `log`.
SeedSetup seed_setup(const Settings& settings, const Registry& registry, const std::vector<std::string>& names,
                     std::ostream& log);

/// --duration and --sim as simulator overrides, in that order. Throws afckf::Error on a
/// --sim without '='.
std::vector<std::pair<std::string, std::string>> simulator_overrides(double duration,
                                                                     const std::vector<std::string>& sim_sets);

/// Seeds 1..N of one scenario, each calibrated with its seed's calibration (in parallel;
/// each flight is deterministic in its seed).
std::vector<sim::SimulationOutput> simulate_flights(const ScenarioSpec& spec, const SeedSetup& setup,
                                                    const std::vector<std::pair<std::string, std::string>>& overrides,
                                                    unsigned threads, Progress& progress);

struct Run {
  std::uint64_t seed = 0;
  std::vector<ErrorMetrics> per_filter;  ///< in filter order
};
struct ScenarioRuns {
  std::vector<Run> runs;                                ///< one per seed
  std::vector<std::vector<Quat>> first_seed_estimates;  ///< per filter, on seed 1 (the figures)
};

/// Every filter on every flight.
ScenarioRuns run_filters(const ScenarioSpec& spec, const std::vector<sim::SimulationOutput>& flights,
                         const Registry& registry, const std::vector<std::string>& names, const SeedSetup& setup,
                         InitMode mode, unsigned threads, Progress& progress);

/// The RMS and the variance table of a scenario: rows yaw, pitch, roll; mean over seeds
/// with min–max.
std::array<AxisTable, 2> axis_tables(const ScenarioSpec& spec, const std::vector<std::string>& names,
                                     const std::vector<Run>& runs);

/// Is the difference real? Every pair of filters compared over the seeds
/// (common/comparison.hpp) in the RMS of each axis: comparison_<scenario>_<axis>_rms_deg
/// .md/.csv/.json in `out` (the JSON with `meta`). Returns the README section (the yaw table;
/// the others are named). With one seed there is nothing to compare: a line says so.
std::string write_seed_comparisons(const std::string& out, const ScenarioSpec& spec,
                                   const std::vector<std::string>& names, const std::vector<Run>& runs,
                                   const RunMetadata& meta);

/// Writes table_<id>.md/.csv/.tex into `out`; returns the table's README section.
std::string write_axis_table(const std::string& out, const AxisTable& table);

/// The README line with each seed's mean yaw rate, so a reader can judge the simulation.
std::string flight_statistics(const ScenarioSpec& spec, const std::vector<sim::SimulationOutput>& flights);

/// Figures of the error against time per axis on seed 1 (CSV, and PNG/SVG with gnuplot);
/// returns their README sections. A figure gnuplot cannot render is a warning on `log`.
std::string write_error_figures(const std::string& out, const ScenarioSpec& spec, const std::vector<std::string>& names,
                                const Trial& trial, const std::vector<std::vector<Quat>>& estimates, std::ostream& log);

/// A scenario's part of results.json: every run's metrics and both tables.
Json scenario_json(const std::vector<std::string>& names, const std::vector<Run>& runs,
                   const std::array<AxisTable, 2>& tables);

/// Table V: per-step time, same measurement code as afckf_bench, with seed 1's parameters.
std::vector<TimingRow> time_filters(const Registry& registry, const std::vector<std::string>& names, const Trial& trial,
                                    const Settings& settings, const SeedSetup& setup);

/// Writes table_V.md/.csv/.tex into `out`; returns its README section.
std::string write_timing_tables(const std::string& out, const std::vector<TimingRow>& timing);

/// The start of README.md: what was run, how, on which machine, and with which parameters
/// (those of seed 1's flights; with a per-seed calibration, its constants differ per seed).
std::string index_header(const Settings& settings, const std::vector<std::string>& names,
                         const std::vector<std::pair<std::string, std::string>>& overrides, const SeedSetup& setup);

/// The "table_V" array of results.json.
Json timing_json(const std::vector<TimingRow>& timing);

/// Every step in order: writes the tables, figures, results.json and README.md into
/// settings.out and prints the RMS tables and Table V. Throws afckf::Error when the
/// settings are invalid (validate()) or an input is bad.
void run(const Settings& settings);

}  // namespace afckf::cli::paper
