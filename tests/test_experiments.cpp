// `afckf paper` and `afckf broad` end to end through the built binary.
#include <catch2/catch.hpp>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <limits>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "ablate/ablate.hpp"
#include "afckf/core/error.hpp"
#include "afckf/core/io.hpp"
#include "afckf/core/output.hpp"
#include "afckf/core/synthetic.hpp"
#include "afckf/filters/builtin.hpp"
#include "broad/broad.hpp"
#include "common/commands.hpp"
#include "common/long_table.hpp"
#include "common/trial_source.hpp"
#include "failing_estimator.hpp"
#include "paper/paper.hpp"
#include "test_support.hpp"

using namespace afckf;
namespace fs = std::filesystem;

namespace {
using Run = test::CliRun;
Run run_afckf(const std::string& args) { return test::run_cli(args); }
bool contains(const std::string& text, const std::string& what) { return text.find(what) != std::string::npos; }
}  // namespace

TEST_CASE("paper: one short seed writes every table, figure and the index", "[experiments][paper]") {
  const auto dir = test::scratch_dir("paper");
  const Run r =
      run_afckf("paper --seeds 1 --duration 5 --timing-min-time 0.01 --timing-repetitions 1 --out " + dir.string());
  INFO(r.out);
  REQUIRE(r.code == 0);
  for (const std::string id : {"I", "II", "III", "IV", "V"})
    for (const std::string ext : {".md", ".csv", ".tex"}) CHECK(fs::exists(dir / ("table_" + id + ext)));
  for (const std::string fig :
       {"fig2_damaged-rotor_yaw_error", "fig3_damaged-rotor_pitch_error", "fig4_damaged-rotor_roll_error",
        "fig5_healthy_yaw_error", "fig6_healthy_pitch_error", "fig7_healthy_roll_error"}) {
    CHECK(fs::exists(dir / (fig + ".csv")));
    CHECK(fs::exists(dir / (fig + ".png")));
    CHECK(fs::exists(dir / (fig + ".svg")));
  }
  const std::string readme = read_file((dir / "README.md").string());
  CHECK(contains(readme, "simulated"));
  CHECK(contains(readme, "commit"));
  CHECK(contains(readme, "as published"));
  const std::string table1 = read_file((dir / "table_I.md").string());
  // Both AFCKFs, labelled: the paper's as printed and this project's.
  CHECK(contains(table1, "afckf (AFCKF, extended)"));
  CHECK(contains(table1, "afckf_paper (AFCKF as printed)"));
  CHECK(contains(table1, "9.8865"));  // the paper's AFCKF yaw RMS beside ours
  const auto json = nlohmann::json::parse(read_file((dir / "results.json").string()));
  CHECK(json.at("schema_version") == 1);
  const auto& meta = json.at("metadata");
  CHECK(meta.at("command") == "paper");
  CHECK(meta.at("settings").at("seeds") == 1);
  CHECK(meta.at("settings").at("init") == "truth");  // defaulted
  CHECK(meta.at("settings").at("timing-min-time") == 0.01);
  // Every filter run, each with its full parameter set at the defaults.
  const Registry& registry = builtin_registry();
  CHECK(meta.at("parameters").size() == registry.names().size());
  for (const std::string& name : registry.names())
    CHECK(meta.at("parameters").at(name).size() == registry.get(name).defaults().schema().size());
  CHECK(json.at("scenarios").contains("damaged-rotor"));
  CHECK(json.at("scenarios").contains("healthy"));
  CHECK(json.at("table_V").is_array());
  // Every number finite: a NaN or infinity would be written as null.
  std::function<void(const nlohmann::json&)> no_null = [&](const nlohmann::json& j) {
    CHECK_FALSE(j.is_null());
    if (j.is_structured())
      for (const auto& item : j) no_null(item);
  };
  no_null(json);
  fs::remove_all(dir);
}

TEST_CASE("paper: bad options are clear errors", "[experiments][paper]") {
  CHECK(run_afckf("paper --seeds 0 --out /tmp/x").code != 0);
  const Run r = run_afckf("paper --seeds 1 --duration 1 --sim nosuchkey=1 --out /tmp/afckf_never_written");
  CHECK(r.code != 0);
  CHECK(contains(r.out, "nosuchkey"));
}

