// afckf simulate: a simulated flight (sim/) written as the project's CSV, with the
// true sensor constants and flight statistics in FILE.truth.ini next to it.
#include <boost/program_options.hpp>
#include <chrono>
#include <cstdio>
#include <iostream>
#include <sstream>

#include "afckf/core/error.hpp"
#include "afckf/core/io.hpp"
#include "afckf/core/output.hpp"
#include "afckf/core/params.hpp"
#include "afckf/core/text.hpp"
#include "afckf/sim/simulator.hpp"
#include "common/cli_common.hpp"
#include "common/commands.hpp"
#include "common/usage_error.hpp"

namespace po = boost::program_options;

namespace afckf::cli {

namespace {

/// d.csv → d.truth.ini; any other name gets ".truth.ini" appended.
std::string truth_path_for(const std::string& csv_path) {
  const std::string suffix = ".csv";
  if (csv_path.size() > suffix.size() && csv_path.compare(csv_path.size() - suffix.size(), suffix.size(), suffix) == 0)
    return csv_path.substr(0, csv_path.size() - suffix.size()) + ".truth.ini";
  return csv_path + ".truth.ini";
}

void print_listing(std::ostream& os, const std::string& scenario) {
  os << "scenarios:\n";
  for (const auto& s : sim::list_scenarios()) os << "  " << s.name << "\n      " << s.description << "\n";
  os << "\nkeys (--set key=value; defaults of scenario '" << scenario
     << "'; [ ] includes a bound, ( ) excludes it; relations between keys are checked as well):\n";
  for (const auto& k : sim::list_keys(scenario)) {
    os << "  " << k.name << " = " << k.default_value << " [" << k.unit << "]";
    if (k.spec.kind == ParamKind::kChoice) os << ", one of " << join(k.spec.choices, ", ");
    else if (k.spec.kind == ParamKind::kBoolean) os << ", on/off (true/false, yes/no, 1/0)";
    else os << ", " << (k.spec.kind == ParamKind::kInteger ? "integer" : "real") << " in " << k.spec.range_text();
    os << "\n      " << k.meaning << "\n";
  }
}

}  // namespace

int cmd_simulate(int argc, char** argv) {
  po::options_description opts(
      "afckf simulate: a simulated Bebop 2 flight (6-DOF, rotor failure, MARG sensor errors) as the project's CSV "
      "plus FILE.truth.ini with the true sensor constants");
  std::string scenario = "damaged-rotor", out;
  std::uint64_t seed = 1;
  double duration = 0.0;
  std::vector<std::string> assignments;
  opts.add_options()("help,h", "show this help")("scenario", po::value(&scenario)->default_value("damaged-rotor"),
                                                 "scenario name (see --list)")(
      "seed", po::value(&seed)->default_value(1), "random seed (sensor errors, noise, gusts); same seed, same file")(
      "duration", po::value(&duration), "flight duration, s (the key duration_s)")(
      "set", po::value(&assignments)->multitoken(), "override a scenario key: key=value (repeatable; see --list)")(
      "out", po::value(&out), "output CSV; the truth goes to the same name with .csv replaced by .truth.ini")(
      "list", "print the scenarios and every key with its default, unit, bounds and meaning");
  po::variables_map vm;
  if (!parse_options(argc, argv, opts, vm)) return 0;  // --help printed
  if (vm.count("list")) {
    print_listing(std::cout, scenario);
    return 0;
  }
  if (out.empty()) throw UsageError("--out FILE.csv is required (or --list, --help)");

  std::vector<std::pair<std::string, std::string>> overrides;
  if (vm.count("duration")) overrides.emplace_back("duration_s", format_exact(duration));
  for (const auto& a : assignments) {
    const auto eq = a.find('=');
    if (eq == std::string::npos || eq == 0) throw UsageError("--set '" + a + "': expected key=value");
    const std::string_view assignment = a;
    overrides.emplace_back(std::string(trim(assignment.substr(0, eq))), std::string(trim(assignment.substr(eq + 1))));
  }

  const auto start = std::chrono::steady_clock::now();
  // An unknown scenario or key, a malformed value or one outside its bounds: the command line's.
  const sim::SimulationConfig config = as_usage([&] { return sim::make_config(scenario, overrides); });
  const sim::SimulationOutput flight = sim::simulate(config, seed);
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();

  std::ostringstream header;
  header << "afckf simulate --scenario " << scenario << " --seed " << seed;
  for (const auto& [k, v] : overrides) header << " --set " << k << "=" << v;
  header << "\ntrue sensor constants (calibration form: corrected = M (raw - b)) and flight statistics\n"
            "of "
         << flight.trial.name << "; names and meanings: sim/README.md";
  const std::string truth_path = truth_path_for(out);
  // Both files are written atomically (temporary file, then rename).
  write_file_atomic(out, format_csv_trial(flight.trial));
  write_file_atomic(truth_path, sim::format_truth_ini(flight, header.str()));

  char line[512];
  std::snprintf(line, sizeof line,
                "afckf simulate: %s seed %llu: %.1f s of flight (%zu samples) in %.2f s; mean yaw rate %.2f rad/s, "
                "mean primary-axis tilt %.2f deg, max position error %.3f m -> %s, %s\n",
                scenario.c_str(), static_cast<unsigned long long>(seed), sim::truth_value(flight, "duration_s"),
                flight.trial.size(), seconds, sim::truth_value(flight, "mean_yaw_rate_rad_s"),
                sim::truth_value(flight, "mean_tilt_deg"), sim::truth_value(flight, "max_position_error_m"),
                out.c_str(), truth_path.c_str());
  std::cerr << line;
  return 0;
}

}  // namespace afckf::cli
