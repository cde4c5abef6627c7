// Failure maps (experiments/src/sweep/sweep.hpp): axes, points, shards, rows, the report's break
// points, and `afckf sweep` / `afckf merge` end to end (shards merged = the unsharded run).
#include <algorithm>
#include <catch2/catch.hpp>
#include <filesystem>
#include <fstream>
#include <functional>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "afckf/core/io.hpp"
#include "afckf/filters/builtin.hpp"
#include "failing_estimator.hpp"
#include "sweep/sweep.hpp"
#include "test_support.hpp"

using namespace afckf;
using namespace afckf::cli;
namespace fs = std::filesystem;

namespace {

/// A small sweep of two filters on short damaged flights: 3 × 2 points × `seeds`.
std::string small_sweep(const std::string& seeds = "1-2") {
  return "sweep --grid gyro_scale_error_z=0:0.02:3 --values mag_motor_field_uT_per_A=0,6 --seeds " + seeds +
         " --duration 4 --filter madgwick,afckf";
}

/// The files of a finished sweep's report.
const std::vector<std::string> kReportFiles = {"results.csv",   "results.json", "points.csv",
                                               "breaks_at.csv", "summary.md",   "sweep.json"};

SweepDefinition two_axis_definition() {
  SweepDefinition d;
  d.axes = {parse_grid_axis("gyro_scale_error_z=0:0.03:4", false), parse_values_axis("rho=0.02,0.05,0.1")};
  d.seeds = {1, 2};
  d.filters = {"f"};
  return d;
}

}  // namespace

TEST_CASE("sweep: a grid axis has N evenly spaced values ending exactly at HI, bad specs name the spec", "[sweep]") {
  const SweepAxis a = parse_grid_axis("gyro_scale_error_z=0:0.03:7", false);
  CHECK(a.key == "gyro_scale_error_z");
  CHECK(a.values == std::vector<std::string>{"0", "0.005", "0.01", "0.015", "0.02", "0.025", "0.03"});
  CHECK(parse_grid_axis("rho=0.05:0.05:1", false).values == std::vector<std::string>{"0.05"});
  const SweepAxis words = parse_values_axis("sensor_preset=calibrated,uncalibrated");
  CHECK_FALSE(words.numeric);
  CHECK(parse_values_axis("imu_rate_hz=100,512").numeric);
  CHECK_THROWS_WITH(parse_grid_axis("rho=0:0.1", false), Catch::Contains("rho=0:0.1") && Catch::Contains("LO:HI:N"));
  CHECK_THROWS_WITH(parse_grid_axis("rho=0.1:0:3", false), Catch::Contains("below"));
  CHECK_THROWS_WITH(parse_grid_axis("rho=0:0.1:0", false), Catch::Contains("N must"));
  CHECK_THROWS_WITH(parse_grid_axis("rho=0:x:3", false), Catch::Contains("HI"));
  CHECK_THROWS_WITH(parse_grid_axis("rho=0:0.1:3", true), Catch::Contains("--lhs"));
  CHECK_THROWS_WITH(parse_grid_axis("r-ho=0:1:2", false), Catch::Contains("not a simulator key"));
  CHECK_THROWS_WITH(parse_values_axis("rho=0.1,,0.2"), Catch::Contains("empty"));
  CHECK_THROWS_WITH(parse_values_axis("rho=0.1,0.1"), Catch::Contains("twice"));
}

TEST_CASE("sweep: points are the grid with the last axis fastest", "[sweep]") {
  const auto points = two_axis_definition().points();
  REQUIRE(points.size() == 12);
  CHECK(points[0] == std::vector<std::string>{"0", "0.02"});
  CHECK(points[1] == std::vector<std::string>{"0", "0.05"});
  CHECK(points[3] == std::vector<std::string>{"0.01", "0.02"});
  CHECK(points[11] == std::vector<std::string>{"0.03", "0.1"});
  CHECK(two_axis_definition().unit_count() == 24);
}