TEST_CASE("broad: two BROAD trials give per-trial and per-group tables and a chart", "[experiments][broad]") {
  const auto data = test::shared_data_dir();
  if (!test::require_broad_data()) return;
  const auto dir = test::scratch_dir("broad");
  const Run r = run_afckf(
      "broad --dir " + data.string() +
      " --trials 02_undisturbed_slow_rotation_B,24_disturbed_tapping_A --filter gyro,accmag --out " + dir.string());
  INFO(r.out);
  REQUIRE(r.code == 0);
  // The files are named after the metrics (metric_fields).
  for (const std::string base : {"per_trial_total_rmse_deg", "per_trial_heading_rmse_deg",
                                 "per_trial_inclination_rmse_deg", "groups_total_rmse_deg"})
    for (const std::string ext : {".md", ".csv", ".tex"}) CHECK(fs::exists(dir / (base + ext)));
  CHECK(fs::exists(dir / "group_means_total.png"));
  // For a reader "GROUP (N)"; for a program the group and its count in columns of their own.
  const std::string groups = read_file((dir / "groups_total_rmse_deg.md").string());
  CHECK(contains(groups, "undisturbed (1)"));
  CHECK(contains(groups, "tapping (1)"));
  CHECK(contains(groups, "all_trials (2)"));
  const std::string groups_csv = read_file((dir / "groups_total_rmse_deg.csv").string());
  CHECK(groups_csv.rfind("group,n_trials,gyro,accmag\n", 0) == 0);
  CHECK(contains(groups_csv, "\nall_trials,2,"));
  CHECK_FALSE(contains(groups_csv, "("));
  // results.json: the metadata, with the parameters of the two filters at their defaults.
  const auto results = nlohmann::json::parse(read_file((dir / "results.json").string()));
  CHECK(results.at("schema_version") == 1);
  CHECK(results.at("metadata").at("command") == "broad");
  CHECK(results.at("metadata").at("settings").at("dir") == data.string());
  const Registry& registry = builtin_registry();
  for (const std::string filter : {"gyro", "accmag"}) {
    const ParamSet defaults = registry.get(filter).defaults();
    CHECK(results.at("metadata").at("parameters").at(filter).size() == defaults.schema().size());
    for (const ParamSpec& spec : defaults.schema())
      if (spec.kind == ParamKind::kReal)
        CHECK(results.at("metadata").at("parameters").at(filter).at(spec.name) == defaults.get(spec.name));
  }
  CHECK(nlohmann::json::parse(read_file((dir / "classes.json").string())).at("schema_version") == 1);
  // results_long.csv: 2 trials x 2 filters x 9 metrics runs, then per group and filter the
  // mean; the mean over all_trials of the total RMSE is the table's number.
  const std::string long_csv = read_file((dir / "results_long.csv").string());
  CHECK(long_csv.rfind("trial,filter,group,n_trials,metric,value,unit,status\n", 0) == 0);
  std::size_t run_rows = 0;
  for (std::size_t at = long_csv.find("\n02_undisturbed_slow_rotation_B,gyro,,1,"); at != std::string::npos;
       at = long_csv.find("\n02_undisturbed_slow_rotation_B,gyro,,1,", at + 1))
    ++run_rows;
  CHECK(run_rows == metric_fields().size());
  const std::string table_mean = groups_csv.substr(groups_csv.find("\nall_trials,2,") + 14);
  CHECK(contains(long_csv,
                 "\n,gyro,all_trials,2,total_rmse_deg," + table_mean.substr(0, table_mean.find(',')) + ",deg,ok\n"));
  CHECK(run_afckf("broad --dir " + data.string() + " --trials nosuch --out " + dir.string()).code != 0);
  fs::remove_all(dir);
}

namespace {
/// One number of a paper table CSV (rows yaw/pitch/roll, columns FILTER_mean, ...).
double table_value(const fs::path& csv, const std::string& axis, const std::string& column) {
  const std::string text = read_file(csv.string());
  std::istringstream in(text);
  std::string header;
  std::getline(in, header);
  std::vector<std::string> names;
  {
    std::istringstream h(header);
    for (std::string cell; std::getline(h, cell, ',');) names.push_back(cell);
  }
  for (std::string line; std::getline(in, line);) {
    std::istringstream row(line);
    std::vector<std::string> cells;
    for (std::string cell; std::getline(row, cell, ',');) cells.push_back(cell);
    if (cells.empty() || cells[0] != axis) continue;
    for (std::size_t i = 0; i < names.size() && i < cells.size(); ++i)
      if (names[i] == column) return std::stod(cells[i]);
  }
  FAIL("no " << axis << "/" << column << " in " << csv.string());
  return 0.0;
}
}  // namespace

TEST_CASE("paper: --calibration with {seed} corrects each simulated flight and sets the AFCKF's omega",
          "[experiments][paper][calibration]") {
  const auto dir = test::scratch_dir("paper_calibration");
  // The true constants of seed 1's uncalibrated sensors, as `afckf simulate` writes them.
  REQUIRE(run_afckf("simulate --seed 1 --duration 8 --set sensor_preset=uncalibrated --out " +
                    (dir / "flight1.csv").string())
              .code == 0);
  REQUIRE(fs::exists(dir / "flight1.truth.ini"));
  const std::string common =
      "paper --seeds 1 --duration 8 --filter afckf --sim sensor_preset=uncalibrated "
      "--timing-min-time 0.01 --timing-repetitions 1 --threads 1 --out ";
  const Run raw = run_afckf(common + (dir / "raw").string());
  REQUIRE(raw.code == 0);
  const Run corrected =
      run_afckf(common + (dir / "corrected").string() + " --calibration " + (dir / "flight{seed}.truth.ini").string());
  INFO(corrected.out);
  REQUIRE(corrected.code == 0);
  CHECK(contains(corrected.out, "afckf.omega_1_m = -0.01 from the calibration"));
  CHECK(contains(read_file((dir / "corrected" / "README.md").string()), "calibration: `"));
  // Uncalibrated gyro offsets of up to 20 deg/s ruin the raw run; corrected, the AFCKF is
  // as accurate as on the calibrated preset (sub-degree roll/pitch).
  for (const char* table : {"table_I.csv", "table_III.csv"})
    for (const char* axis : {"pitch", "roll"}) {
      INFO(table << " " << axis);
      const double before = table_value(dir / "raw" / table, axis, "afckf_mean");
      const double after = table_value(dir / "corrected" / table, axis, "afckf_mean");
      CHECK(before > 5.0);
      CHECK(after < 1.0);
    }
  // Seed 2 has no file: a clear error naming it, and nothing written.
  const Run missing = run_afckf("paper --seeds 2 --duration 8 --filter afckf --out " + (dir / "never").string() +
                                " --calibration " + (dir / "flight{seed}.truth.ini").string());
  CHECK(missing.code != 0);
  CHECK(contains(missing.out, "flight2.truth.ini"));
  CHECK_FALSE(fs::exists(dir / "never"));
  fs::remove_all(dir);
}

