#include "common/trial_source.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <limits>
#include <sstream>

#include "afckf/core/error.hpp"
#include "afckf/core/io.hpp"
#include "afckf/core/text.hpp"
#include "afckf/io/trial.hpp"
#include "broad/broad.hpp"
#include "common/cli_common.hpp"

#include "afckf/sim/simulator.hpp"

namespace fs = std::filesystem;

namespace afckf::cli {

const char* const kTrialSpecHelp =
    "FILE.csv, FILE.hdf5/.h5; DIR (its .csv/.hdf5/.h5 files, by name); group:GROUP:DIR (the trials "
    "DIR/trials.json puts in GROUP); broad, broad:GROUP (the BROAD folder $AFCKF_BROAD_DIR); "
    "sim:SCENARIO:SEEDS[:DURATION_S] (SEEDS: N, A-B or A,B,...). A file named like a spec form is ./NAME";

namespace {

/// A seed: a whole number in [0, 2^53], the integers result files hold exactly (the same
/// range as `afckf simulate --seed`).
std::uint64_t parse_seed(const std::string& text, const std::string& spec) {
  const auto v = parse_integer(text, 0, kLargestExactInteger);
  if (!v) throw Error("trial spec '" + spec + "': seed '" + text + "' is not a whole number from 0 to 2^53");
  return static_cast<std::uint64_t>(*v);
}

std::vector<std::string> split(const std::string& text, char sep) {
  std::vector<std::string> parts;
  std::stringstream ss(text);
  for (std::string part; std::getline(ss, part, sep);) parts.push_back(part);
  if (!text.empty() && text.back() == sep) parts.emplace_back();
  return parts;
}

bool is_sim_spec(const std::string& spec) { return spec.rfind("sim:", 0) == 0; }
bool is_group_spec(const std::string& spec) { return spec.rfind("group:", 0) == 0; }
bool is_broad_spec(const std::string& spec) { return spec == "broad" || spec.rfind("broad:", 0) == 0; }

bool has_trial_extension(const fs::path& p) {
  std::string ext = p.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
  return ext == ".csv" || ext == ".hdf5" || ext == ".h5";
}

/// A group name is not empty (in group:GROUP:DIR the first ':' after "group:" ends it).
void check_group_name(const std::string& group, const std::string& spec) {
  if (group.empty()) throw Error("trial spec '" + excerpt(spec) + "': no group name (expected group:GROUP:DIR)");
}

/// `group:GROUP:DIR` → {GROUP, DIR}.
std::pair<std::string, std::string> split_group_spec(const std::string& spec) {
  const std::string rest = spec.substr(6);
  const auto colon = rest.find(':');
  if (colon == std::string::npos || colon + 1 == rest.size())
    throw Error("trial spec '" + excerpt(spec) + "': expected group:GROUP:DIR (DIR a folder with a trials.json)");
  std::string group = rest.substr(0, colon), dir = rest.substr(colon + 1);
  check_group_name(group, spec);
  // DIR/trials.json names its folder.
  if (fs::path(dir).filename() == "trials.json") dir = fs::path(dir).parent_path().string();
  if (dir.empty()) dir = ".";
  return {group, dir};
}

/// $AFCKF_BROAD_DIR, or an error naming `spec` when it is not set.
std::string required_broad_dir(const std::string& spec) {
  const std::string dir = broad_dir_setting();
  if (dir.empty())
    throw Error("trial spec '" + excerpt(spec) + "': " + kBroadDirVariable + " is not set (export " +
                kBroadDirVariable + "=/path/to/broad, the folder of BROAD's .hdf5 files and trials.json)");
  return dir;
}

/// The most flights one spec names, in ranges and lists together: a list of ranges each
/// under the range limit (0-9999,0-9999,...) would otherwise make 10⁷ specs from 14 kB.
constexpr std::uint64_t kMaxSeedsPerSpec = 10000;

/// a·b and a + b, held at the largest value instead of wrapping round.
std::uint64_t saturating_mul(std::uint64_t a, std::uint64_t b) {
  std::uint64_t r;
  return __builtin_mul_overflow(a, b, &r) ? std::numeric_limits<std::uint64_t>::max() : r;
}
std::uint64_t saturating_add(std::uint64_t a, std::uint64_t b) {
  std::uint64_t r;
  return __builtin_add_overflow(a, b, &r) ? std::numeric_limits<std::uint64_t>::max() : r;
}

}  // namespace

std::string broad_dir_setting() {
  const char* env = std::getenv(kBroadDirVariable);
  return env == nullptr ? std::string() : std::string(env);
}

std::vector<std::string> folder_trial_files(const std::string& dir) {
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) throw InputError(dir + ": not a folder");
  const fs::path inside = fs::canonical(dir, ec);
  if (ec) throw InputError(dir + ": " + ec.message());
  std::vector<std::string> paths;
  fs::directory_iterator it(dir, ec);
  if (ec) throw InputError(dir + ": cannot list the folder: " + ec.message());
  for (const fs::directory_entry& e : it) {
    if (!has_trial_extension(e.path())) continue;
    const fs::file_status own = e.symlink_status(ec);
    if (ec) throw InputError(e.path().string() + ": " + ec.message());
    if (fs::is_symlink(own)) {
      // Followed only when it stays in the folder: a link is no way to make a reader open
      // what the folder does not hold.
      const fs::path target = fs::canonical(e.path(), ec);
      if (ec) throw InputError(e.path().string() + ": a symbolic link that leads nowhere (" + ec.message() + ")");
      if (target.parent_path() != inside)
        throw InputError(e.path().string() + ": a symbolic link to " + target.string() + ", outside " + dir +
                         "; only files inside the folder are read (copy the file in, or give it as its own spec)");
      if (!fs::is_regular_file(target, ec))
        throw InputError(e.path().string() + ": a symbolic link to " + target.string() +
                         ", which is not a regular file");
    } else if (!fs::is_regular_file(own)) {
      throw InputError(e.path().string() + ": not a regular file (a folder, FIFO, socket or device is not read)");
    }
    paths.push_back(e.path().string());
  }
  if (paths.empty()) throw InputError(dir + ": the folder holds no trial file (.csv, .hdf5 or .h5)");
  std::sort(paths.begin(), paths.end());
  return paths;
}