TEST_CASE("sweep: a Latin hypercube puts one sample in each stratum of every range, the same for the same seed",
          "[sweep]") {
  SweepDefinition d;
  d.lhs_samples = 20;
  d.axes = {parse_grid_axis("rho=0:0.2", true), parse_grid_axis("lever_arm_x_m=-0.05:0.05", true),
            parse_values_axis("imu_rate_hz=256,512")};
  d.seeds = {1};
  const auto points = d.points();
  REQUIRE(points.size() == 40);  // 20 samples × 2 listed rates
  for (std::size_t axis = 0; axis < 2; ++axis) {
    const SweepAxis& a = d.axes[axis];
    std::set<long> strata;
    for (std::size_t s = 0; s < 20; ++s) {
      const double v = std::stod(points[2 * s][axis]);
      CHECK(v >= a.lo);
      CHECK(v <= a.hi);
      strata.insert(static_cast<long>(std::floor((v - a.lo) / (a.hi - a.lo) * 20.0)));
      CHECK(points[2 * s + 1][axis] == points[2 * s][axis]);  // the listed axis varies fastest
    }
    CHECK(strata.size() == 20);
  }
  CHECK(points[0][2] == "256");
  CHECK(points[1][2] == "512");
  CHECK(d.points() == points);
  d.lhs_seed = 2;
  CHECK(d.points() != points);
}

TEST_CASE("sweep: N shards own every unit exactly once, each an equal share", "[sweep]") {
  CHECK_THROWS_WITH(parse_shard("0/4"), Catch::Contains("K/N"));
  CHECK_THROWS_WITH(parse_shard("5/4"), Catch::Contains("K/N"));
  CHECK_THROWS_WITH(parse_shard("2"), Catch::Contains("K/N"));
  for (std::size_t n = 1; n <= 7; ++n) {
    std::vector<int> owners(100, 0);
    std::vector<std::size_t> share(n, 0);
    for (std::size_t k = 1; k <= n; ++k) {
      const SweepShard shard = parse_shard(std::to_string(k) + "/" + std::to_string(n));
      for (std::size_t u = 0; u < owners.size(); ++u)
        if (shard.owns(u)) ++owners[u], ++share[k - 1];
    }
    CHECK(std::all_of(owners.begin(), owners.end(), [](int o) { return o == 1; }));
    CHECK(*std::max_element(share.begin(), share.end()) - *std::min_element(share.begin(), share.end()) <= 1);
  }
}

TEST_CASE("sweep: a unit's rows read back give their text, a row of another unit names file and line", "[sweep]") {
  SweepDefinition d;
  d.axes = {parse_values_axis("gyro_scale_error_z=0,0.01")};
  d.seeds = {3};
  d.sim_settings = {{"duration_s", "12"}};  // the spin statistics start 8 s after the failure at 2 s
  d.filters = {"gyro", "madgwick"};
  const Registry& registry = builtin_registry();
  for (const auto& f : d.filters) d.params.emplace(f, registry.get(f).defaults());
  d.record();
  const auto points = d.points();
  std::string log;
  const auto rows = run_sweep_unit(d, registry, points, 1, log);
  CHECK(log.empty());
  REQUIRE(rows.size() == 2);
  CHECK(rows[0].status == "ok");
  CHECK(rows[0].text.rfind("1,0.01,3,gyro,ok,6144,", 0) == 0);
  REQUIRE(rows[1].metrics.size() == sweep_metric_names().size());
  CHECK(rows[1].mean_yaw_rate_rad_s > 14.0);
  const std::string text = sweep_csv_header(d) + rows[0].text + "\n" + rows[1].text + "\n";
  const auto back = parse_sweep_rows(d, points, {1}, text, "u.csv");
  REQUIRE(back.size() == 2);
  CHECK(back[1].text == rows[1].text);
  CHECK(back[1].metrics == rows[1].metrics);
  CHECK_THROWS_WITH(parse_sweep_rows(d, points, {0}, text, "u.csv"), Catch::Contains("u.csv:2"));
  CHECK_THROWS_WITH(parse_sweep_rows(d, points, {1}, text.substr(0, text.size() - 1), "u.csv"),
                    Catch::Contains("u.csv:3") && Catch::Contains("no end"));
  CHECK_THROWS_WITH(parse_sweep_rows(d, points, {1}, "point,x\n", "u.csv"), Catch::Contains("u.csv:1"));
  std::string tampered = text;
  tampered.replace(tampered.find(",ok,"), 4, ",ko,");
  CHECK_THROWS_WITH(parse_sweep_rows(d, points, {1}, tampered, "u.csv"), Catch::Contains("status"));
}