TEST_CASE("broad: --calibration applies one file to every trial and hands omega to the AFCKF",
          "[experiments][broad][calibration]") {
  const auto data = test::shared_data_dir();
  if (!test::require_broad_data()) return;
  const auto dir = test::scratch_dir("broad_calibration");
  const std::string trials = " --trials 02_undisturbed_slow_rotation_B,24_disturbed_tapping_A --threads 1";
  // A wrong gyro offset of 2 deg/s on x: the gyro-only filter must get worse on both trials.
  const std::string cal = (dir / "cal.ini").string();
  write_file_atomic(cal,
                    "# test calibration\ngyro_offset_x_rad_s = 0.0349\ngyro_offset_y_rad_s = 0\ngyro_offset_z_rad_s = "
                    "0\nomega1_m = 0.004\n");
  const Run plain =
      run_afckf("broad --dir " + data.string() + trials + " --filter gyro,afckf --out " + (dir / "plain").string());
  REQUIRE(plain.code == 0);
  const Run with = run_afckf("broad --dir " + data.string() + trials + " --filter gyro,afckf --calibration " + cal +
                             " --out " + (dir / "with").string());
  INFO(with.out);
  REQUIRE(with.code == 0);
  CHECK(contains(with.out, "applied to 2 trial(s)"));
  CHECK(contains(with.out, "afckf.omega_1_m = 0.004 from the calibration"));
  CHECK(contains(read_file((dir / "with" / "README.md").string()), "calibration " + cal));
  auto gyro_total = [&](const std::string& run, const std::string& trial) {
    const std::string text = read_file((dir / run / "per_trial_total_rmse_deg.csv").string());
    const auto at = text.find(trial + ",");
    REQUIRE(at != std::string::npos);
    return std::stod(text.substr(at + trial.size() + 1));  // first column: gyro
  };
  for (const std::string trial : {"02_undisturbed_slow_rotation_B", "24_disturbed_tapping_A"}) {
    INFO(trial);
    CHECK(gyro_total("with", trial) > gyro_total("plain", trial) + 1.0);
  }
  // Several files merge in order: the later file's omega wins, the earlier's gyro stays.
  const std::string later = (dir / "later.ini").string();
  write_file_atomic(later, "omega1_m = 0.002\n");
  const Run merged = run_afckf("broad --dir " + data.string() + trials + " --filter gyro,afckf --calibration " + cal +
                               " " + later + " --out " + (dir / "merged").string());
  INFO(merged.out);
  CHECK(merged.code == 0);
  CHECK(contains(merged.out, "afckf.omega_1_m = 0.002 from the calibration"));
  CHECK(contains(merged.out, "later.ini: omega1/omega2 (over the files before it)"));
  CHECK(gyro_total("merged", "02_undisturbed_slow_rotation_B") == gyro_total("with", "02_undisturbed_slow_rotation_B"));
  // --set wins over the calibration file.
  const Run explicit_set = run_afckf("broad --dir " + data.string() + trials + " --filter afckf --calibration " + cal +
                                     " --set afckf.omega_1_m=0 --out " + (dir / "set").string());
  CHECK(explicit_set.code == 0);
  CHECK(contains(explicit_set.out, "afckf.omega_1_m given by command line (--set afckf.omega_1_m=0): kept 0"));
  // A malformed file: the error names file and line; no output folder.
  write_file_atomic(cal, "gyro_offset_x_rad_s = 0.1\nthis line is wrong\n");
  const Run bad = run_afckf("broad --dir " + data.string() + trials + " --filter gyro --calibration " + cal +
                            " --out " + (dir / "bad").string());
  CHECK(bad.code != 0);
  CHECK(contains(bad.out, cal + ":2"));
  CHECK_FALSE(fs::exists(dir / "bad"));
  fs::remove_all(dir);
}

// The steps themselves, without the binary.