std::vector<std::string> group_trial_files(const std::string& dir, const std::string& group) {
  const fs::path json_path = fs::path(dir) / "trials.json";
  std::error_code ec;
  if (!fs::is_regular_file(json_path, ec))
    throw InputError(json_path.string() + ": no trials.json (the list of trials and groups a group needs)");
  const std::vector<std::string> files = folder_trial_files(dir);
  std::vector<std::string> stems;
  for (const auto& f : files) stems.push_back(fs::path(f).stem().string());
  // Files trials.json does not list are in no group: the parser's warning about them is
  // no news to one who asks for a group.
  std::ostringstream ignored;
  const std::vector<broad::Group> groups = broad::read_groups(json_path, stems, ignored);
  std::string names;
  for (const broad::Group& g : groups) {
    if (g.name == group) {
      std::vector<std::string> out;
      for (std::size_t i = 0; i < files.size(); ++i)
        if (std::find(g.trials.begin(), g.trials.end(), stems[i]) != g.trials.end()) out.push_back(files[i]);
      return out;
    }
    names += (names.empty() ? "" : ", ") + g.name;
  }
  throw InputError(json_path.string() + ": no trial of " + dir + " is in group '" + excerpt(group) +
                   "'; groups with trials there: " + (names.empty() ? "none" : names));
}

std::vector<std::string> expand_file_spec(const std::string& spec) {
  if (is_sim_spec(spec)) throw Error("trial spec '" + excerpt(spec) + "': a sim: spec names no file");
  if (is_group_spec(spec)) {
    const auto [group, dir] = split_group_spec(spec);
    return group_trial_files(dir, group);
  }
  if (is_broad_spec(spec)) {
    const std::string dir = required_broad_dir(spec);
    if (spec == "broad") return folder_trial_files(dir);
    const std::string group = spec.substr(6);
    check_group_name(group, spec);
    return group_trial_files(dir, group);
  }
  std::error_code ec;
  if (fs::is_directory(spec, ec)) return folder_trial_files(spec);
  return {spec};
}