TEST_CASE("sweep: a filter whose estimates are NaN gives a filter_failed row, not NaN or 0 metrics",
          "[sweep][nonfinite]") {
  SweepDefinition d;
  d.axes = {parse_values_axis("gyro_scale_error_z=0")};
  d.seeds = {3};
  d.sim_settings = {{"duration_s", "12"}};
  d.filters = {"gyro", "all_nan"};
  Registry registry;
  register_builtin_filters(registry);
  registry.add(test::failing_filter_info("all_nan", 100.0));
  for (const auto& f : d.filters) d.params.emplace(f, registry.get(f).defaults());
  d.record();
  std::string log;
  const auto rows = run_sweep_unit(d, registry, d.points(), 0, log);
  REQUIRE(rows.size() == 2);
  CHECK(rows[0].status == "ok");
  CHECK(rows[1].status == "filter_failed");
  CHECK(rows[1].metrics.empty());
  CHECK(rows[1].samples == rows[0].samples);
  CHECK(rows[1].text.find(",all_nan,filter_failed," + std::to_string(rows[0].samples) + ",,,,,,,") !=
        std::string::npos);
  CHECK_THAT(log, Catch::Contains("all_nan failed: run failed (") && Catch::Contains("estimates non-finite"));
}

TEST_CASE("sweep: break points — alone, anywhere and the failed share — from known statistics", "[sweep]") {
  // One filter, one seed, 4 × 3 points; the metric is set per point: it fails (> 20°)
  // where the scale error reaches 0.02 at rho 0.02, and from 0.01 at larger rho.
  SweepDefinition d = two_axis_definition();
  d.seeds = {1};
  const auto points = d.points();
  std::vector<SweepRow> rows;
  for (std::size_t p = 0; p < points.size(); ++p) {
    const double scale = std::stod(points[p][0]);
    const bool first_rho = points[p][1] == "0.02";
    const bool fails = first_rho ? scale >= 0.02 : scale >= 0.01;
    SweepRow r;
    r.unit = p;
    r.filter = d.filters.front();
    r.samples = 10;
    r.metrics.assign(sweep_metric_names().size(), fails ? 50.0 : 5.0);
    r.text = std::to_string(p);
    r.text.insert(0, "row ");
    rows.push_back(r);
  }
  const auto dir = test::scratch_dir("sweep_breaks");
  std::ostringstream log;
  const std::string summary = write_sweep_report(dir.string(), d, SweepReport{}, rows, RunMetadata{"sweep"}, log);
  const std::string breaks = test::file_text(dir / "breaks_at.csv");
  INFO(breaks);
  CHECK(breaks.find("f,gyro_scale_error_z,total_rmse_deg,median,20,0.01,0.02,0.01,8,12\n") != std::string::npos);
  // Along rho with the scale at 0: it never fails; anywhere: from the first rho (scale ≥ 0.02).
  CHECK(breaks.find("f,rho,total_rmse_deg,median,20,0.1,,0.02,8,12\n") != std::string::npos);
  CHECK(summary.find("| f | 0.01 | 0.02 | 0.01 | 8 / 12 |") != std::string::npos);
  const std::string stats = test::file_text(dir / "points.csv");
  CHECK(stats.find("0,0,0.02,f,total_rmse_deg,1,5,5,5,5,0\n") != std::string::npos);
  CHECK(test::file_text(dir / "results.csv") == sweep_csv_header(d) + [&] {
    std::string t;
    for (const auto& r : rows) t += r.text + "\n";
    return t;
  }());
}

