// afckf merge: the shards of one sweep (afckf sweep --shard K/N) joined into the report the
// unsharded sweep writes, byte for byte (sweep.hpp).
#include <boost/program_options.hpp>
#include <filesystem>
#include <iostream>
#include <map>

#include "afckf/core/error.hpp"
#include "afckf/core/io.hpp"
#include "afckf/core/output.hpp"
#include "common/cli_common.hpp"
#include "common/commands.hpp"
#include "common/usage_error.hpp"
#include "sweep/sweep.hpp"

namespace po = boost::program_options;
namespace fs = std::filesystem;

namespace afckf::cli {

namespace {

/// The shard folders, read: their manifests (in the order given) and which folder holds
/// which shard.
struct ShardSet {
  std::vector<SweepManifest> manifests;
  std::map<std::size_t, std::string> by_index;
  std::size_t count = 0;  ///< N
};

/// Reads every folder's sweep.json and checks that they hold the same sweep, each a
/// distinct shard of the same N, and all N of them. Throws afckf::Error naming the folders.
ShardSet read_shards(const std::vector<std::string>& shards) {
  // Every folder: the same sweep, a distinct shard of the same N.
  ShardSet set;
  std::vector<SweepManifest>& manifests = set.manifests;
  std::map<std::size_t, std::string>& by_index = set.by_index;
  for (const std::string& dir : shards) {
    SweepManifest m = read_sweep_manifest(dir);
    if (!m.shard) throw Error(dir + ": an unsharded sweep, not a shard (it has its report already)");
    if (!manifests.empty()) {
      const SweepManifest& first = manifests.front();
      const std::string differs = first_difference(first.definition_json, m.definition_json);
      if (!differs.empty())
        throw Error(dir + " and " + shards.front() + " are shards of different sweeps (their '" + differs +
                    "' differs)");
      if (m.shard->count != first.shard->count)
        throw Error(dir + " is a shard of " + std::to_string(m.shard->count) + ", " + shards.front() + " of " +
                    std::to_string(first.shard->count));
    }
    const auto [it, fresh] = by_index.emplace(m.shard->index, dir);
    if (!fresh)
      throw Error("shard " + std::to_string(m.shard->index) + "/" + std::to_string(m.shard->count) +
                  " is given twice: " + it->second + " and " + dir);
    manifests.push_back(std::move(m));
  }
  const std::size_t count = manifests.front().shard->count;
  std::string missing;
  for (std::size_t k = 1; k <= count; ++k)
    if (!by_index.count(k)) missing += (missing.empty() ? "" : ", ") + std::to_string(k) + "/" + std::to_string(count);
  if (!missing.empty()) throw Error("missing shard(s) " + missing + " of this sweep");
  set.count = count;
  return set;
}

/// The report settings: the command line's, else the shards' (which must agree).
void settle_report(SweepReport& report, const po::variables_map& vm, const std::vector<SweepManifest>& manifests,
                   const std::vector<std::string>& shards) {
  const SweepReport& shard_report = manifests.front().report;
  if (!vm.count("metric")) report.metric = shard_report.metric;
  if (!vm.count("stat")) report.stat = shard_report.stat;
  if (!vm.count("fail-deg")) report.fail_deg = shard_report.fail_deg;
  for (std::size_t i = 1; i < manifests.size(); ++i) {
    const SweepReport& r = manifests[i].report;
    if ((!vm.count("metric") && r.metric != report.metric) || (!vm.count("stat") && r.stat != report.stat) ||
        (!vm.count("fail-deg") && r.fail_deg != report.fail_deg))
      throw Error(shards[i] + " and " + shards.front() +
                  " were run with different --metric/--stat/--fail-deg; give them to merge");
  }
  // The shards' own report was checked when read: a problem here is --metric/--stat/--fail-deg's.
  if (const std::string problem = report.validate(); !problem.empty()) throw UsageError(problem);
}

/// Every shard's results.csv, read and checked, joined into the rows of all units in unit
/// order. Throws afckf::Error naming an unfinished shard.
std::vector<SweepRow> join_shard_rows(const SweepDefinition& d, const std::vector<std::vector<std::string>>& points,
                                      const ShardSet& set) {
  const std::size_t count = set.count;
  const std::size_t units = points.size() * d.seeds.size();
  std::vector<std::vector<SweepRow>> per_shard(count);
  for (const auto& [index, dir] : set.by_index) {
    const SweepShard share{index, count};
    std::vector<std::size_t> owned;
    for (std::size_t u = 0; u < units; ++u)
      if (share.owns(u)) owned.push_back(u);
    const std::string table = (fs::path(dir) / "results.csv").string();
    if (!fs::exists(fs::symlink_status(table)))
      throw Error("shard " + std::to_string(index) + "/" + std::to_string(count) + " in " + dir +
                  " is not finished (no results.csv): run its afckf sweep again, it resumes");
    per_shard[index - 1] = parse_sweep_rows(d, points, owned, read_file(table, std::size_t{4} << 30), table);
  }
  // Unit u is row u / N of shard u mod N.
  std::vector<SweepRow> rows;
  rows.reserve(units * d.filters.size());
  const std::size_t filters = d.filters.size();
  for (std::size_t u = 0; u < units; ++u) {
    const auto& shard_rows = per_shard[u % count];
    const std::size_t first = (u / count) * filters;
    rows.insert(rows.end(), shard_rows.begin() + static_cast<std::ptrdiff_t>(first),
                shard_rows.begin() + static_cast<std::ptrdiff_t>(first + filters));
  }
  return rows;
}

}  // namespace

int cmd_merge(int argc, char** argv) {
  po::options_description opts(
      "afckf merge: join the shard folders of one sweep (afckf sweep --shard K/N, K = 1..N) into the table, maps and "
      "break points the unsharded sweep writes (the same bytes). Every shard must be there once and finished.\n\n"
      "usage: afckf merge SHARD_DIR... --out DIR\n\noptions");
  std::vector<std::string> shards;
  std::string out;
  SweepReport report;
  opts.add_options()("help,h", "show this help")("shards", po::value(&shards)->multitoken(),
                                                 "the shard folders (also as bare arguments)")(
      "out", po::value(&out), "output folder (required; replaced only if afckf wrote it)")(
      "metric", po::value(&report.metric), "metric of the report (default: the shards')")(
      "stat", po::value(&report.stat), "statistic over seeds (default: the shards')")(
      "fail-deg", po::value(&report.fail_deg), "failure threshold, deg (default: the shards')");
  po::positional_options_description positional;
  positional.add("shards", -1);
  po::variables_map vm;
  if (!parse_options(argc, argv, opts, vm, &positional)) return 0;  // --help printed
  if (out.empty()) throw UsageError("--out DIR is required");
  if (shards.empty()) throw UsageError("no shard folders given (afckf merge SHARD_DIR... --out DIR)");

  const ShardSet set = read_shards(shards);
  settle_report(report, vm, set.manifests, shards);
  const SweepDefinition& d = set.manifests.front().definition;
  const auto points = d.points();
  const std::size_t units = points.size() * d.seeds.size();
  const std::vector<SweepRow> rows = join_shard_rows(d, points, set);

  OutputDirectory folder(out);
  // The filters' parameters as the shards ran them (a merge reads no parameter files).
  const RunMetadata meta{"merge", settings_json(vm), set.manifests.front().parameters};
  write_file_atomic(folder.file("sweep.json"), sweep_manifest(d, std::nullopt, report, meta));
  const std::string summary = write_sweep_report(folder.path(), d, report, rows, meta, std::cerr);
  folder.commit();
  std::cerr << "afckf merge: " << set.count << " shards, " << units << " flights -> " << out << "/summary.md\n";
  std::cout << summary;
  return 0;
}

}  // namespace afckf::cli
