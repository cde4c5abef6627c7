// afckf sweep: failure maps, simulated flights over a grid of simulator keys × seeds ×
// filters (sweep.hpp), resumable, and shardable over a cluster (`afckf merge` joins shards).
#include <sys/stat.h>

#include <atomic>
#include <boost/program_options.hpp>
#include <chrono>
#include <filesystem>
#include <iostream>
#include <mutex>
#include <set>

#include "afckf/core/error.hpp"
#include "afckf/core/io.hpp"
#include "afckf/core/output.hpp"
#include "afckf/core/progress.hpp"
#include "afckf/core/text.hpp"
#include "afckf/filters/builtin.hpp"
#include "afckf/sim/simulator.hpp"
#include "common/cli_common.hpp"
#include "common/commands.hpp"
#include "common/trial_source.hpp"
#include "common/usage_error.hpp"
#include "sweep/sweep.hpp"

namespace po = boost::program_options;
namespace fs = std::filesystem;

namespace afckf::cli {

namespace {

constexpr const char* kHelp =
    "afckf sweep: failure maps. Simulates every point of a grid (or Latin-hypercube sample) of simulator keys for "
    "every seed, runs every filter on each flight, and writes the long table results.csv/.json, per-point statistics "
    "points.csv, where each filter breaks (breaks_at.csv, summary.md) and heat maps (figures/). Axes: the --grid ones "
    "in order, then the --values ones; the first two that vary are the maps' x and y. An interrupted sweep resumes "
    "into the same --out; --shard K/N runs 1/N of the flights for `afckf merge`.\n\n"
    "example: afckf sweep --grid gyro_scale_error_z=0:0.03:7 --grid mag_motor_field_uT_per_A=0:8:5 --seeds 1-5 "
    "--out maps\n\noptions";

/// Simulator keys and filter parameters share --set: FILTER.param=value has a dot.
void split_sets(std::vector<std::string>& sets, std::vector<std::pair<std::string, std::string>>& sim_settings) {
  std::vector<std::string> filter_sets;
  for (const std::string& s : sets) {
    const auto eq = s.find('=');
    if (eq == std::string::npos || eq == 0) throw Error("--set '" + excerpt(s) + "': expected KEY=VALUE");
    const std::string key(trim(std::string_view(s).substr(0, eq)));
    if (key.find('.') != std::string::npos) filter_sets.push_back(s);
    else sim_settings.emplace_back(key, std::string(trim(std::string_view(s).substr(eq + 1))));
  }
  sets = filter_sets;
}

/// Refuses a key given twice among the axes and the fixed settings.
void check_keys(const SweepDefinition& d) {
  std::set<std::string> seen;
  for (const SweepAxis& a : d.axes)
    if (!seen.insert(a.key).second) throw Error("simulator key '" + a.key + "' is swept twice");
  std::set<std::string> fixed;
  for (const auto& [k, v] : d.sim_settings) {
    if (seen.count(k)) throw Error("simulator key '" + k + "' is both swept and fixed by --set/--duration");
    if (!fixed.insert(k).second) throw Error("simulator key '" + k + "' is fixed twice (--set/--duration)");
  }
}

/// Every point's configuration is checked before any flight runs: a bad value is an error
/// at once, not a column of failed flights an hour later.
void check_points(const SweepDefinition& d, const std::vector<std::vector<std::string>>& points) {
  for (std::size_t p = 0; p < points.size(); ++p) {
    auto overrides = d.sim_settings;
    for (std::size_t a = 0; a < d.axes.size(); ++a) overrides.emplace_back(d.axes[a].key, points[p][a]);
    try {
      (void)sim::make_config(d.scenario, overrides);
    } catch (const std::exception& e) {
      std::string where;
      for (std::size_t a = 0; a < d.axes.size(); ++a) where += (a ? " " : "") + d.axes[a].key + "=" + points[p][a];
      throw Error("point " + std::to_string(p) + " (" + where + "): " + e.what());
    }
  }
}

bool exists(const std::string& path, struct stat& st) { return ::lstat(path.c_str(), &st) == 0; }

/// Makes `dir` a sweep folder of `manifest`, or checks that it is one of the same sweep
/// and shard (then its finished units are kept). Never takes over a folder afckf did not
/// write or one of another sweep.
std::string shard_name(const std::optional<SweepShard>& shard) {
  return shard ? "shard " + std::to_string(shard->index) + "/" + std::to_string(shard->count)
               : std::string("the unsharded sweep");
}

void prepare_folder(const std::string& dir, const SweepDefinition& d, const std::optional<SweepShard>& shard,
                    const std::string& manifest) {
  // What every output folder must be (not a link or a file; afckf's marker when not empty;
  // no input of this run inside), and then a sweep.json of the same sweep and shard.
  check_output_directory(dir);
  struct stat st {};
  if (exists(dir, st) && !fs::is_empty(dir)) {
    if (!exists((fs::path(dir) / "sweep.json").string(), st))
      throw Error("--out " + dir + ": holds another afckf command's output (no sweep.json); give another folder");
    const SweepManifest m = read_sweep_manifest(dir, /*own=*/true);
    const std::string differs = first_difference(m.definition_json, d.to_json());
    if (!differs.empty())
      throw Error("--out " + dir + " holds a different sweep (its '" + differs +
                  "' differs from this command's); give another --out, or remove the folder to start over");
    const bool same_shard = m.shard.has_value() == shard.has_value() &&
                            (!shard || (m.shard->index == shard->index && m.shard->count == shard->count));
    if (!same_shard)
      throw Error("--out " + dir + " holds " + shard_name(m.shard) + " of this sweep, not " + shard_name(shard));
  }
  make_output_folder(dir);
  const std::string marker = (fs::path(dir) / kOutputMarker).string();
  if (!exists(marker, st))
    write_file_atomic(marker,
                      "This folder was written by afckf sweep. The same sweep run again resumes here; its units/ "
                      "are the finished flights.\n");
  write_file_atomic((fs::path(dir) / "sweep.json").string(), manifest);
  make_output_folder((fs::path(dir) / "units").string());
}

/// The command line of `afckf sweep`, as given (the definition's members that options set
/// directly are filled in place).
struct SweepArgs {
  SweepDefinition d;   ///< --scenario, --lhs-seed, --truth-inputs, --lost-flight-m; the rest by define_sweep
  SweepReport report;  ///< --metric, --stat, --fail-deg
  std::vector<std::string> grids, value_lists;  ///< --grid, --values, as given
  std::string seeds_text = "1-5", init = "first", out, shard_text;
  std::size_t lhs = 0;    ///< --lhs N; 0: the full grid
  double duration = 0.0;  ///< --duration, s; fixes duration_s only when given
  unsigned threads = 0;   ///< 0: all cores
  /// --filter, --params, --params-dir, --set (simulator keys among them), --calibration.
  FilterOptions filter_options;
};

po::options_description describe_options(SweepArgs& a) {
  po::options_description opts(kHelp);
  SweepDefinition& d = a.d;
  SweepReport& report = a.report;
  opts.add_options()("help,h", "show this help")("scenario", po::value(&d.scenario)->default_value("damaged-rotor"),
                                                 "simulated scenario (afckf simulate --list)")(
      "grid", po::value(&a.grids)->multitoken(),
      "KEY=LO:HI:N: N evenly spaced values of a simulator key "
      "(repeatable; with --lhs: KEY=LO:HI)")(
      "values", po::value(&a.value_lists)->multitoken(),
      "KEY=a,b,c: a simulator key's values, numbers or words, in the order the report takes them: benign to "
      "severe (repeatable)")("lhs", po::value(&a.lhs),
                             "draw N Latin-hypercube points over the --grid ranges instead of the full grid (crossed "
                             "with the --values lists)")("lhs-seed", po::value(&d.lhs_seed)->default_value(1),
                                                         "seed of the Latin-hypercube draw")(
      "seeds", po::value(&a.seeds_text)->default_value("1-5"), "flight seeds per point: A-B or A,B,C")(
      "duration", po::value(&a.duration), "flight duration, s (the simulator key duration_s)");
  a.filter_options.add_to(opts, "The same files apply to every flight.",
                          " A KEY=VALUE without a dot fixes a simulator key for every flight.");
  opts.add_options()("truth-inputs", po::bool_switch(&d.truth_inputs),
                     "give each filter, per flight, the calibration constants it takes as inputs (the AFCKF's "
                     "omega1_m, omega2_m) from the simulator's truth, as a perfect identification would; the "
                     "readings stay uncorrected")(
      "lost-flight-m", real_value(&d.lost_position_error_m, d.lost_position_error_m),
      "a flight more than this off its planned path, m, is lost (the vehicle lost control): no filter runs on it")(
      "init", po::value(&a.init)->default_value("first"), kInitHelp)(
      "metric", po::value(&report.metric)->default_value(report.metric),
      "metric of the maps and break points: roll_rms_deg, pitch_rms_deg, yaw_rms_deg, total_rmse_deg, "
      "heading_rmse_deg or inclination_rmse_deg")("stat", po::value(&report.stat)->default_value(report.stat),
                                                  "statistic over the seeds of a point: median, mean or max")(
      "fail-deg", real_value(&report.fail_deg, report.fail_deg),
      "a filter fails at a point where the statistic exceeds this, deg (the maps' contour)")(
      "shard", po::value(&a.shard_text), "K/N: run only the K-th of N shares of the flights (merge with afckf merge)")(
      "threads", po::value(&a.threads)->default_value(0), "worker threads (0: all cores); results do not depend on it")(
      "out", po::value(&a.out), "output folder (required); an existing one of the same sweep is resumed");
  return opts;
}

/// The axes, the seeds and the fixed simulator keys of the command line. Throws afckf::Error
/// naming the option at fault.
void define_axes(SweepArgs& a, const po::variables_map& vm) {
  SweepDefinition& d = a.d;
  if (vm.count("lhs") && (a.lhs < 1 || a.lhs > 10000)) throw Error("--lhs must be from 1 to 10000");
  d.lhs_samples = a.lhs;
  for (const std::string& g : a.grids) d.axes.push_back(parse_grid_axis(g, a.lhs > 0));
  for (const std::string& v : a.value_lists) d.axes.push_back(parse_values_axis(v));
  if (d.axes.empty()) throw Error("nothing to sweep: give --grid KEY=LO:HI:N or --values KEY=a,b,c");
  if (a.lhs > 0 && std::none_of(d.axes.begin(), d.axes.end(), [](const SweepAxis& x) { return x.range; }))
    throw Error("--lhs samples the --grid ranges: give at least one --grid KEY=LO:HI");
  for (const SimSpec& s : parse_sim_spec("sim:" + d.scenario + ":" + a.seeds_text)) d.seeds.push_back(s.seed);
  d.init = parse_init_mode(a.init);
  if (vm.count("duration")) d.sim_settings.emplace_back("duration_s", format_exact(a.duration));
  split_sets(a.filter_options.sets, d.sim_settings);
  check_keys(d);
}

/// Completes a.d from the rest of the command line: the axes, the seeds, the fixed
/// simulator keys (a UsageError naming the option at fault), the filters with their
/// parameters and calibration (files: afckf::Error).
void define_sweep(SweepArgs& a, const po::variables_map& vm, const Registry& registry) {
  as_usage([&] { define_axes(a, vm); });
  SweepDefinition& d = a.d;
  d.filters = a.filter_options.names(registry);
  d.params = a.filter_options.parameters(registry, d.filters);
  if (!a.filter_options.calibration.empty())
    d.calibration = load_calibration_option(a.filter_options.calibration, registry, d.params, std::cerr);
  d.record();
}

/// This run's share of the units: every unit the shard owns, the rows of those an earlier
/// run finished (read back from units/), and the ones still to fly.
struct ShareOfUnits {
  std::vector<std::size_t> owned;
  std::vector<std::vector<SweepRow>> rows;  ///< per owned unit, in owned's order; empty until done
  std::vector<std::size_t> pending;         ///< the units to fly
  std::vector<std::size_t> pending_slot;    ///< each pending unit's index in owned
};

ShareOfUnits find_finished_units(const SweepDefinition& d, const std::vector<std::vector<std::string>>& points,
                                 const SweepShard& share, const fs::path& unit_dir) {
  const std::size_t units = points.size() * d.seeds.size();
  ShareOfUnits s;
  for (std::size_t u = 0; u < units; ++u)
    if (share.owns(u)) s.owned.push_back(u);
  s.rows.resize(s.owned.size());
  for (std::size_t i = 0; i < s.owned.size(); ++i) {
    const std::string path = (unit_dir / sweep_unit_file(s.owned[i])).string();
    struct stat st {};
    if (exists(path, st)) {
      // Only a file this sweep wrote counts as a finished flight: a link planted there is refused.
      if (!S_ISREG(st.st_mode)) throw Error(path + ": not a regular file (the sweep writes its units as files)");
      s.rows[i] =
          parse_sweep_rows(d, points, {s.owned[i]}, read_file(path, kMaxTextFileBytes, ReadAs::kOwnState), path);
    } else {
      s.pending.push_back(s.owned[i]);
      s.pending_slot.push_back(i);
    }
  }
  return s;
}

/// Flies the pending units on `workers` threads. Each unit's rows go to their own file as
/// soon as it is done: what a resume finds. Returns the seconds it took.
double run_pending_units(const SweepDefinition& d, const Registry& registry,
                         const std::vector<std::vector<std::string>>& points, const fs::path& unit_dir,
                         unsigned workers, ShareOfUnits& s) {
  Progress progress("[sweep] ", Progress::Off::kLogTenths);  // batch jobs' logs get a line per tenth
  std::mutex log_mutex;
  std::atomic<std::size_t> finished{0};
  const auto start = std::chrono::steady_clock::now();
  const std::string header = sweep_csv_header(d);
  parallel_for(s.pending.size(), workers, [&](std::size_t i) {
    std::string log;
    std::vector<SweepRow> unit_rows = run_sweep_unit(d, registry, points, s.pending[i], log);
    std::string text = header;
    for (const SweepRow& row : unit_rows) text += row.text + "\n";
    write_file_atomic((unit_dir / sweep_unit_file(s.pending[i])).string(), text);
    s.rows[s.pending_slot[i]] = std::move(unit_rows);
    std::lock_guard<std::mutex> lock(log_mutex);  // counted in order, so each tenth is logged once
    const std::size_t done = ++finished;
    if (!log.empty()) std::cerr << log;
    progress.update(done, s.pending.size(), "flights");
  });
  progress.done();
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

/// What a finished run writes: a shard its results.csv (for afckf merge), the unsharded
/// sweep its report (and summary.md on stdout).
void write_results(const SweepArgs& a, const std::optional<SweepShard>& shard, ShareOfUnits& s, double seconds,
                   const RunMetadata& meta) {
  const SweepDefinition& d = a.d;
  std::vector<SweepRow> all;
  all.reserve(s.owned.size() * d.filters.size());
  for (auto& r : s.rows) std::move(r.begin(), r.end(), std::back_inserter(all));
  if (shard) {
    std::string table = sweep_csv_header(d);
    for (const SweepRow& row : all) table += row.text + "\n";
    write_file_atomic((fs::path(a.out) / "results.csv").string(), table);
    std::cerr << "afckf sweep: shard " << a.shard_text << ": " << s.pending.size() << " flights in "
              << minutes_seconds(seconds) << " -> " << a.out << "/results.csv (join the shards with afckf merge)\n";
    return;
  }
  const std::string summary = write_sweep_report(a.out, d, a.report, all, meta, std::cerr);
  std::cerr << "afckf sweep: " << s.pending.size() << " flights in " << minutes_seconds(seconds) << " -> " << a.out
            << "/summary.md\n";
  std::cout << summary;
}

}  // namespace

int cmd_sweep(int argc, char** argv) {
  SweepArgs a;
  const po::options_description opts = describe_options(a);
  po::variables_map vm;
  if (!parse_options(argc, argv, opts, vm)) return 0;  // --help printed
  if (a.out.empty()) throw UsageError("--out DIR is required");
  if (const std::string problem = a.report.validate(); !problem.empty()) throw UsageError(problem);
  if (!(a.d.lost_position_error_m > 0.0)) throw UsageError("--lost-flight-m must be > 0");
  const std::optional<SweepShard> shard =
      a.shard_text.empty() ? std::nullopt
                           : std::optional<SweepShard>(as_usage([&] { return parse_shard(a.shard_text); }));
  const Registry& registry = builtin_registry();
  define_sweep(a, vm, registry);
  const SweepDefinition& d = a.d;

  if (d.unit_count() > kMaxSweepFlights)
    throw UsageError("this sweep has more than 10^7 flights (points x seeds); split it into several");
  const std::vector<std::vector<std::string>> points = d.points();
  const std::size_t units = points.size() * d.seeds.size();
  // Every point's configuration comes from the command line alone: a value outside its key's
  // bounds, or a key the simulator does not have, is a usage error.
  as_usage([&] { check_points(d, points); });
  const RunMetadata meta{"sweep", settings_json(vm), parameters_json(d.params)};
  prepare_folder(a.out, d, shard, sweep_manifest(d, shard, a.report, meta));

  // The units of this shard, and which of them an earlier run finished.
  const fs::path unit_dir = fs::path(a.out) / "units";
  ShareOfUnits share = find_finished_units(d, points, shard.value_or(SweepShard{}), unit_dir);
  const std::size_t resumed = share.owned.size() - share.pending.size();
  const unsigned workers = std::min<unsigned>(thread_count(a.threads),
                                              static_cast<unsigned>(std::max<std::size_t>(share.pending.size(), 1)));
  std::cerr << "afckf sweep: " << points.size() << " points x " << d.seeds.size() << " seeds = " << units << " flights"
            << (shard ? ", shard " + a.shard_text + ": " + std::to_string(share.owned.size()) : std::string())
            << (resumed ? ", " + std::to_string(resumed) + " done before" : std::string()) << "; " << d.filters.size()
            << " filters on " << workers << " threads -> " << a.out << "\n";

  const double seconds = run_pending_units(d, registry, points, unit_dir, workers, share);
  write_results(a, shard, share, seconds, meta);
  return 0;
}

}  // namespace afckf::cli