namespace {
/// Two report files of one sweep, made by sweep and by merge: the same bytes, or for JSON the
/// same apart from the metadata that says how each was made (metadata.hpp).
bool same_report_file(const fs::path& a, const fs::path& b) {
  const std::string x = test::file_text(a), y = test::file_text(b);
  if (a.extension() != ".json") return !x.empty() && x == y;
  auto j = nlohmann::ordered_json::parse(x), k = nlohmann::ordered_json::parse(y);
  const bool same_parameters = j.at("metadata").at("parameters") == k.at("metadata").at("parameters");
  j.erase("metadata");
  k.erase("metadata");
  return same_parameters && j == k;
}
}  // namespace

TEST_CASE("cli sweep: four shards merged give byte for byte the report of the unsharded sweep", "[cli][sweep]") {
  const auto dir = test::scratch_dir("cli_sweep_shards");
  const auto full = test::run_cli(small_sweep() + " --threads 2 --out " + (dir / "full").string());
  INFO(full.out);
  REQUIRE(full.code == 0);
  CHECK(full.out.find("Where each filter breaks") != std::string::npos);
  // stderr is no terminal here: the progress comes as a log line per tenth, the last at 12/12.
  CHECK(full.out.find("[sweep] 6/12 flights (") != std::string::npos);
  CHECK(full.out.find("[sweep] 12/12 flights (") != std::string::npos);
  CHECK(full.out.find("\r") == std::string::npos);
  std::string shard_dirs;
  for (int k = 1; k <= 4; ++k) {
    const std::string out = (dir / (std::string("shard") + std::to_string(k))).string();
    const auto r = test::run_cli(small_sweep() + " --threads 1 --shard " + std::to_string(k) + "/4 --out " + out);
    INFO(r.out);
    REQUIRE(r.code == 0);
    CHECK_FALSE(fs::exists(fs::path(out) / "summary.md"));  // a shard has no report of its own
    shard_dirs += " " + out;
  }
  const auto merged = test::run_cli("merge" + shard_dirs + " --out " + (dir / "merged").string());
  INFO(merged.out);
  REQUIRE(merged.code == 0);
  for (const std::string& f : kReportFiles) {
    INFO(f);
    const std::string a = test::file_text(dir / "full" / f);
    CHECK_FALSE(a.empty());
    if (f.size() < 5 || f.substr(f.size() - 5) != ".json") {
      CHECK(a == test::file_text(dir / "merged" / f));
      continue;
    }
    // The JSON files record how they were made (metadata.hpp): by sweep with --threads 2, by
    // merge from shards. The rest is the same, and so are the filters' parameters.
    auto full_json = nlohmann::ordered_json::parse(a);
    auto merged_json = nlohmann::ordered_json::parse(test::file_text(dir / "merged" / f));
    CHECK(full_json.at("schema_version") == 1);
    CHECK(full_json.at("metadata").at("command") == "sweep");
    CHECK(merged_json.at("metadata").at("command") == "merge");
    CHECK(full_json.at("metadata").at("settings").at("threads") == 2);
    CHECK(full_json.at("metadata").at("parameters") == merged_json.at("metadata").at("parameters"));
    CHECK(full_json.at("metadata").at("parameters").size() == 2);  // the two filters of small_sweep()
    full_json.erase("metadata");
    merged_json.erase("metadata");
    CHECK(full_json == merged_json);
  }
  if (full.out.find("gnuplot is not installed") == std::string::npos) {
    // The same figure but for its title, which names the study by its folder (full, merged).
    std::string merged_script = test::file_text(dir / "merged" / "figures" / "maps.gp");
    for (std::size_t at; (at = merged_script.find("Study merged")) != std::string::npos;)
      merged_script.replace(at, 12, "Study full");
    CHECK(test::file_text(dir / "full" / "figures" / "maps.gp") == merged_script);
    for (const fs::directory_entry& e : fs::directory_iterator(dir / "full" / "figures"))
      if (e.path().extension() == ".dat")
        CHECK(test::file_text(e.path()) == test::file_text(dir / "merged" / "figures" / e.path().filename()));
    const std::string maps = test::file_text(dir / "full" / "figures" / "maps.gp");
    CHECK(maps.find("contour") != std::string::npos);
    // Axis labels from the key schema: gyro_scale_error_z (a fraction, "0.01: reads 1 % high")
    // in %, its grid 0, 0.01, 0.02 as 0, 1, 2; the study (its folder) in the title; viridis.
    CHECK(maps.find("'fixed gyro scale-factor error, body z (%)  [gyro_scale_error_z]'") !=
          std::string::npos);
    CHECK(maps.find("set xtics ('0' 0, '1' 1, '2' 2)") != std::string::npos);
    CHECK(maps.find("'motor-current field per motor per ampere (uT/A)  [mag_motor_field_uT_per_A]'") !=
          std::string::npos);
    CHECK(maps.find("'Study full (damaged-rotor): median over seeds of total RMSE (deg)") != std::string::npos);
    CHECK(maps.find("'#440154'") != std::string::npos);
  }
  // The thread count changes nothing either.
  const auto one = test::run_cli(small_sweep() + " --threads 1 --out " + (dir / "one").string());
  REQUIRE(one.code == 0);
  CHECK(test::file_text(dir / "one" / "results.csv") == test::file_text(dir / "full" / "results.csv"));
  // 6 points × 2 seeds × 2 filters, one header.
  const std::string table = test::file_text(dir / "full" / "results.csv");
  CHECK(std::count(table.begin(), table.end(), '\n') == 25);
}

