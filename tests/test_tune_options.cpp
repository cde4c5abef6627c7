// `afckf tune`'s filter options, the ones `afckf eval` takes (--params, --params-dir, --set,
// --calibration): the start point they give and which parameters they hold.
#include <catch2/catch.hpp>

#include <filesystem>
#include <utility>
#include <fstream>
#include <sstream>

#include "afckf/core/error.hpp"
#include "afckf/core/text.hpp"
#include "afckf/filters/builtin.hpp"
#include "afckf/tuning/search_space.hpp"
#include "test_support.hpp"

using namespace afckf;
namespace fs = std::filesystem;

namespace {

using Run = test::CliRun;
Run cli(const std::string& args) { return test::run_cli(args); }

/// The cells of line `row` (0: the header) of a CSV text.
std::vector<std::string> csv_row(const std::string& text, std::size_t row) {
  std::istringstream lines(text);
  std::string line;
  for (std::size_t i = 0; i <= row; ++i) REQUIRE(std::getline(lines, line));
  std::vector<std::string> cells;
  std::stringstream ss(line);
  for (std::string cell; std::getline(ss, cell, ',');) cells.push_back(cell);
  return cells;
}

/// The objective of evaluation 0 (the start point) of a NAME.trace.csv.
double start_objective(const fs::path& trace) {
  const auto header = csv_row(test::file_text(trace), 0);
  const auto first = csv_row(test::file_text(trace), 1);
  REQUIRE(header.at(1) == "objective");
  REQUIRE(first.at(0) == "0");
  return std::stod(first.at(1));
}

/// The paper metric with weights 1,1,1 (the tuner's default objective) from a one-row
/// `afckf eval --format csv`: RMS roll + RMS pitch + RMS yaw, the independent reference.
double eval_paper_objective(const Run& eval) {
  INFO(eval.out);
  REQUIRE(eval.code == 0);
  // eval prints its table on stdout after anything on stderr: the header is the line that
  // starts with "trial,".
  const auto at = eval.out.find("trial,filter,");
  REQUIRE(at != std::string::npos);
  const std::string table = eval.out.substr(at);
  const auto header = csv_row(table, 0);
  const auto row = csv_row(table, 1);
  double sum = 0.0;
  for (const char* column : {"roll_rms_deg", "pitch_rms_deg", "yaw_rms_deg"}) {
    const auto it = std::find(header.begin(), header.end(), column);
    REQUIRE(it != header.end());
    sum += std::stod(row.at(static_cast<std::size_t>(it - header.begin())));
  }
  return sum;
}

/// The parameter values of a NAME.ini that tune wrote.
ParamSet read_ini(const std::string& filter, const fs::path& ini) {
  ParamSet values = builtin_registry().get(filter).defaults();
  values.apply_ini(test::file_text(ini), ini.string());
  return values;
}

}  // namespace

TEST_CASE("tuning: a search space holds the parameters named in held at base's value", "[tuning]") {
  ParamSet base = builtin_registry().get("madgwick").defaults();
  base.set("beta", 0.05, ParamOrigin{ParamSource::kCommandLine, "--set madgwick.beta=0.05"});
  const tuning::SearchSpace all(base, {}, {}, {});
  const tuning::SearchSpace held(base, {}, {}, {}, {"beta"});
  // Held: one dimension fewer, and the value is base's.
  REQUIRE(held.size() + 1 == all.size());
  for (const auto& d : held.dimensions()) CHECK(d.name != "beta");
  CHECK(held.base().get("beta") == 0.05);
  CHECK(held.params_at(std::vector<double>(held.size(), 0.5)).get("beta") == 0.05);
  CHECK_THROWS_WITH(tuning::SearchSpace(base, {"beta"}, {}, {}, {"beta"}),
                    Catch::Contains("'beta' is both in --set") && Catch::Contains("--free"));
  CHECK_THROWS_WITH(tuning::SearchSpace(base, {}, {"beta=0.1"}, {}, {"beta"}),
                    Catch::Contains("'beta' is given by both --set and --fix"));
  CHECK_THROWS_WITH(tuning::SearchSpace(base, {}, {}, {}, {"gamma"}),
                    Catch::Contains("--set: unknown parameter 'gamma'"));
}