TEST_CASE("paper steps: the tables hold yaw, pitch, roll of every seed in filter order", "[experiments][paper]") {
  const auto& spec = cli::paper::scenarios().front();
  CHECK(spec.rms_table == "I");
  auto metrics = [](double yaw, double pitch, double roll) {
    ErrorMetrics m;
    m.euler_rms_deg = {roll, pitch, yaw};
    m.euler_var_deg2 = {roll * roll, pitch * pitch, yaw * yaw};
    return m;
  };
  const std::vector<std::string> names = {"b_filter", "a_filter"};
  const std::vector<cli::paper::Run> runs = {{1, {metrics(10, 2, 1), metrics(100, 20, 3)}},
                                             {2, {metrics(30, 4, 1), metrics(200, 40, 5)}}};
  const auto tables = cli::paper::axis_tables(spec, names, runs);
  const cli::AxisTable& rms = tables[0];
  CHECK(rms.id == "I");
  CHECK(tables[1].id == "II");
  CHECK(rms.filters == names);
  CHECK(rms.rows[0][0].mean == 20.0);  // yaw of b_filter over both seeds
  CHECK(rms.rows[0][0].min == 10.0);
  CHECK(rms.rows[0][0].max == 30.0);
  CHECK(rms.rows[1][1].mean == 30.0);  // pitch of a_filter
  CHECK(rms.rows[2][1].max == 5.0);    // roll of a_filter
  CHECK(tables[1].rows[0][1].max == 40000.0);
  // results.json: names escaped, doubles exact, filter order kept.
  const std::vector<std::string> odd = {"quote\"d", "back\\slash"};
  std::vector<cli::paper::Run> exact = {{7,
                                         {metrics(0.1 + 0.2, 1e-300, 123456789.123456789),
                                          metrics(std::numeric_limits<double>::denorm_min(), 2.0 / 3.0, 1e300)}}};
  const auto json = nlohmann::ordered_json::parse(
      cli::json_text(cli::paper::scenario_json(odd, exact, cli::paper::axis_tables(spec, odd, exact))));
  const auto& filters = json.at("runs").at(0).at("filters");
  CHECK(json.at("runs").at(0).at("seed") == 7);
  CHECK(filters.begin().key() == odd[0]);
  CHECK(filters.at(odd[0]).at("yaw_rms_deg").get<double>() == 0.1 + 0.2);
  CHECK(filters.at(odd[0]).at("pitch_rms_deg").get<double>() == 1e-300);
  CHECK(filters.at(odd[0]).at("roll_rms_deg").get<double>() == 123456789.123456789);
  CHECK(filters.at(odd[1]).at("yaw_rms_deg").get<double>() == std::numeric_limits<double>::denorm_min());
  CHECK(filters.at(odd[1]).at("pitch_rms_deg").get<double>() == 2.0 / 3.0);
  CHECK(json.at("tables").at("I").at(odd[1]).at("roll").at("mean").get<double>() == 1e300);
}

TEST_CASE("broad steps: groups of trials.json in its order, restricted to the trials present", "[experiments][broad]") {
  const auto dir = test::scratch_dir("broad_groups");
  const auto path = dir / "trials.json";
  write_file_atomic(path.string(), R"({"groups": [{"name": "all"}, {"name": "empty"}, {"name": "fast \"one\""}],
    "trials": {"a": {"groups": ["all", "fast \"one\""]}, "b": {"groups": ["all"]}, "c": {"groups": ["empty"]}}})");
  std::ostringstream log;
  const auto groups = cli::broad::read_groups(path, {"b", "a", "unlisted"}, log);
  REQUIRE(groups.size() == 2);  // "empty" has none of the present trials
  CHECK(groups[0].name == "all");
  CHECK(groups[0].trials == std::vector<std::string>{"b", "a"});
  CHECK(groups[1].name == "fast \"one\"");
  CHECK(groups[1].trials == std::vector<std::string>{"a"});
  CHECK(contains(log.str(), "unlisted is not listed"));

  // Tables from the groups: the mean per group, rows "NAME (N)".
  cli::broad::Results results{{"b", "a"}, {"f"}, std::vector<cli::EvalRow>(2)};
  results.rows[0].metrics.total_rmse_deg = 1.0;
  results.rows[1].metrics.total_rmse_deg = 4.0;
  const auto per_group = cli::broad::per_group_table(results, groups, 0);
  REQUIRE(per_group.rows.size() == 2);
  CHECK(per_group.rows[0].first == "all (2)");
  CHECK(per_group.rows[0].second == std::vector<double>{2.5});
  CHECK(per_group.rows[1].second == std::vector<double>{4.0});
  const auto per_trial = cli::broad::per_trial_table(results, 0);
  CHECK(per_trial.rows.back().first == "mean");
  CHECK(per_trial.rows.back().second == std::vector<double>{2.5});

  // Not JSON, or JSON of the wrong shape, however deeply nested (10⁶ levels once overflowed
  // a recursive parser's stack): an input error that names the file.
  for (const std::string& text : {std::string("{\"groups\": ["), std::string(1000000, '['),
                                  std::string(1000000, '[') + std::string(1000000, ']')}) {
    write_file_atomic(path.string(), text);
    try {
      cli::broad::read_groups(path, {"a"}, log);
      FAIL("no error for " << text.substr(0, 20));
    } catch (const InputError& e) {
      CHECK(contains(e.what(), path.string()));
    }
  }
  fs::remove_all(dir);
}