TEST_CASE("cli sweep: merge names a missing, a duplicated, an unfinished shard and one of another sweep",
          "[cli][sweep]") {
  const auto dir = test::scratch_dir("cli_sweep_merge_errors");
  auto shard = [&](int k, int n, const std::string& extra = "") {
    const std::string out = (dir / (std::string("s") + std::to_string(k) + "of" + std::to_string(n) + extra)).string();
    const auto r =
        test::run_cli(small_sweep("1") + " --threads 1 --shard " + std::to_string(k) + "/" + std::to_string(n) +
                      (extra.empty() ? "" : " --set madgwick.beta=0.3") + " --out " + out);
    INFO(r.out);
    REQUIRE(r.code == 0);
    return out;
  };
  const std::string s1 = shard(1, 3), s2 = shard(2, 3), s3 = shard(3, 3);
  const std::string out = " --out " + (dir / "merged").string();
  auto r = test::run_cli("merge " + s1 + " " + s3 + out);
  CHECK(r.code == 1);
  CHECK(r.out.find("missing shard(s) 2/3") != std::string::npos);
  r = test::run_cli("merge " + s1 + " " + s2 + " " + s2 + " " + s3 + out);
  CHECK(r.code == 1);
  CHECK(r.out.find("shard 2/3 is given twice") != std::string::npos);
  const std::string other = shard(2, 3, "beta");
  r = test::run_cli("merge " + s1 + " " + other + " " + s3 + out);
  CHECK(r.code == 1);
  CHECK(r.out.find("different sweeps") != std::string::npos);
  CHECK(r.out.find("filter_parameters") != std::string::npos);
  fs::remove(fs::path(s3) / "results.csv");
  r = test::run_cli("merge " + s1 + " " + s2 + " " + s3 + out);
  CHECK(r.code == 1);
  CHECK(r.out.find("shard 3/3 in " + s3 + " is not finished") != std::string::npos);
  CHECK_FALSE(fs::exists(dir / "merged"));
  r = test::run_cli("merge " + (dir / "nothing").string() + out);
  CHECK(r.code == 1);
  CHECK(r.out.find("no sweep.json") != std::string::npos);
}

