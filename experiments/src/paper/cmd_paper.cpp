// afckf paper: the paper's comparison on simulated flights — Tables I–V and Figures 2–7.
// The steps are in paper.cpp; this file is the command line and the order they run in.
#include <boost/program_options.hpp>
#include <chrono>
#include <filesystem>
#include <iostream>

#include "afckf/core/error.hpp"
#include "afckf/core/io.hpp"
#include "afckf/core/output.hpp"
#include "afckf/filters/builtin.hpp"
#include "common/commands.hpp"
#include "common/metadata.hpp"
#include "common/usage_error.hpp"
#include "paper/paper.hpp"

namespace po = boost::program_options;
namespace fs = std::filesystem;

namespace afckf::cli {

namespace paper {

void run(const Settings& s) {
  if (const std::string why = s.validate(); !why.empty()) throw UsageError(why);
  const auto started = std::chrono::steady_clock::now();
  const InitMode mode = as_usage([&] { return parse_init_mode(s.init); });
  const Registry& registry = builtin_registry();
  const auto names = s.filter_options.names(registry);
  const SeedSetup setup = seed_setup(s, registry, names, std::cerr);
  const auto overrides = simulator_overrides(s.duration, s.sim_sets);
  // Everything is written into a staging folder and replaces s.out as a whole at the end.
  OutputDirectory out(s.out);
  Progress progress("[paper] ");

  std::string index = index_header(s, names, overrides, setup);
  // The parameters of seed 1's flights (a per-seed calibration may differ per seed: README.md).
  const RunMetadata meta{"paper", s.command_line, parameters_json(setup.params.front())};
  Json json = with_metadata(meta, Json{{"scenarios", Json::object()}});
  Trial timing_trial;  // seed 1 of the first scenario: the damaged-rotor flight
  for (const ScenarioSpec& spec : scenarios()) {
    const auto flights = simulate_flights(spec, setup, overrides, s.threads, progress);
    if (&spec == &scenarios().front()) timing_trial = flights[0].trial;
    const ScenarioRuns r = run_filters(spec, flights, registry, names, setup, mode, s.threads, progress);
    const auto tables = axis_tables(spec, names, r.runs);
    for (const AxisTable& t : tables) index += write_axis_table(out.path(), t);
    index += write_seed_comparisons(out.path(), spec, names, r.runs, meta);
    index += flight_statistics(spec, flights);
    index += write_error_figures(out.path(), spec, names, flights[0].trial, r.first_seed_estimates, std::cerr);
    json["scenarios"][spec.name] = scenario_json(names, r.runs, tables);
  }

  progress.update("timing every filter (Table V)");
  const std::vector<TimingRow> timing = time_filters(registry, names, timing_trial, s, setup);
  progress.done();
  index += write_timing_tables(out.path(), timing);
  json["table_V"] = timing_json(timing);
  write_file_atomic(out.file("results.json"), json_text(json));
  const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
  index += "`results.json` holds every number (per seed, per filter). Run time: " + fixed(elapsed, 1) + " s.\n";
  write_file_atomic(out.file("README.md"), index);
  out.commit();

  // The two RMS tables on stdout: what a person looks at first.
  std::cout << read_file((fs::path(s.out) / "table_I.md").string()) << "\n"
            << read_file((fs::path(s.out) / "table_III.md").string()) << "\n"
            << timing_markdown(timing) << "\nwrote " << s.out << "/README.md with every table and figure ("
            << fixed(elapsed, 1) << " s)\n";
}

}  // namespace paper

int cmd_paper(int argc, char** argv) {
  po::options_description opts(
      "afckf paper: simulate the paper's flights (damaged rotor and healthy) over several seeds, run every filter, "
      "and write Tables I–V and Figures 2–7 with the paper's published numbers beside ours");
  paper::Settings s;
  opts.add_options()("help,h", "show this help")("out", po::value(&s.out)->default_value("results/paper"),
                                                 "output folder")("seeds", po::value(&s.seeds)->default_value(5),
                                                                  "simulated flights per scenario (seeds 1..N)")(
      "duration", real_value(&s.duration, 0.0), "flight length, s (0: the scenario's default, 60 s)")(
      "sim", po::value(&s.sim_sets)->multitoken(),
      "simulator overrides key=value for both scenarios (see afckf simulate --list)")(
      "init", po::value(&s.init)->default_value("truth"), kInitHelp)(
      "timing-min-time", real_value(&s.timing_min_s, 0.2), "Table V: minimum seconds per timed pass")(
      "timing-repetitions", po::value(&s.timing_reps)->default_value(5),
      "Table V: timed passes per filter (median reported)")(
      "threads", po::value(&s.threads)->default_value(0), "worker threads (0: all cores); results do not depend on it");
  s.filter_options.add_to(opts,
                          "The simulator draws each seed's sensor errors anew, so write one file per seed and put "
                          "{seed} in the name (cal_{seed}.ini: seed N gets cal_N.ini, for both scenarios).");
  po::variables_map vm;
  if (!parse_options(argc, argv, opts, vm)) return 0;  // --help printed
  s.command_line = settings_json(vm);
  paper::run(s);
  return 0;
}

}  // namespace afckf::cli