TEST_CASE("failed runs: eval and broad mark a filter whose estimates are NaN, in every format, never as 0",
          "[experiments][broad][nonfinite]") {
  // acos(min(1, NaN)) = 0: a filter that output NaN used to get BROAD errors of 0.000.
  SyntheticOptions o;
  o.name = "flight";
  o.duration_s = 2.0;
  o.rate_hz = 100.0;
  o.body_rate_rad_s = [](double t) { return Vec3(0.3, 0.2 * t, 0.4); };
  const std::vector<Trial> trials{make_synthetic_trial(o)};
  const std::size_t n = trials[0].size();
  Registry registry;
  register_builtin_filters(registry);
  registry.add(test::failing_filter_info("all_nan", 100.0));          // NaN throughout
  registry.add(test::failing_filter_info("half_nan", 100.0, n / 2));  // NaN from the middle on
  const std::vector<std::string> names = {"gyro", "all_nan", "half_nan"};
  std::map<std::string, ParamSet> params;
  for (const auto& f : names) params.emplace(f, registry.get(f).defaults());
  Progress progress("", false);
  // What `afckf eval` and `afckf broad` do per run: run_filter, then compute_metrics.
  const cli::broad::Results results{
      {"flight"}, names, cli::broad::run_filters(trials, registry, names, params, InitMode::kTruth, 1, progress)};
  REQUIRE(results.rows.size() == 3);
  CHECK_FALSE(results.rows[0].metrics.failed());
  CHECK(results.rows[1].metrics.failed_samples == n);
  CHECK(results.rows[2].metrics.failed_samples == n - n / 2);
  const std::string all = std::to_string(n), half = std::to_string(n - n / 2);

  const std::string md = cli::format_eval_markdown(results.rows);
  INFO(md);
  CHECK(contains(md, "| flight | all_nan | " + all + " | failed (" + all + " of " + all +
                         " estimates non-finite or not unit) | – | – | – | – | – |\n"));
  CHECK(contains(md, "| flight | half_nan | " + all + " | failed (" + half + " of " + all));
  const std::string csv = cli::format_eval_csv(results.rows);
  INFO(csv);
  CHECK(contains(csv, "trial,filter,status,samples,failed_samples,roll_rms_deg,"));
  CHECK(contains(csv, "\nflight,gyro,ok," + all + ",0,"));
  CHECK(contains(csv, "\nflight,all_nan,filter_failed," + all + "," + all + ",,,,,,,,,\n"));
  CHECK(contains(csv, "\nflight,half_nan,filter_failed," + all + "," + half + ",,,,,,,,,\n"));
  const auto json = nlohmann::json::parse(cli::format_eval_json(results.rows, cli::RunMetadata{"eval"})).at("results");
  CHECK(json[0].at("status") == "ok");
  CHECK(json[0].at("failed_samples") == 0);
  CHECK(json[0].at("total_rmse_deg").is_number_float());
  for (int r : {1, 2}) {
    CHECK(json[r].at("status") == "filter_failed");
    CHECK(json[r].at("samples") == n);
    CHECK(json[r].at("total_rmse_deg").is_null());
    CHECK(json[r].at("yaw_rms_deg").is_null());
  }
  CHECK(json[2].at("failed_samples") == n - n / 2);

  // The long table: a failed run's rows have no value, and a mean over it neither.
  const std::string long_csv = cli::format_eval_long(results.rows);
  INFO(long_csv);
  CHECK(contains(long_csv, "\nflight,all_nan,,1,total_rmse_deg,,deg,filter_failed\n"));
  CHECK(contains(long_csv, "\nflight,gyro,,1,total_rmse_deg," + format_exact(results.metric(0, 0, 0)) + ",deg,ok\n"));
  CHECK_FALSE(contains(long_csv, "all_trials"));  // one trial: no mean (as in Markdown)
  std::vector<cli::EvalRow> twice = {results.rows[0], results.rows[1], results.rows[0], results.rows[1]};
  twice[2].trial = twice[3].trial = "again";
  const std::string long_twice = cli::format_eval_long(twice);
  CHECK(contains(long_twice, "\n,all_nan,all_trials,2,yaw_rms_deg,,deg,filter_failed\n"));
  // A run without ground truth (no_truth) has no values and counts in no mean.
  cli::EvalRow blind = twice[0];
  blind.trial = "blind";
  blind.scored = false;
  twice.push_back(blind);
  const std::string long_blind = cli::format_eval_long(twice);
  CHECK(contains(long_blind, "\nblind,gyro,,1,total_rmse_deg,,deg,no_truth\n"));
  CHECK(contains(long_blind,
                 "\n,gyro,all_trials,2,total_rmse_deg," + format_exact(results.metric(0, 0, 0)) + ",deg,ok\n"));
  // The mean of two equal runs is the run's value, exactly.
  CHECK(contains(long_twice,
                 "\n,gyro,all_trials,2,total_rmse_deg," + format_exact(results.metric(0, 0, 0)) + ",deg,ok\n"));

  // broad's tables: the failed cells and every mean over them say "failed", in each format.
  const cli::NumberTable per_trial = cli::broad::per_trial_table(results, 0);
  const std::string per_trial_md = cli::number_table_markdown(per_trial, 2);
  INFO(per_trial_md);
  CHECK(contains(per_trial_md, "| mean | " + cli::fixed(results.metric(0, 0, 0), 2) + " | failed | failed |"));
  CHECK(contains(cli::number_table_csv(per_trial),
                 "flight," + format_exact(results.metric(0, 0, 0)) + ",failed,failed\n"));
  CHECK(contains(cli::number_table_latex(per_trial, 2), " & failed & failed \\\\"));
  CHECK(contains(cli::number_table_markdown(cli::broad::mean_table(results), 2),
                 "| all_nan | failed | failed | failed |"));

  // A Markdown mean over trials of eval says how many runs failed rather than a number.
  std::vector<cli::EvalRow> two = {results.rows[0], results.rows[1], results.rows[0], results.rows[0]};
  two[1].trial = two[3].trial = "again";
  two[3].filter = two[1].filter;
  const std::string means = cli::format_eval_markdown(two);
  INFO(means);
  CHECK(contains(means, "| mean | all_nan | 2 | failed (1 of 2 trials) | – | – | – | – | – |\n"));
}