TEST_CASE("cli sweep: an interrupted sweep resumes to the same table, other folders are refused", "[cli][sweep]") {
  const auto dir = test::scratch_dir("cli_sweep_resume");
  const std::string out = (dir / "maps").string();
  const std::string args = small_sweep("1") + " --threads 1 --out " + out;
  REQUIRE(test::run_cli(args).code == 0);
  const std::string table = test::file_text(fs::path(out) / "results.csv");
  // What an interrupted run leaves: some units, no table.
  fs::remove(fs::path(out) / "results.csv");
  fs::remove(fs::path(out) / "units" / sweep_unit_file(2));
  fs::remove(fs::path(out) / "units" / sweep_unit_file(5));
  const auto resumed = test::run_cli(args);
  INFO(resumed.out);
  REQUIRE(resumed.code == 0);
  CHECK(resumed.out.find("6 flights, 4 done before") != std::string::npos);
  CHECK(resumed.out.find("2 flights in") != std::string::npos);
  CHECK(test::file_text(fs::path(out) / "results.csv") == table);
  // A damaged unit file is named with its line, not silently recomputed or trusted.
  {
    std::ofstream f(fs::path(out) / "units" / sweep_unit_file(1), std::ios::app);
    f << "1,0,6,1,afckf,ok,1\n";
  }
  auto r = test::run_cli(args);
  CHECK(r.code == 1);
  CHECK(r.out.find(sweep_unit_file(1) + ":4") != std::string::npos);
  // A link planted in place of a unit file is refused, not followed.
  fs::remove(fs::path(out) / "units" / sweep_unit_file(1));
  fs::create_symlink("/etc/hostname", fs::path(out) / "units" / sweep_unit_file(1));
  r = test::run_cli(args);
  CHECK(r.code == 1);
  CHECK(r.out.find(sweep_unit_file(1) + ": not a regular file") != std::string::npos);
  // Another sweep, another shard, and a folder afckf did not write are refused.
  r = test::run_cli(small_sweep("2") + " --threads 1 --out " + out);
  CHECK(r.code == 1);
  CHECK(r.out.find("holds a different sweep (its 'seeds' differs") != std::string::npos);
  r = test::run_cli(args + " --shard 1/2");
  CHECK(r.code == 1);
  CHECK(r.out.find("not shard 1/2") != std::string::npos);
  fs::create_directories(dir / "mine");
  { std::ofstream(dir / "mine" / "notes.txt") << "keep me\n"; }
  r = test::run_cli(small_sweep() + " --out " + (dir / "mine").string());
  CHECK(r.code == 1);
  CHECK(r.out.find("was not written by afckf") != std::string::npos);
  CHECK(test::file_text(dir / "mine" / "notes.txt") == "keep me\n");
}

TEST_CASE("cli sweep: bad axes and point values are refused before any flight, naming them", "[cli][sweep]") {
  const auto dir = test::scratch_dir("cli_sweep_bad");
  const std::string out = " --out " + (dir / "x").string();
  // Every case is the command line's (a sweep reads no file of the user's): exit code 2.
  auto r = test::run_cli("sweep --grid rho=0:1.5:3 --seeds 1 --duration 3 --filter gyro" + out);
  CHECK(r.code == 2);
  CHECK(r.out.find("point 2 (rho=1.5)") != std::string::npos);
  CHECK(r.out.find("rho = 1.5 is outside [0, 1)") != std::string::npos);
  CHECK_FALSE(fs::exists(dir / "x"));
  r = test::run_cli("sweep --grid no_such_key=0:1:2 --seeds 1 --duration 3 --filter gyro" + out);
  CHECK(r.code == 2);
  CHECK(r.out.find("no_such_key") != std::string::npos);
  r = test::run_cli("sweep --grid rho=0:0.1:2 --values rho=0.2 --filter gyro" + out);
  CHECK(r.code == 2);
  CHECK(r.out.find("swept twice") != std::string::npos);
  r = test::run_cli("sweep --grid rho=0:0.1:2 --set rho=0.2 --filter gyro" + out);
  CHECK(r.code == 2);
  CHECK(r.out.find("both swept and fixed") != std::string::npos);
  r = test::run_cli("sweep --filter gyro" + out);
  CHECK(r.code == 2);
  CHECK(r.out.find("nothing to sweep") != std::string::npos);
  r = test::run_cli("sweep --grid rho=0:0.1:2 --metric rms" + out);
  CHECK(r.code == 2);
  CHECK(r.out.find("--metric 'rms'") != std::string::npos);
}