TEST_CASE("tuning: tune --set holds a parameter at its value, as --fix does, and --params only starts it",
          "[tuning][cli]") {
  const auto dir = test::scratch_dir("tune_options_set");
  const std::string common = "tune --filter madgwick --train sim:healthy:1:8 --max-evals 12 --threads 1 ";

  SECTION("--set madgwick.beta=0.05 is held: the written set has it, and it is not searched") {
    const Run set = cli(common + "--set madgwick.beta=0.05 --out " + (dir / "set").string());
    INFO(set.out);
    REQUIRE(set.code == 0);
    const ParamSet tuned = read_ini("madgwick", dir / "set" / "madgwick.ini");
    CHECK(tuned.get("beta") == 0.05);
    const std::string report = test::file_text(dir / "set" / "madgwick.report.md");
    CHECK_THAT(report, Catch::Contains("| beta | no | 0.05 | 0.05 | fixed |"));
    CHECK_THAT(report, Catch::Contains("| zeta | yes |"));  // the others are still searched
    CHECK_THAT(report, Catch::Contains("beta = 0.05 (command line --set madgwick.beta=0.05)"));
    // The start point is the value eval runs with the same --set (an independent run).
    CHECK(start_objective(dir / "set" / "madgwick.trace.csv") ==
          Approx(eval_paper_objective(cli("eval --data sim:healthy:1:8 --filter madgwick --set madgwick.beta=0.05 "
                                          "--format csv --threads 1")))
              .epsilon(1e-12));

    // --fix beta=0.05 is the same run: the same tuned values and the same objective sequence.
    const Run fix = cli(common + "--fix beta=0.05 --out " + (dir / "fix").string());
    REQUIRE(fix.code == 0);
    CHECK(read_ini("madgwick", dir / "fix" / "madgwick.ini").values() == tuned.values());
    std::vector<std::string> a, b;
    for (std::size_t row = 1; row <= 12; ++row) {
      a.push_back(csv_row(test::file_text(dir / "set" / "madgwick.trace.csv"), row).at(1));
      b.push_back(csv_row(test::file_text(dir / "fix" / "madgwick.trace.csv"), row).at(1));
    }
    CHECK(a == b);
  }

  SECTION("--params madgwick=FILE.ini sets the start point; the parameter stays free") {
    const fs::path file = dir / "start.ini";
    std::ofstream(file) << "# a start point\nbeta = 0.3\n";
    const Run params = cli(common + "--params madgwick=" + file.string() + " --out " + (dir / "params").string());
    INFO(params.out);
    REQUIRE(params.code == 0);
    const std::string report = test::file_text(dir / "params" / "madgwick.report.md");
    CHECK_THAT(report, Catch::Contains("| beta | yes | 0.3 |"));
    CHECK_THAT(report, Catch::Contains("beta = 0.3 (file " + file.string() + ":2)"));
    const double start = start_objective(dir / "params" / "madgwick.trace.csv");
    CHECK(start == Approx(eval_paper_objective(cli("eval --data sim:healthy:1:8 --filter madgwick --params madgwick=" +
                                                   file.string() + " --format csv --threads 1")))
                       .epsilon(1e-12));
    // Not the defaults' value: the file was read (beta 0.3 against the default 0.1 moves the
    // error by far more than rounding).
    const double defaults =
        eval_paper_objective(cli("eval --data sim:healthy:1:8 --filter madgwick --format csv --threads 1"));
    CHECK(std::abs(start - defaults) > 1e-3);
    // --params-dir reads the same file as NAME.ini.
    fs::create_directories(dir / "pdir");
    fs::copy_file(file, dir / "pdir" / "madgwick.ini");
    const Run pdir = cli(common + "--params-dir " + (dir / "pdir").string() + " --out " + (dir / "pdir_out").string());
    REQUIRE(pdir.code == 0);
    CHECK(start_objective(dir / "pdir_out" / "madgwick.trace.csv") == start);
  }

  SECTION("bad filter options are errors naming what is wrong") {
    const std::string out = " --out " + (dir / "bad").string();
    const std::pair<const char*, const char*> cases[] = {
        {"--set foo.beta=1", "filter 'foo'"},
        {"--set madgwick.gamma=1", "gamma"},
        {"--set madgwick.beta=0.05 --fix beta=0.1", "both --set and --fix"},
        {"--set madgwick.beta=0.05 --free beta", "both in --set"},
    };
    for (const auto& [options, message] : cases) {
      INFO(options);
      const Run r = cli(common + options + out);
      CHECK(r.code == 2);  // a usage error: the options conflict or name nothing that exists
      CHECK_THAT(r.out, Catch::Contains(message));
    }
    const Run missing = cli(common + "--params madgwick=" + (dir / "none.ini").string() + out);
    CHECK(missing.code == 1);
    CHECK_THAT(missing.out, Catch::Contains("none.ini"));
    CHECK_FALSE(fs::exists(dir / "bad"));
  }
  fs::remove_all(dir);
}