TEST_CASE("failed runs: afckf eval marks a NaN-emitting filter's row and exits 0", "[experiments][cli][nonfinite]") {
  // The whole command, with a registry that holds a filter of the test's own.
  const auto dir = test::scratch_dir("eval_failed");
  SyntheticOptions o;
  o.name = "flight";
  o.duration_s = 2.0;
  o.rate_hz = 100.0;
  o.body_rate_rad_s = [](double t) { return Vec3(0.3, 0.2 * t, 0.4); };
  const Trial trial = make_synthetic_trial(o);
  const std::string data = (dir / "flight.csv").string();
  write_csv_trial(trial, data);
  Registry registry;
  register_builtin_filters(registry);
  registry.add(test::failing_filter_info("half_nan", 100.0, trial.size() / 2));
  const std::string n = std::to_string(trial.size()), failed = std::to_string(trial.size() - trial.size() / 2);
  auto eval = [&](const std::string& format) {
    const std::string out = (dir / ("out." + format)).string();
    std::vector<std::string> args = {
        "eval", "--data", data, "--filter", "madgwick,half_nan", "--format", format, "--out", out, "--threads", "1"};
    std::vector<char*> argv;
    for (auto& a : args) argv.push_back(a.data());
    CHECK(cli::cmd_eval(static_cast<int>(argv.size()), argv.data(), registry) == 0);
    return test::file_text(out);
  };
  const std::string md = eval("md");
  INFO(md);
  CHECK(contains(md, "| flight | half_nan | " + n + " | failed (" + failed + " of " + n +
                         " estimates non-finite or not unit) | – | – | – | – | – |\n"));
  const std::string csv = eval("csv");
  INFO(csv);
  CHECK(contains(csv, "\nflight,madgwick,ok," + n + ",0,"));
  CHECK(contains(csv, "\nflight,half_nan,filter_failed," + n + "," + failed + ",,,,,,,,,\n"));
  const auto json = nlohmann::json::parse(eval("json")).at("results");
  REQUIRE(json.size() == 2);
  CHECK(json[1].at("status") == "filter_failed");
  CHECK(json[1].at("failed_samples") == trial.size() - trial.size() / 2);
  CHECK(json[1].at("inclination_rmse_deg").is_null());
  CHECK(json[0].at("inclination_rmse_deg").get<double>() > 0.0);
  fs::remove_all(dir);
}