TEST_CASE("cli sweep: a flight whose vehicle loses control is no flight, left out of the maps, and said so",
          "[cli][sweep]") {
  const auto dir = test::scratch_dir("cli_sweep_lost");
  const auto r = test::run_cli("sweep --values rho=0.05,0.3 --seeds 1 --duration 10 --filter gyro,madgwick --out " +
                               (dir / "m").string());
  INFO(r.out);
  REQUIRE(r.code == 0);
  CHECK(r.out.find("point 1 (rho=0.3) seed 1: the vehicle lost control") != std::string::npos);
  const std::string table = test::file_text(dir / "m" / "results.csv");
  CHECK(table.find("\n1,0.3,1,gyro,no_flight,,,,,,,,\n") != std::string::npos);
  CHECK(table.find("\n0,0.05,1,gyro,ok,5120,") != std::string::npos);
  const std::string stats = test::file_text(dir / "m" / "points.csv");
  CHECK(stats.find("1,0.3,madgwick,total_rmse_deg,0,,,,,0\n") != std::string::npos);
}

TEST_CASE("sweep: a list axis is taken in the order given, benign to severe, also when it descends", "[sweep]") {
  // Less drag is a faster spin: listed descending, the break is at the first failing entry.
  SweepDefinition d;
  d.axes = {parse_values_axis("body_drag_yaw=1.5e-4,1e-4,0.5e-4")};
  d.seeds = {1};
  d.filters = {"f"};
  std::vector<SweepRow> rows;
  for (std::size_t p = 0; p < 3; ++p) {
    SweepRow r;
    r.unit = p;
    r.filter = d.filters.front();
    r.metrics.assign(sweep_metric_names().size(), p == 0 ? 5.0 : 90.0);
    rows.push_back(r);
  }
  const auto dir = test::scratch_dir("sweep_list_order");
  std::ostringstream log;
  (void)write_sweep_report(dir.string(), d, SweepReport{}, rows, RunMetadata{"sweep"}, log);
  CHECK(
      test::file_text(dir / "breaks_at.csv").find("f,body_drag_yaw,total_rmse_deg,median,20,1.5e-4,1e-4,1e-4,2,3\n") !=
      std::string::npos);
}

TEST_CASE("cli sweep: Latin-hypercube points shard and merge like a grid, and draw a scatter", "[cli][sweep]") {
  const auto dir = test::scratch_dir("cli_sweep_lhs");
  const std::string args =
      "sweep --lhs 6 --lhs-seed 3 --grid gyro_scale_error_z=0:0.02 --grid mag_motor_field_uT_per_A=0:6 --seeds 1 "
      "--duration 3 --filter gyro,madgwick --threads 1";
  const auto full = test::run_cli(args + " --out " + (dir / "full").string());
  INFO(full.out);
  REQUIRE(full.code == 0);
  for (int k = 1; k <= 2; ++k)
    REQUIRE(
        test::run_cli(args + " --shard " + std::to_string(k) + "/2 --out " + (dir / std::to_string(k)).string()).code ==
        0);
  const auto merged = test::run_cli("merge " + (dir / "1").string() + " " + (dir / "2").string() + " --out " +
                                    (dir / "merged").string());
  INFO(merged.out);
  REQUIRE(merged.code == 0);
  for (const std::string& f : kReportFiles) {
    INFO(f);
    CHECK(same_report_file(dir / "full" / f, dir / "merged" / f));
  }
  CHECK(test::file_text(dir / "full" / "sweep.json").find("\"lhs_samples\": 6") != std::string::npos);
  const std::string table = test::file_text(dir / "full" / "results.csv");
  CHECK(std::count(table.begin(), table.end(), '\n') == 13);  // 6 points × 2 filters + header
  if (full.out.find("gnuplot is not installed") != std::string::npos) {
    WARN("gnuplot is absent: the scatter is not tested");
  } else {
    CHECK(test::file_text(dir / "full" / "figures" / "maps.gp").find("with points") != std::string::npos);
    CHECK(fs::file_size(dir / "full" / "figures" / "maps.png") > 1000);
  }
}