TEST_CASE("tuning: tune --calibration corrects the trials before tuning, as eval does", "[tuning][cli][calibration]") {
  const auto dir = test::scratch_dir("tune_options_calibration");
  // Seed 1's uncalibrated sensors (gyro offsets near 0.3 rad/s, a lever arm of 1 cm) and
  // their true constants, as `afckf simulate` writes them.
  const Run sim =
      cli("simulate --seed 1 --duration 8 --set sensor_preset=uncalibrated --out " + (dir / "flight1.csv").string());
  INFO(sim.out);
  REQUIRE(sim.code == 0);
  const std::string trial = (dir / "flight1.csv").string(), truth = (dir / "flight1.truth.ini").string();
  REQUIRE(fs::exists(truth));
  const std::string common = "tune --filter afckf --train " + trial + " --max-evals 4 --threads 1 ";

  const Run raw = cli(common + "--out " + (dir / "raw").string());
  INFO(raw.out);
  REQUIRE(raw.code == 0);
  const Run corrected = cli(common + "--calibration " + truth + " --out " + (dir / "corrected").string());
  INFO(corrected.out);
  REQUIRE(corrected.code == 0);
  CHECK_THAT(corrected.out, Catch::Contains("afckf.omega_1_m = -0.01 from the calibration"));

  // Each start objective is eval's on the same trial with the same options (an independent
  // run through run_filter and compute_metrics).
  const double raw_start = start_objective(dir / "raw" / "afckf.trace.csv");
  const double corrected_start = start_objective(dir / "corrected" / "afckf.trace.csv");
  const std::string eval = "eval --data " + trial + " --filter afckf --format csv --threads 1";
  CHECK(raw_start == Approx(eval_paper_objective(cli(eval))).epsilon(1e-12));
  CHECK(corrected_start == Approx(eval_paper_objective(cli(eval + " --calibration " + truth))).epsilon(1e-12));
  // The calibration matters here: uncorrected gyro offsets of ~17 deg/s leave roll, pitch and
  // yaw errors of tens of degrees (193 at the time of writing); corrected, a few degrees (2.2).
  CHECK(raw_start > 10.0 * corrected_start);

  // The truth file's omega1_m, omega2_m (minus the lever arm x, y) are the AFCKF's start
  // values, and it keeps them (not tunable, so not searched).
  const ParamSet tuned = read_ini("afckf", dir / "corrected" / "afckf.ini");
  CHECK(tuned.get("omega_1_m") == -0.01);
  CHECK(tuned.get("omega_2_m") == 0.006);
  // --set wins over the calibration, as in eval.
  const Run given =
      cli(common + "--calibration " + truth + " --set afckf.omega_1_m=0 --out " + (dir / "given").string());
  INFO(given.out);
  REQUIRE(given.code == 0);
  CHECK(read_ini("afckf", dir / "given" / "afckf.ini").get("omega_1_m") == 0.0);
  CHECK(read_ini("afckf", dir / "given" / "afckf.ini").get("omega_2_m") == 0.006);
  fs::remove_all(dir);
}
