// The project's CSV reader and writer: round trip and every rejection.
#include <catch2/catch.hpp>
#include <filesystem>

#include "afckf/core/io.hpp"
#include "afckf/core/synthetic.hpp"
#include "test_support.hpp"

using namespace afckf;

namespace {
const std::string kHeader = "t,gyr_x,gyr_y,gyr_z,acc_x,acc_y,acc_z\n";

void expect_error(const std::string& text, const std::string& needle1, const std::string& needle2 = "") {
  INFO(text);
  try {
    (void)parse_csv_trial(text, "trial.csv");
    FAIL("no error raised");
  } catch (const InputError& e) {
    const std::string msg = e.what();
    INFO(msg);
    CHECK(msg.rfind("trial.csv", 0) == 0);
    CHECK(msg.find(needle1) != std::string::npos);
    if (!needle2.empty()) CHECK(msg.find(needle2) != std::string::npos);
  }
}
}  // namespace

TEST_CASE("CSV round trip reproduces a synthetic trial exactly", "[io][csv]") {
  SyntheticOptions o;
  o.duration_s = 2;
  o.mag_every = 3;
  o.gyro_noise_rad_s = 0.01;
  o.acc_noise_m_s2 = 0.1;
  o.mag_noise_uT = 0.5;
  o.body_rate_rad_s = [](double t) { return Vec3(0.3, -0.2 * t, 0.1); };
  Trial a = make_synthetic_trial(o);
  a.eval.assign(a.size(), 1);
  a.eval[3] = 0;
  a.metadata.emplace_back("scenario", "unit-test");
  const Trial b = parse_csv_trial(format_csv_trial(a), "mem.csv");
  REQUIRE(b.size() == a.size());
  for (std::size_t i = 0; i < a.size(); ++i) {
    CHECK(b.samples[i].t == a.samples[i].t);
    CHECK(b.samples[i].gyr == a.samples[i].gyr);
    CHECK(b.samples[i].acc == a.samples[i].acc);
    CHECK(b.samples[i].mag == a.samples[i].mag);
    CHECK(b.samples[i].mag_fresh == a.samples[i].mag_fresh);
    CHECK(b.truth[i].coeffs() == a.truth[i].coeffs());
  }
  CHECK(b.eval == a.eval);
  CHECK(b.sensor.imu_rate_hz == a.sensor.imu_rate_hz);
  CHECK(b.sensor.earth_field_enu == a.sensor.earth_field_enu);
  CHECK(b.sensor.field_norm == a.sensor.field_norm);
  CHECK(b.sensor.gyro_noise_rad_s == a.sensor.gyro_noise_rad_s);
  REQUIRE(b.metadata.size() == 1);
  CHECK(b.metadata[0].second == "unit-test");
}

TEST_CASE("CSV columns in any order, optional groups, 6D trial", "[io][csv]") {
  const Trial t = parse_csv_trial(
      "# imu_rate_hz = 100\n# a free "
      "comment\nacc_z,t,gyr_x,gyr_y,gyr_z,acc_x,acc_y\n9.8,0,0.1,0.2,0.3,0,0\n9.8,0.01,0,0,0,0,0\n",
      "six.csv");
  REQUIRE(t.size() == 2);
  CHECK_FALSE(t.sensor.has_mag);
  CHECK_FALSE(t.has_truth());
  CHECK(t.samples[0].gyr == Vec3(0.1, 0.2, 0.3));
  CHECK(t.samples[0].acc.z() == 9.8);
  CHECK(t.sensor.imu_rate_hz == 100);
  // mag without mag_fresh: every sample is fresh; the rate comes from the time steps.
  const Trial m = parse_csv_trial(
      kHeader.substr(0, kHeader.size() - 1) + ",mag_x,mag_y,mag_z\n0,0,0,0,0,0,9.8,1,2,3\n0.5,0,0,0,0,0,9.8,1,2,3\n",
      "m.csv");
  CHECK(m.sensor.has_mag);
  CHECK(m.samples[1].mag_fresh);
  CHECK(m.sensor.imu_rate_hz == 2.0);
  CHECK(m.sensor.field_norm == Approx(std::sqrt(14.0)));
}