TEST_CASE("failed runs: paper and ablate tables keep a failed run in their means", "[experiments][paper][nonfinite]") {
  constexpr double nan = std::numeric_limits<double>::quiet_NaN();
  ErrorMetrics ok, failed;
  ok.samples = failed.samples = 10;
  ok.euler_rms_deg = {1, 2, 3};
  ok.total_rmse_deg = ok.heading_rmse_deg = ok.inclination_rmse_deg = 4;
  failed.failed_samples = 3;
  failed.euler_rms_deg = failed.euler_var_deg2 = {nan, nan, nan};
  failed.total_rmse_deg = failed.heading_rmse_deg = failed.inclination_rmse_deg = nan;
  // Paper: one seed of two failed. std::min/max_element would drop or keep its NaN by order.
  const auto& spec = cli::paper::scenarios().front();
  for (const bool failed_first : {true, false}) {
    const std::vector<cli::paper::Run> runs = {{1, {failed_first ? failed : ok, ok}},
                                               {2, {failed_first ? ok : failed, ok}}};
    const auto tables = cli::paper::axis_tables(spec, {"f", "g"}, runs);
    const cli::Spread& s = tables[0].rows[0][0];
    CHECK(s.failed == 1);
    CHECK(std::isnan(s.mean));
    CHECK(std::isnan(s.min));
    CHECK(std::isnan(s.max));
    CHECK(tables[0].rows[0][1].mean == 3.0);
    const std::string md = cli::table_markdown(tables[0], 2);
    INFO(md);
    CHECK(contains(md, "| Yaw (ψ°) | failed (1 of 2 seeds) | 3.00 [3.00–3.00] |"));
    CHECK(contains(cli::table_csv(tables[0]), "\nyaw,failed,failed,failed,3,3,3\n"));
    CHECK(contains(cli::table_latex(tables[0], 2), "Yaw ($\\psi^\\circ$) & failed & 3.00 \\\\"));
    const auto json = nlohmann::json::parse(cli::json_text(cli::paper::scenario_json({"f", "g"}, runs, tables)));
    CHECK(json.at("tables").at("I").at("f").at("yaw").at("mean").is_null());
    CHECK(json.at("tables").at("I").at("f").at("yaw").at("failed_seeds") == 1);
    CHECK(json.at("tables").at("I").at("g").at("yaw").at("failed_seeds") == 0);
    CHECK(json.at("runs").at(failed_first ? 0 : 1).at("filters").at("f").at("status") == "filter_failed");
  }
  // Ablate: a variant with one failed trial has a failed group mean; its trial row says so.
  const std::vector<Ablation> variants = {{"defaults", "d", {}, false}, {"off", "o", {}, false}};
  std::vector<cli::ablate::TrialGroup> groups(1);
  groups[0].name = "broad";
  groups[0].broad_metrics = true;
  groups[0].trials.resize(2);
  groups[0].trials[0].name = "t1";
  groups[0].trials[1].name = "t2";
  const auto jobs = cli::ablate::jobs_of(2, groups);
  const auto summary = cli::ablate::summarize("f", variants, groups, jobs, {ok, ok, ok, failed});
  const std::string table = cli::number_table_markdown(summary.table, 2);
  INFO(table);
  CHECK(contains(table, "| defaults | 4.00 | 4.00 | 4.00 |"));
  CHECK(contains(table, "| off | failed | failed | failed |"));
  // Every metric of metric_fields() in its order: RMS 1, 2, 3, variances 0, BROAD's 4, 4, 4.
  CHECK(contains(summary.trials_csv, "variant,group,trial,status,roll_rms_deg,pitch_rms_deg,"));
  CHECK(contains(summary.trials_csv, "\noff,broad,t2,filter_failed,,,,,,,,,\n"));
  CHECK(contains(summary.trials_csv, "\noff,broad,t1,ok,1,2,3,0,0,0,4,4,4\n"));
}

TEST_CASE("trial specs: at most 10000 seeds in one spec, however they are listed", "[experiments]") {
  CHECK(cli::parse_sim_spec("sim:healthy:0-9999").size() == 10000);
  CHECK(cli::parse_sim_spec("sim:healthy:0-4999,5000-9999").size() == 10000);
  CHECK_THROWS_WITH(cli::parse_sim_spec("sim:healthy:0-9999,10000"), Catch::Contains("over 10000 seeds in all"));
  // A list of ranges each under the range limit once made 10⁷ specs (1.2 GB) from a 14 kB
  // argument (found by reading the parser beside its fuzz target, tests/fuzz/fuzz_trial_spec).
  std::string many = "sim:healthy:0-9999";
  for (int i = 0; i < 1999; ++i) many += ",0-9999";
  CHECK_THROWS_AS(cli::parse_sim_spec(many), Error);
  CHECK_THROWS_WITH(cli::parse_sim_spec(many), Catch::Contains("over 10000 seeds in all"));
}

TEST_CASE("trial specs: the simulated samples of a command are bounded, counted before simulating", "[experiments]") {
  // The simulator's IMU runs at 512 Hz (sim/README.md), so a flight of D s has 512·D samples.
  CHECK(cli::simulated_samples({"sim:damaged-rotor:1-40:3600"}) == 40ull * 3600 * 512);
  CHECK(cli::simulated_samples({"sim:healthy:1-97:200", "trial.csv"}) == 97ull * 200 * 512);
  CHECK(cli::simulated_samples({"trial.csv"}) == 0);
  // 40 hour-long flights once grew to 6 GB at 62 MB/s with no output: refused at once now,
  // naming the spec and the bound. Simulating even one of them takes far longer than 10 s.
  const auto start = std::chrono::steady_clock::now();
  CHECK_THROWS_WITH(cli::load_trial_specs({"sim:damaged-rotor:1-40:3600"}, 1),
                    Catch::Contains("sim:damaged-rotor:1-40:3600") && Catch::Contains("73728000 simulated samples") &&
                        Catch::Contains("at most 10000000"));
  CHECK(std::chrono::steady_clock::now() - start < std::chrono::seconds(10));
  // Just under the bound passes the check; two specs each under it are counted together.
  CHECK_NOTHROW(cli::check_simulated_samples({"sim:healthy:1-97:200"}));  // 9 932 800
  CHECK_THROWS_WITH(cli::check_simulated_samples({"sim:healthy:1-60:200", "sim:healthy:61-100:200"}),
                    Catch::Contains("10240000 simulated samples"));
  // A bad duration is still named as before, not miscounted.
  CHECK_THROWS_WITH(cli::simulated_samples({"sim:healthy:1:4000"}), Catch::Contains("sim:healthy:1:4000"));
}