TEST_CASE("cli sweep: too many flights are refused before any is made, non-finite ranges too", "[cli][sweep]") {
  const auto dir = test::scratch_dir("cli_sweep_limits");
  const std::string out = " --out " + (dir / "x").string();
  auto r = test::run_cli("sweep --grid rho=0:0.1:10000 --grid mag_rate_hz=10:100:10000 --seeds 1-5" + out);
  CHECK(r.code == 2);  // a usage error
  CHECK(r.out.find("more than 10^7 flights") != std::string::npos);
  r = test::run_cli("sweep --grid rho=-1e308:1e308:3" + out);
  CHECK(r.code == 2);  // a usage error
  CHECK(r.out.find("not finite") != std::string::npos);
  CHECK_FALSE(fs::exists(dir / "x"));
}

TEST_CASE("cli sweep: merge refuses a crafted sweep.json, naming the member, and writes nothing", "[cli][sweep]") {
  const auto dir = test::scratch_dir("cli_sweep_crafted");
  const std::string shard = (dir / "s").string();
  REQUIRE(
      test::run_cli("sweep --values rho=0.05 --seeds 1 --duration 2 --filter gyro --shard 1/1 --out " + shard).code ==
      0);
  const std::string original = test::file_text(fs::path(shard) / "sweep.json");
  auto craft = [&](const std::function<void(nlohmann::ordered_json&)>& change) {
    auto j = nlohmann::ordered_json::parse(original);
    change(j);
    std::ofstream(fs::path(shard) / "sweep.json", std::ios::trunc) << j.dump(2);
    return test::run_cli("merge " + shard + " --out " + (dir / "merged").string());
  };
  struct Case {
    const char* what;
    std::function<void(nlohmann::ordered_json&)> change;
    const char* member;
  };
  const std::vector<Case> cases = {
      {"a filter name that is a path", [](auto& j) { j["definition"]["filters"][0] = "../../evil"; }, "'filters'"},
      {"a filter twice",
       [](auto& j) {
         j["definition"]["filters"] = {"gyro", "gyro"};
       },
       "'filters'"},
      {"an axis key with a slash", [](auto& j) { j["definition"]["axes"][0]["key"] = "a/b"; }, "'axes'"},
      {"a value with a comma", [](auto& j) { j["definition"]["axes"][0]["values"][0] = "1,2"; }, "'axes'"},
      {"a scenario with a space", [](auto& j) { j["definition"]["scenario"] = "x y"; }, "'scenario'"},
      {"10^8 flights",
       [](auto& j) {
         j["definition"]["seeds"] = std::vector<int>(10000, 1);
         j["definition"]["axes"][0]["values"] = std::vector<std::string>{};
         for (int i = 0; i < 10000; ++i) j["definition"]["axes"][0]["values"].push_back(std::to_string(i));
       },
       "10^7 flights"},
      {"a non-finite range",
       [](auto& j) {
         j["definition"]["sampling"] = {{"lhs_samples", 4}, {"lhs_seed", 1}};
         j["definition"]["axes"][0] = {{"key", "rho"}, {"range", {-1e308, 1e308}}};
       },
       "'axes'"},
      {"shard 2 of 1", [](auto& j) { j["shard"]["index"] = 2; }, "shard index 2"},
      {"an unknown format", [](auto& j) { j["format"] = "afckf-sweep 9"; }, "format"},
  };
  for (const Case& c : cases) {
    INFO(c.what);
    const auto r = craft(c.change);
    INFO(r.out);
    CHECK(r.code == 1);
    CHECK(r.out.find(c.member) != std::string::npos);
    CHECK(r.out.find("sweep.json") != std::string::npos);
    CHECK_FALSE(fs::exists(dir / "merged"));
  }
  CHECK_FALSE(fs::exists(dir.parent_path() / "evil"));
}