TEST_CASE("CSV rejections name file, line and column", "[io][csv]") {
  expect_error("", "empty file");
  expect_error("# only = comments\n", "empty file");
  expect_error(kHeader, "no data rows");
  expect_error("t,gyr_x,gyr_y,gyr_z,acc_x,acc_y\n0,0,0,0,0,0\n", "missing required column 'acc_z'");
  expect_error("t,gyr_x,gyr_y,gyr_z,acc_x,acc_y,acc_z,temp\n", "trial.csv:1:8", "unknown column");
  expect_error("t,t,gyr_x,gyr_y,gyr_z,acc_x,acc_y,acc_z\n", "appears twice");
  expect_error(kHeader + "0,0,0,0,0,0,9.8\n0.1,0,0,0,0,9.8\n", "trial.csv:3:", "expected 7 columns, found 6");
  expect_error(kHeader + "0,0,0,0,0,0,9.8\n0,0,0,0,0,0,9.8\n", "trial.csv:3:1", "strictly increase");
  expect_error(kHeader + "0,0,0,0,0,0,9.8\n-1,0,0,0,0,0,9.8\n", "trial.csv:3:1", "strictly increase");
  expect_error(kHeader + "0,0,nan,0,0,0,9.8\n", "trial.csv:2:3", "'gyr_y'");
  expect_error(kHeader + "0,0,0,0,inf,0,9.8\n", "trial.csv:2:5", "not finite");
  expect_error(kHeader + "0,0,0,0,x,0,9.8\n", "trial.csv:2:5", "not a number");
  expect_error(kHeader + "0,0,0,0,,0,9.8\n", "trial.csv:2:5", "not a number");
  expect_error("t,gyr_x,gyr_y,gyr_z,acc_x,acc_y,acc_z,q_w,q_x,q_y,q_z\n0,0,0,0,0,0,9.8,0.9,0,0,0\n", "trial.csv:2:8",
               "norm");
  expect_error("t,gyr_x,gyr_y,gyr_z,acc_x,acc_y,acc_z,q_w,q_x\n", "incomplete column group");
  expect_error("t,gyr_x,gyr_y,gyr_z,acc_x,acc_y,acc_z,mag_x,mag_y,mag_z,mag_fresh\n0,0,0,0,0,0,9.8,1,1,1,2\n",
               "trial.csv:2:11", "0 or 1");
  expect_error("t,gyr_x,gyr_y,gyr_z,acc_x,acc_y,acc_z,eval\n0,0,0,0,0,0,9.8,0.5\n", "'eval'", "0 or 1");
  expect_error("# imu_rate_hz = fast\n" + kHeader, "trial.csv:1", "imu_rate_hz");
  expect_error(kHeader + "# late comment\n", "trial.csv:2", "before the header");
}

TEST_CASE("reading a missing file or unknown extension is a clear error", "[io][csv]") {
  CHECK_THROWS_WITH(read_trial("/nonexistent/x.csv"),
                    Catch::Contains("/nonexistent/x.csv") && Catch::Contains("cannot open"));
  CHECK_THROWS_WITH(read_trial("data.txt"), Catch::Contains("unknown file type"));
}

TEST_CASE("estimates CSV and atomic writes", "[io][csv]") {
  const auto dir = test::scratch_dir("estimates");
  const auto path = (dir / "sub" / "est.csv").string();
  write_estimates_csv({0.0, 0.5}, {Quat::Identity(), quat_from_euler(0, 0, kPi / 2)}, path);
  const std::string text = read_file(path);
  CHECK(text.rfind("t,q_w,q_x,q_y,q_z,roll_deg,pitch_deg,yaw_deg\n", 0) == 0);
  const auto last_comma = text.rfind(',');
  CHECK(std::stod(text.substr(last_comma + 1)) == Approx(90.0).epsilon(1e-12));
  CHECK_FALSE(std::filesystem::exists(path + ".tmp"));
  CHECK_THROWS_AS(write_estimates_csv({0.0}, {}, path), std::invalid_argument);
  std::filesystem::remove_all(dir);
}
