// The afckf command line, end to end through the built binary.
#include <catch2/catch.hpp>
#include <cstdio>
#include <filesystem>

#include "afckf/core/io.hpp"
#include "afckf/core/synthetic.hpp"
#include "test_support.hpp"

using namespace afckf;

namespace {
using Run = test::CliRun;
Run cli(const std::string& args) { return test::run_cli(args); }
}  // namespace

TEST_CASE("cli: every subcommand has --help", "[cli]") {
  for (const std::string sub : {"filters", "eval"}) {
    INFO(sub);
    const Run r = cli(sub + " --help");
    CHECK(r.code == 0);
    CHECK(r.out.find("afckf " + sub) != std::string::npos);
  }
  CHECK(cli("").code == 2);
  CHECK(cli("frobnicate").code == 2);
}

TEST_CASE("cli: eval prints the documented JSON shape", "[cli]") {
  const auto dir = test::scratch_dir("cli_eval");
  SyntheticOptions o;
  o.duration_s = 3;
  o.body_rate_rad_s = [](double t) { return Vec3(0.2, 0.1 * t, 0.3); };
  const std::string path = (dir / "trial.csv").string();
  write_csv_trial(make_synthetic_trial(o), path);
  const Run r = cli("eval --data " + path + " --filter gyro,accmag --format json --threads 1");
  REQUIRE(r.code == 0);
  for (const std::string key : {"{\"results\":[{\"trial\":\"trial\",\"filter\":\"gyro\",\"samples\":", "\"euler_rms_deg\":{\"roll\":",
                                "\"euler_var_deg2\":{\"roll\":", "\"broad_rmse_deg\":{\"total\":", "\"heading\":",
                                "\"inclination\":", "\"filter\":\"accmag\""})
    CHECK(r.out.find(key) != std::string::npos);
  // Same result whatever the thread count.
  CHECK(cli("eval --data " + path + " " + path + " --filter gyro,accmag --format csv --threads 1").out ==
        cli("eval --data " + path + " " + path + " --filter gyro,accmag --format csv --threads 2").out);
  std::filesystem::remove_all(dir);
}

TEST_CASE("cli: errors name what is wrong", "[cli]") {
  const Run unknown = cli("eval --filter nosuch");
  CHECK(unknown.code != 0);
  CHECK(unknown.out.find("unknown filter 'nosuch'") != std::string::npos);
  const Run missing = cli("eval --data /nonexistent.csv --filter gyro");
  CHECK(missing.code != 0);
  CHECK(missing.out.find("/nonexistent.csv") != std::string::npos);
  const Run bad_set = cli("eval --filter gyro --set gyro.nope=1");
  CHECK(bad_set.code != 0);
  CHECK(bad_set.out.find("nope") != std::string::npos);
  const Run fmt = cli("eval --filter gyro --format xml");
  CHECK(fmt.code != 0);
}

TEST_CASE("cli: filters lists parameters and writes an INI template that eval reads back", "[cli]") {
  const Run r = cli("filters");
  CHECK(r.code == 0);
  CHECK(r.out.find("gyro_bias_x_rad_s") != std::string::npos);
  const auto dir = test::scratch_dir("cli_ini");
  const std::string ini = (dir / "gyro.ini").string();
  const Run t = cli("filters --ini gyro > " + ini);
  CHECK(t.code == 0);
  const Run e = cli("eval --filter gyro --params gyro=" + ini);
  CHECK(e.code == 0);
  std::filesystem::remove_all(dir);
}
