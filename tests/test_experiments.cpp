// `afckf paper` and `afckf broad` end to end through the built binary.
#include <catch2/catch.hpp>
#include <cstdio>
#include <filesystem>
#include <sstream>
#include <string>
#include <vector>

#include "afckf/core/io.hpp"
#include "test_support.hpp"

using namespace afckf;
namespace fs = std::filesystem;

namespace {
using Run = test::CliRun;
Run cli(const std::string& args) { return test::run_cli(args); }
bool contains(const std::string& text, const std::string& what) { return text.find(what) != std::string::npos; }
}  // namespace

TEST_CASE("paper: one short seed writes every table, figure and the index", "[experiments][paper]") {
  const auto dir = test::scratch_dir("paper");
  const Run r = cli("paper --seeds 1 --duration 5 --timing-min-time 0.01 --timing-repetitions 1 --out " + dir.string());
  INFO(r.out);
  REQUIRE(r.code == 0);
  for (const std::string id : {"I", "II", "III", "IV", "V"})
    for (const std::string ext : {".md", ".csv", ".tex"}) CHECK(fs::exists(dir / ("table_" + id + ext)));
  for (const std::string fig : {"fig2_damaged-rotor_yaw_error", "fig3_damaged-rotor_pitch_error", "fig4_damaged-rotor_roll_error",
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
  const std::string json = read_file((dir / "results.json").string());
  CHECK(contains(json, "\"damaged-rotor\""));
  CHECK(contains(json, "\"healthy\""));
  CHECK(contains(json, "\"table_V\""));
  CHECK_FALSE(contains(json, "null"));  // every number finite
  fs::remove_all(dir);
}

TEST_CASE("paper: bad options are clear errors", "[experiments][paper]") {
  CHECK(cli("paper --seeds 0 --out /tmp/x").code != 0);
  const Run r = cli("paper --seeds 1 --duration 1 --sim nosuchkey=1 --out /tmp/afckf_never_written");
  CHECK(r.code != 0);
  CHECK(contains(r.out, "nosuchkey"));
}

TEST_CASE("broad: two BROAD trials give per-trial and per-group tables and a chart", "[experiments][broad]") {
  const auto data = test::shared_data_dir();
  if (!test::require_broad_data()) return;
  const auto dir = test::scratch_dir("broad");
  const Run r = cli("broad --dir " + data.string() +
                    " --trials 02_undisturbed_slow_rotation_B,24_disturbed_tapping_A --filter gyro,accmag --out " + dir.string());
  INFO(r.out);
  REQUIRE(r.code == 0);
  for (const std::string base : {"per_trial_total", "per_trial_heading", "per_trial_inclination", "groups_total"})
    for (const std::string ext : {".md", ".csv", ".tex"}) CHECK(fs::exists(dir / (base + ext)));
  CHECK(fs::exists(dir / "group_means_total.png"));
  const std::string groups = read_file((dir / "groups_total.md").string());
  CHECK(contains(groups, "undisturbed (1)"));
  CHECK(contains(groups, "tapping (1)"));
  CHECK(contains(groups, "all_trials (2)"));
  CHECK(cli("broad --dir " + data.string() + " --trials nosuch --out " + dir.string()).code != 0);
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
  REQUIRE(cli("simulate --seed 1 --duration 8 --set sensor_preset=uncalibrated --out " + (dir / "flight1.csv").string())
              .code == 0);
  REQUIRE(fs::exists(dir / "flight1.truth.ini"));
  const std::string common = "paper --seeds 1 --duration 8 --filter afckf --sim sensor_preset=uncalibrated "
                             "--timing-min-time 0.01 --timing-repetitions 1 --threads 1 --out ";
  const Run raw = cli(common + (dir / "raw").string());
  REQUIRE(raw.code == 0);
  const Run corrected = cli(common + (dir / "corrected").string() + " --calibration " +
                            (dir / "flight{seed}.truth.ini").string());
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
  const Run missing = cli("paper --seeds 2 --duration 8 --filter afckf --out " + (dir / "never").string() +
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
  write_file_atomic(cal, "# test calibration\ngyro_offset_x_rad_s = 0.0349\ngyro_offset_y_rad_s = 0\ngyro_offset_z_rad_s = 0\nomega1_m = 0.004\n");
  const Run plain = cli("broad --dir " + data.string() + trials + " --filter gyro,afckf --out " + (dir / "plain").string());
  REQUIRE(plain.code == 0);
  const Run with = cli("broad --dir " + data.string() + trials + " --filter gyro,afckf --calibration " + cal +
                       " --out " + (dir / "with").string());
  INFO(with.out);
  REQUIRE(with.code == 0);
  CHECK(contains(with.out, "applied to 2 trial(s)"));
  CHECK(contains(with.out, "afckf.omega_1_m = 0.004 from the calibration"));
  CHECK(contains(read_file((dir / "with" / "README.md").string()), "calibration " + cal));
  auto gyro_total = [&](const std::string& run, const std::string& trial) {
    const std::string text = read_file((dir / run / "per_trial_total.csv").string());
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
  const Run merged = cli("broad --dir " + data.string() + trials + " --filter gyro,afckf --calibration " + cal + " " +
                         later + " --out " + (dir / "merged").string());
  INFO(merged.out);
  CHECK(merged.code == 0);
  CHECK(contains(merged.out, "afckf.omega_1_m = 0.002 from the calibration"));
  CHECK(contains(merged.out, "later.ini: omega1/omega2 (over the files before it)"));
  CHECK(gyro_total("merged", "02_undisturbed_slow_rotation_B") == gyro_total("with", "02_undisturbed_slow_rotation_B"));
  // --set wins over the calibration file.
  const Run explicit_set = cli("broad --dir " + data.string() + trials + " --filter afckf --calibration " + cal +
                               " --set afckf.omega_1_m=0 --out " + (dir / "set").string());
  CHECK(explicit_set.code == 0);
  CHECK(contains(explicit_set.out, "afckf.omega_1_m given explicitly: kept 0"));
  // A malformed file: the error names file and line; no output folder.
  write_file_atomic(cal, "gyro_offset_x_rad_s = 0.1\nthis line is wrong\n");
  const Run bad = cli("broad --dir " + data.string() + trials + " --filter gyro --calibration " + cal + " --out " +
                      (dir / "bad").string());
  CHECK(bad.code != 0);
  CHECK(contains(bad.out, cal + ":2"));
  CHECK_FALSE(fs::exists(dir / "bad"));
  fs::remove_all(dir);
}