TEST_CASE("broad: the README states the parameters the filters ran with, not 'default parameters' after --set",
          "[experiments][broad]") {
  const Registry& registry = builtin_registry();
  const auto dir = test::scratch_dir("broad_params");
  const fs::path ini = dir / "madgwick.ini";
  write_file_atomic(ini.string(), "zeta = 0.01\n");
  cli::broad::Settings s;
  s.dir = "trials";
  const std::vector<std::string> names = {"madgwick", "gyro"};
  // At the defaults the header says so, as before.
  const auto defaults = cli::load_parameters(registry, names, {}, "", {});
  CHECK(contains(cli::broad::index_header(s, names, defaults, 2), "; default parameters."));
  // A --params file and a --set: each changed parameter with its value and where it came from.
  s.filter_options.params = {"madgwick=" + ini.string()};
  s.filter_options.sets = {"madgwick.beta=0.05"};
  const auto changed = cli::load_parameters(registry, names, s.filter_options.params, "", s.filter_options.sets);
  const std::string header = cli::broad::index_header(s, names, changed, 2);
  INFO(header);
  CHECK_FALSE(contains(header, "default parameters"));
  CHECK(contains(header,
                 "; parameters: madgwick: defaults but beta = 0.05 (command line --set madgwick.beta=0.05), "
                 "zeta = 0.01 (file " +
                     ini.string() + ":1)."));
  CHECK_FALSE(contains(header, "gyro:"));  // a filter at its defaults is not listed as changed
  // --params-dir without a file for the filters changes nothing: the header does not claim it did.
  s.filter_options = {};
  s.filter_options.params_dir = (dir / "empty").string();
  fs::create_directories(dir / "empty");
  const auto none = cli::load_parameters(registry, names, {}, s.filter_options.params_dir, {});
  CHECK(contains(cli::broad::index_header(s, names, none, 2), "; default parameters."));
  fs::remove_all(dir);
}

TEST_CASE("paper: the README states the parameters the filters ran with, not 'defaults' after --set",
          "[experiments][paper]") {
  // It once said "parameters: defaults" unless --params-dir was given, whatever --set and
  // --params changed (the numbers then were not those of the defaults).
  const Registry& registry = builtin_registry();
  const std::vector<std::string> names = {"madgwick", "gyro"};
  cli::paper::Settings s;
  s.seeds = 2;
  std::ostringstream log;
  const auto defaults = cli::paper::seed_setup(s, registry, names, log);
  CHECK(contains(cli::paper::index_header(s, names, {}, defaults), "; parameters: defaults\n"));
  s.filter_options.sets = {"madgwick.beta=0.05"};
  const auto changed = cli::paper::seed_setup(s, registry, names, log);
  const std::string header = cli::paper::index_header(s, names, {}, changed);
  INFO(header);
  CHECK(contains(header, "; parameters: madgwick: defaults but beta = 0.05 (command line --set madgwick.beta=0.05)\n"));
  CHECK_FALSE(contains(header, "parameters: defaults"));
}

TEST_CASE("ablate: ablation_classes.json starts with the metadata, each variant's full parameter set in it",
          "[experiments][ablate][metadata]") {
  const std::string trial = test::broad_trial("02_undisturbed_slow_rotation_B");
  if (!test::require_broad_data({"02_undisturbed_slow_rotation_B"})) return;
  const auto dir = test::scratch_dir("ablate_metadata");
  fs::create_directories(dir / "broad");
  fs::create_symlink(trial, dir / "broad" / "02_undisturbed_slow_rotation_B.hdf5");
  const Run r = run_afckf("ablate --broad " + (dir / "broad").string() + " --seeds 0 --threads 2 --out " +
                          (dir / "out").string());
  INFO(r.out);
  REQUIRE(r.code == 0);
  const auto json = nlohmann::json::parse(read_file((dir / "out" / "ablation_classes.json").string()));
  CHECK(json.at("schema_version") == 1);
  const auto& meta = json.at("metadata");
  CHECK(meta.at("command") == "ablate");
  CHECK(meta.at("settings").at("filter") == "afckf");  // defaulted
  CHECK(meta.at("settings").at("seeds") == 0);
  // One set per variant: the registered defaults, and each ablation's values over them.
  const FilterInfo& info = builtin_registry().get("afckf");
  const auto variants = cli::ablate::variants_of(info);
  REQUIRE(meta.at("parameters").size() == variants.size());
  const ParamSet defaults = info.defaults();
  for (const Ablation& v : variants) {
    INFO(v.label);
    const auto& set = meta.at("parameters").at(v.label);
    CHECK(set.size() == defaults.schema().size());
    if (v.values.empty())  // "defaults": the registry's values
      for (const ParamSpec& spec : defaults.schema())
        if (spec.kind == ParamKind::kReal) CHECK(set.at(spec.name) == defaults.get(spec.name));
    for (const auto& [name, value] : v.values) {
      const ParamSpec* spec = nullptr;
      for (const ParamSpec& s : defaults.schema())
        if (s.name == name) spec = &s;
      REQUIRE(spec != nullptr);
      if (spec->kind == ParamKind::kReal) CHECK(set.at(name) == value);
      if (spec->kind == ParamKind::kBoolean) CHECK(set.at(name) == (value != 0.0));
    }
  }
  // The CSV names its columns GROUP_METRIC (metric_fields).
  CHECK(read_file((dir / "out" / "ablation.csv").string())
            .rfind("variant,broad_total_rmse_deg,broad_heading_rmse_deg,broad_inclination_rmse_deg\n", 0) == 0);
  fs::remove_all(dir);
}