std::vector<SimSpec> parse_sim_spec(const std::string& spec) {
  const std::string usage = "expected sim:SCENARIO:SEED[:DURATION_S] (SEED: N, A-B or A,B,...)";
  if (!is_sim_spec(spec)) throw Error("trial spec '" + spec + "': " + usage);
  const auto parts = split(spec.substr(4), ':');
  if (parts.size() < 2 || parts.size() > 3 || parts[0].empty()) throw Error("trial spec '" + spec + "': " + usage);
  std::string duration;
  if (parts.size() == 3) {
    const auto d = parse_real(parts[2]);
    if (!d) throw Error("trial spec '" + spec + "': duration " + number_error(parts[2]));
    if (!(*d > 0.0)) throw Error("trial spec '" + spec + "': duration '" + parts[2] + "' is not positive");
    duration = parts[2];
  }
  if (parts[1].empty()) throw Error("trial spec '" + spec + "': no seed; " + usage);
  std::vector<SimSpec> out;
  for (const auto& item : split(parts[1], ',')) {
    const auto dash = item.find('-');
    std::uint64_t first, last;
    if (dash == std::string::npos) {
      first = last = parse_seed(item, spec);
    } else {
      first = parse_seed(item.substr(0, dash), spec);
      last = parse_seed(item.substr(dash + 1), spec);
      if (last < first) throw Error("trial spec '" + spec + "': empty seed range '" + item + "'");
      if (last - first >= kMaxSeedsPerSpec)
        throw Error("trial spec '" + spec + "': seed range '" + item + "' is over 10000 seeds");
    }
    if (out.size() + (last - first) >= kMaxSeedsPerSpec)
      throw Error("trial spec '" + spec.substr(0, 60) + (spec.size() > 60 ? "..." : "") + "': over 10000 seeds in all");
    for (std::uint64_t s = first;; ++s) {
      out.push_back(SimSpec{parts[0], s, duration});
      if (s == last) break;
    }
  }
  return out;
}

std::uint64_t simulated_samples(const std::vector<std::string>& specs) {
  std::uint64_t total = 0;
  for (const auto& spec : specs) {
    if (!is_sim_spec(spec)) continue;
    const std::vector<SimSpec> flights = parse_sim_spec(spec);
    // Every seed of a spec has the same scenario and duration, so the same length: the
    // configuration (which also checks the duration) is made once, nothing is simulated.
    std::vector<std::pair<std::string, std::string>> overrides;
    if (!flights.front().duration_s.empty()) overrides.emplace_back("duration_s", flights.front().duration_s);
    sim::SimulationConfig config;
    try {
      config = sim::make_config(flights.front().scenario, overrides);
    } catch (const std::exception& e) {
      throw Error("trial spec '" + spec + "': " + e.what());
    }
    // As simulate() counts its samples; the product of two finite positives stays finite.
    const double per_flight = std::round(config.plan.duration_s * config.sensors.imu_rate_hz);
    const std::uint64_t samples =
        per_flight < 1.8e19 ? static_cast<std::uint64_t>(per_flight) : std::numeric_limits<std::uint64_t>::max();
    total = saturating_add(total, saturating_mul(samples, flights.size()));
  }
  return total;
}

void check_simulated_samples(const std::vector<std::string>& specs) {
  const std::uint64_t total = simulated_samples(specs);
  if (total <= kMaxSimulatedSamples) return;
  std::string named;
  for (const auto& spec : specs)
    if (is_sim_spec(spec)) named += (named.empty() ? "" : ", ") + spec.substr(0, 60) + (spec.size() > 60 ? "..." : "");
  if (named.size() > 200) named = named.substr(0, 200) + "...";
  throw Error("trial specs " + named + ": " + std::to_string(total) + " simulated samples in all; at most " +
              std::to_string(kMaxSimulatedSamples) +
              " per command (fewer seeds or a shorter duration; about 5 h of flight at 512 Hz)");
}

std::vector<Trial> load_trial_specs(const std::vector<std::string>& specs, unsigned threads) {
  check_simulated_samples(specs);  // before any flight is simulated
  // Expand every spec into jobs first so the parallel loop fills fixed slots.
  struct Job {
    std::string spec;
    bool simulated = false;
    SimSpec sim;
  };
  std::vector<Job> jobs;
  for (const auto& spec : specs) {
    if (is_sim_spec(spec)) {
      for (const auto& s : parse_sim_spec(spec)) jobs.push_back(Job{spec, true, s});
    } else {
      for (const auto& file : expand_file_spec(spec)) jobs.push_back(Job{file, false, {}});
    }
  }
  std::vector<Trial> trials(jobs.size());
  parallel_for(jobs.size(), threads, [&](std::size_t i) {
    const Job& job = jobs[i];
    if (!job.simulated) {
      trials[i] = read_trial(job.spec);
      return;
    }
    std::vector<std::pair<std::string, std::string>> overrides;
    if (!job.sim.duration_s.empty()) overrides.emplace_back("duration_s", job.sim.duration_s);
    try {
      trials[i] = sim::simulate(job.sim.scenario, job.sim.seed, overrides).trial;
    } catch (const std::exception& e) {
      throw Error("trial spec '" + job.spec + "': " + e.what());
    }
    if (trials[i].source.empty()) trials[i].source = job.spec;
  });
  return trials;
}

}  // namespace afckf::cli
