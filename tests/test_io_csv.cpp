// The project's CSV reader and writer: round trip and every rejection.
#include <catch2/catch.hpp>
#include <atomic>
#include <cmath>
#include <chrono>
#include <filesystem>
#include <thread>

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include "afckf/core/io.hpp"
#include "afckf/core/output.hpp"
#include "afckf/core/runner.hpp"
#include "afckf/filters/builtin.hpp"
#include "afckf/io/trial.hpp"
#include "afckf/core/synthetic.hpp"
#include "afckf/core/text.hpp"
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

TEST_CASE("CSV header keys are range-checked, given once, and a gap longer than a filter step is refused",
          "[io][csv]") {
  const std::string row = "0,0,0,0,0,0,9.8\n";
  expect_error("# gravity_m_s2 = 0\n" + kHeader + row, "trial.csv:1:", "'gravity_m_s2' = 0 must be > 0");
  expect_error("# gyro_noise_rad_s = -1\n" + kHeader + row, "trial.csv:1:", "must be >= 0");
  expect_error("# acc_noise_m_s2 = -0.1\n" + kHeader + row, "trial.csv:1:", "'acc_noise_m_s2'");
  expect_error("# field_norm = -49\n" + kHeader + row, "trial.csv:1:", "'field_norm'");
  expect_error("# imu_rate_hz = 0\n" + kHeader + row, "trial.csv:1:", "'imu_rate_hz'");
  expect_error("# mag_rate_hz = -100\n" + kHeader + row, "trial.csv:1:", "'mag_rate_hz'");
  expect_error("# imu_rate_hz = 100\n# imu_rate_hz = 200\n" + kHeader + row,
               "trial.csv:2:", "given twice (first on line 1)");
  expect_error("# scenario = a\n# scenario = b\n" + kHeader + row, "trial.csv:2:", "'scenario' given twice");
  // A negative earth-field component is a direction, not an error.
  CHECK(parse_csv_trial("# earth_field_u = -45\n" + kHeader + row, "trial.csv").sensor.earth_field_enu.z() == -45);
  // The longest step a filter integrates is allowed; a longer gap is not bridged silently.
  CHECK(parse_csv_trial(kHeader + row + "1,0,0,0,0,0,9.8\n", "trial.csv").size() == 2);
  expect_error(kHeader + row + "1000000,0,0,0,0,0,9.8\n", "trial.csv:3:1", "steps longer than 1 s");
  expect_error(kHeader + row + "1.5,0,0,0,0,0,9.8\n", "trial.csv:3:1", "split the recording");
}

TEST_CASE("CSV with a byte order mark, CRLF endings and no final newline reads as without", "[io][csv]") {
  const Trial plain =
      parse_csv_trial("# imu_rate_hz = 100\n" + kHeader + "0,0,0,0,0,0,9.8\n0.01,0,0,0,0,0,9.8\n", "a.csv");
  const Trial bom =
      parse_csv_trial("\xef\xbb\xbf# imu_rate_hz = 100\r\n" + std::string("t,gyr_x,gyr_y,gyr_z,acc_x,acc_y,acc_z\r\n") +
                          "0,0,0,0,0,0,9.8\r\n0.01,0,0,0,0,0,9.8",
                      "b.csv");
  CHECK(bom.size() == plain.size());
  CHECK(bom.sensor.imu_rate_hz == 100);
  CHECK(parse_csv_trial("\xef\xbb\xbf" + kHeader + "0,0,0,0,0,0,9.8\n", "c.csv").size() == 1);
}

TEST_CASE("CSV messages quote garbage as a short printable excerpt", "[io][csv]") {
  // A 50 MB header field is not echoed whole, and binary is escaped (a NUL no longer cuts
  // the message short, no escape sequence reaches the terminal).
  try {
    (void)parse_csv_trial("t,gyr_x,gyr_y,gyr_z,acc_x,acc_y,acc_z," + std::string(500'000, 'z') + "\n", "trial.csv");
    FAIL("no error raised");
  } catch (const InputError& e) {
    const std::string msg = e.what();
    CHECK(msg.size() < 400);
    CHECK(msg.find("trial.csv:1:8: column 'zzzz") != std::string::npos);
  }
  try {
    static constexpr char kBinary[] =
        "\x7f"
        "ELF\x02\x01\0\x1b[31m,x\n";
    (void)parse_csv_trial(std::string(kBinary, sizeof kBinary - 1), "trial.csv");
    FAIL("no error raised");
  } catch (const InputError& e) {
    const std::string msg = e.what();
    INFO(msg);
    CHECK(msg.find("\\x7fELF\\x02\\x01\\x00\\x1b[31m") != std::string::npos);
    CHECK(msg.find('\0') == std::string::npos);
    CHECK(msg.find('\x1b') == std::string::npos);
  }
  // A line longer than the reader holds is refused before it is held whole.
  expect_error(kHeader + std::string(2'000'000, '1') + "\n", "trial.csv:2:", "line longer than");
}

TEST_CASE("reading a directory, a huge line or garbage from a file fails naming the file", "[io][csv]") {
  const auto dir = test::scratch_dir("csv_files");
  CHECK_THROWS_WITH(read_trial(dir.string() + "/"), Catch::Contains("unknown file type"));
  std::filesystem::create_directories(dir / "looks_like.csv");
  CHECK_THROWS_WITH(read_trial((dir / "looks_like.csv").string()), Catch::Contains("is a directory"));
  CHECK_THROWS_WITH(read_file(dir.string()), Catch::Contains("is a directory"));
  // Streamed: a line spanning many read chunks is still found too long, with its number.
  const auto garbage = (dir / "garbage.csv").string();
  write_file_atomic(garbage, kHeader + "0,0,0,0,0,0,9.8\n" + std::string(3'000'000, '\xaa'));
  CHECK_THROWS_WITH(read_trial(garbage), Catch::StartsWith(garbage + ":3:") && Catch::Contains("line longer than"));
  // Lines across chunk boundaries read exactly as from memory.
  std::string text = kHeader;
  for (int i = 0; i < 5000; ++i) text += std::to_string(i) + "e-3,0.125,0,0,0,0,9.8\n";
  const auto many = (dir / "many.csv").string();
  write_file_atomic(many, text);
  const Trial from_file = read_trial(many);
  const Trial from_text = parse_csv_trial(text, many);
  REQUIRE(from_file.size() == 5000);
  for (std::size_t i = 0; i < from_file.size(); ++i) CHECK(from_file.samples[i].t == from_text.samples[i].t);
  CHECK_THROWS_WITH(read_file(many, 1000), Catch::Contains("larger than 1000 bytes"));
  std::filesystem::remove_all(dir);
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

namespace {
/// A 6D CSV of `rows` samples at `rate_hz` after `header_lines`.
std::string csv_at_rate(const std::string& header_lines, double rate_hz, int rows) {
  std::string text = header_lines + kHeader;
  for (int i = 0; i < rows; ++i) text += format_exact(i / rate_hz) + ",0,0,0,0,0,9.8\n";
  return text;
}
}  // namespace

TEST_CASE("CSV: a stated imu_rate_hz must agree with the time stamps within 5 %", "[io][csv][hostile]") {
  // 0.5 Hz stated over 512 Hz stamps was taken as is: every filter then ran with a 2 s step.
  expect_error(csv_at_rate("# imu_rate_hz = 0.5\n", 512.0, 20), "trial.csv:1: header key 'imu_rate_hz' = 0.5 Hz",
               "median step 0.001953125 s, 512 Hz");
  expect_error(csv_at_rate("# gyro_noise_rad_s = 0.01\n# imu_rate_hz = 256\n", 512.0, 20), "trial.csv:2:",
               "disagrees with the time stamps");
  // Two-sided, 5 % either way of the stamps' rate.
  CHECK(parse_csv_trial(csv_at_rate("# imu_rate_hz = 104.9\n", 100.0, 20), "trial.csv").sensor.imu_rate_hz == 104.9);
  CHECK(parse_csv_trial(csv_at_rate("# imu_rate_hz = 95.1\n", 100.0, 20), "trial.csv").sensor.imu_rate_hz == 95.1);
  expect_error(csv_at_rate("# imu_rate_hz = 105.1\n", 100.0, 20), "trial.csv:1:", "within 5 %");
  expect_error(csv_at_rate("# imu_rate_hz = 94.9\n", 100.0, 20), "trial.csv:1:", "within 5 %");
  // The median step: a dropped sample or a late one does not move it.
  std::string gappy = "# imu_rate_hz = 100\n" + kHeader;
  for (const double t : {0.0, 0.01, 0.02, 0.04, 0.05, 0.06, 0.075, 0.08, 0.09}) gappy += format_exact(t) + ",0,0,0,0,0,9.8\n";
  CHECK(parse_csv_trial(gappy, "trial.csv").sensor.imu_rate_hz == 100.0);
  // A single row has no step to compare with: the stated rate is all there is.
  CHECK(parse_csv_trial("# imu_rate_hz = 0.5\n" + kHeader + "0,0,0,0,0,0,9.8\n", "trial.csv").sensor.imu_rate_hz == 0.5);
}

TEST_CASE("CSV: CR-only line endings and numbers beyond double's range are named as such", "[io][csv][hostile]") {
  // Classic Mac OS line endings: one long line to an LF reader, which was called an empty
  // file (its first line a comment) or an unknown column "acc_z\r0".
  const std::string header = "t,gyr_x,gyr_y,gyr_z,acc_x,acc_y,acc_z\r";
  const std::string rows = "0,0,0,0,0,0,9.8\r0.01,0,0,0,0,0,9.8\r";
  expect_error("# imu_rate_hz = 100\r" + header + rows, "trial.csv:1: carriage return (CR) inside the line",
               "CR-only line endings");
  expect_error(header + rows, "trial.csv:1:", "CR-only line endings");
  // A CR-only file too long for one line says why it is one line.
  std::string big = header;
  while (big.size() <= (std::size_t{1} << 20)) big += rows;
  expect_error(big, "trial.csv:1: line longer than", "CR-only line endings are not read");
  // CRLF stays accepted (the CR before the LF is the line ending).
  CHECK(parse_csv_trial("t,gyr_x,gyr_y,gyr_z,acc_x,acc_y,acc_z\r\n0,0,0,0,0,0,9.8\r\n", "trial.csv").size() == 1);

  // 1e400 is a number, only not one a double holds: it was called "not a number".
  expect_error(kHeader + "0,0,0,0,1e400,0,9.8\n", "trial.csv:2:5: column 'acc_x': '1e400' is out of range");
  expect_error(kHeader + "0,-1e400,0,0,0,0,9.8\n", "trial.csv:2:2", "'-1e400' is out of range");
  expect_error("# gravity_m_s2 = 1e400\n" + kHeader + "0,0,0,0,0,0,9.8\n", "trial.csv:1:", "out of range");
  expect_error(kHeader + "0,0,0,0,1e4x,0,9.8\n", "trial.csv:2:5", "'1e4x' is not a number");
}

TEST_CASE("Text readers read regular files only: a FIFO, a device and a directory are refused at once",
          "[io][csv][hostile]") {
  // A FIFO given as a CSV trial, a --params or a --calibration file blocked the reader for
  // ever (an ifstream's open waits for a writer). A writer thread unblocks the old code after
  // 5 s, so that it fails here instead of hanging the suite.
  namespace fs = std::filesystem;
  const auto dir = test::scratch_dir("text_fifo");
  const std::string fifo = (dir / "trial.csv").string();
  REQUIRE(::mkfifo(fifo.c_str(), 0600) == 0);
  std::atomic<bool> done{false};
  std::thread writer([&] {
    for (int i = 0; i < 50 && !done; ++i) std::this_thread::sleep_for(std::chrono::milliseconds(100));
    if (done) return;
    const int fd = ::open(fifo.c_str(), O_WRONLY | O_NONBLOCK);
    if (fd >= 0) ::close(fd);
  });
  const auto start = std::chrono::steady_clock::now();
  CHECK_THROWS_WITH(read_trial(fifo), Catch::Contains(fifo) && Catch::Contains("is a fifo, not a regular file"));
  CHECK_THROWS_WITH(read_file(fifo), Catch::Contains(fifo) && Catch::Contains("is a fifo, not a regular file"));
  CHECK(std::chrono::steady_clock::now() - start < std::chrono::seconds(2));
  done = true;
  writer.join();
  CHECK_THROWS_WITH(read_file("/dev/null"), Catch::Contains("/dev/null: is a character device, not a regular file"));
  CHECK_THROWS_WITH(read_file(dir.string()), Catch::Contains(dir.string() + ": is a directory, not a file"));
  // A regular file is read as before.
  write_file_atomic((dir / "x.ini").string(), "beta = 1\n");
  CHECK(read_file((dir / "x.ini").string()) == "beta = 1\n");
  fs::remove_all(dir);
}

TEST_CASE("CSV time stamps: every row's t, the first too, is finite and after the previous one", "[io][csv][time]") {
  // What is checked (time_stamp_problem, io.hpp, and the gap rule): each row's t is a finite
  // number (parse_real refuses NaN, infinities and 1e400 in any field, the first row's too),
  // strictly after the previous row's, and at most 1 s after it.
  expect_error(kHeader + "nan,0,0,0,0,0,9.8\n", "trial.csv:2:1: column 't'", "'nan' is not finite");
  expect_error(kHeader + "inf,0,0,0,0,0,9.8\n0,0,0,0,0,0,9.8\n", "trial.csv:2:1: column 't'", "not finite");
  expect_error(kHeader + "-inf,0,0,0,0,0,9.8\n", "trial.csv:2:1: column 't'", "not finite");
  expect_error(kHeader + "0,0,0,0,0,0,9.8\nnan,0,0,0,0,0,9.8\n", "trial.csv:3:1: column 't'", "not finite");
  // Repeated and backwards, in the middle of a recording: the message names both stamps.
  const std::string rows = "0,0,0,0,0,0,9.8\n0.01,0,0,0,0,0,9.8\n";
  expect_error(kHeader + rows + "0.01,0,0,0,0,0,9.8\n", "trial.csv:4:1: column 't'",
               "time 0.01 is not after the previous 0.01 (must strictly increase)");
  expect_error(kHeader + rows + "0.005,0,0,0,0,0,9.8\n", "trial.csv:4:1: column 't'",
               "time 0.005 is not after the previous 0.01");
  // Columns in another order: the column number is t's own.
  expect_error("gyr_x,gyr_y,gyr_z,acc_x,acc_y,acc_z,t\n0,0,0,0,0,9.8,1\n0,0,0,0,0,9.8,0.5\n", "trial.csv:3:7: column 't'",
               "not after the previous 1");
  // A negative start is a time like any other.
  CHECK(parse_csv_trial(kHeader + "-0.02,0,0,0,0,0,9.8\n-0.01,0,0,0,0,0,9.8\n", "trial.csv").samples[0].t == -0.02);
}

namespace {
/// `uT` as a recording in a magnetometer unit of `factor` µT (readings, mag_noise, the earth
/// field and its norm divided by it): the CSV text with its `mag_unit` line replaced by
/// `unit_lines`, and the µT twin, the same recording with each of those values multiplied
/// back by `factor`, as a reader must (a double product, so the twin is what the reader gets
/// to the bit, while v / factor · factor need not be v).
struct UnitTwins {
  std::string in_unit;
  std::string in_uT;
};
UnitTwins unit_twins(const Trial& uT, double factor, const std::string& unit_lines) {
  Trial in_unit = uT;
  for (auto& s : in_unit.samples) s.mag /= factor;
  in_unit.sensor.mag_noise /= factor;
  in_unit.sensor.earth_field_enu /= factor;
  in_unit.sensor.field_norm /= factor;
  Trial twin = in_unit;
  for (auto& s : twin.samples) s.mag *= factor;
  twin.sensor.mag_noise *= factor;
  twin.sensor.earth_field_enu *= factor;
  twin.sensor.field_norm *= factor;
  std::string text = format_csv_trial(in_unit);
  const std::string label = "# mag_unit = uT\n";
  const auto at = text.find(label);
  REQUIRE(at != std::string::npos);
  text.replace(at, label.size(), unit_lines);
  return {text, format_csv_trial(twin)};
}

void require_same_trial(const Trial& a, const Trial& b) {
  REQUIRE(a.size() == b.size());
  for (std::size_t i = 0; i < a.size(); ++i) {
    INFO("sample " << i);
    REQUIRE(a.samples[i].t == b.samples[i].t);
    REQUIRE(a.samples[i].gyr == b.samples[i].gyr);
    REQUIRE(a.samples[i].acc == b.samples[i].acc);
    REQUIRE(a.samples[i].mag == b.samples[i].mag);
    REQUIRE(a.samples[i].mag_fresh == b.samples[i].mag_fresh);
    REQUIRE(a.truth[i].coeffs() == b.truth[i].coeffs());
  }
  CHECK(a.eval == b.eval);
  CHECK(a.sensor.mag_unit == "uT");
  CHECK(b.sensor.mag_unit == "uT");
  CHECK(a.sensor.mag_noise == b.sensor.mag_noise);
  CHECK(a.sensor.earth_field_enu == b.sensor.earth_field_enu);
  CHECK(a.sensor.field_norm == b.sensor.field_norm);
  CHECK(a.sensor.imu_rate_hz == b.sensor.imu_rate_hz);
  CHECK(a.sensor.mag_rate_hz == b.sensor.mag_rate_hz);
}
}  // namespace

TEST_CASE("CSV mag_unit: gauss, nT, mT and normalised recordings read as their µT twins, and every filter gives "
          "bitwise their estimates",
          "[io][csv][mag_unit]") {
  // The unit was a label: a gauss file's 0.49 G field went to the filters as 0.49 µT, against
  // the µT of mag_sigma_uT, the AFCKF's λ_m and the MEKF's field sigma.
  SyntheticOptions o;
  o.duration_s = 3;
  o.rate_hz = 100;
  o.mag_every = 2;
  o.gyro_noise_rad_s = 0.005;
  o.acc_noise_m_s2 = 0.05;
  o.mag_noise_uT = 0.4;
  o.body_rate_rad_s = [](double t) { return Vec3(0.4 * std::sin(t), 0.3, -0.2 * t); };
  o.mag_disturbance_enu = [](double t) { return t > 1.5 ? Vec3(12.0, -5.0, 3.0) : Vec3::Zero(); };
  const Trial uT = make_synthetic_trial(o);
  REQUIRE(uT.sensor.mag_noise == 0.4);  // the sensor description's magnetometer quantities are
  REQUIRE(uT.sensor.field_norm > 40.0);  // all given, so all are converted
  // µT per unit: 1 G = 1e-4 T = 100 µT, 1 nT = 1e-3 µT, 1 mT = 1e3 µT; normalised: mag_norm_uT.
  struct Case {
    double factor;
    std::string lines;
  };
  const Case cases[] = {{100.0, "# mag_unit = gauss\n"},
                        {100.0, "# mag_unit = G\n"},
                        {1e-3, "# mag_unit = nT\n"},
                        {1000.0, "# mag_unit = mT\n"},
                        {48.5, "# mag_unit = normalised\n# mag_norm_uT = 48.5\n"},
                        {48.5, "# mag_norm_uT = 48.5\n# mag_unit = normalized\n"}};
  for (const Case& c : cases) {
    INFO(c.lines);
    const UnitTwins twins = unit_twins(uT, c.factor, c.lines);
    REQUIRE(twins.in_unit.find(c.lines) != std::string::npos);
    const Trial read_unit = parse_csv_trial(twins.in_unit, "unit.csv");
    const Trial read_uT = parse_csv_trial(twins.in_uT, "uT.csv");
    require_same_trial(read_unit, read_uT);
    // The conversion is no identity: the twin's field is the unit's times its factor.
    CHECK(read_uT.sensor.field_norm == Approx(uT.sensor.field_norm).epsilon(1e-12));
    for (const FilterInfo& info : builtin_registry().all()) {
      INFO(info.name);
      const ParamSet params = info.defaults();
      const std::vector<Quat> a = run_filter(info, params, read_unit, InitMode::kFirstSample);
      const std::vector<Quat> b = run_filter(info, params, read_uT, InitMode::kFirstSample);
      REQUIRE(a.size() == b.size());
      std::size_t different = 0;
      for (std::size_t i = 0; i < a.size(); ++i) different += a[i].coeffs() != b[i].coeffs();
      CHECK(different == 0);
    }
  }
  // A µT file (the unit given or not) reads as it is: × 1 exactly.
  const Trial plain = parse_csv_trial(format_csv_trial(uT), "uT.csv");
  for (std::size_t i = 0; i < uT.size(); ++i) REQUIRE(plain.samples[i].mag == uT.samples[i].mag);
  CHECK(plain.sensor.mag_noise == uT.sensor.mag_noise);
}

TEST_CASE("CSV mag_unit: an unknown unit, normalised without mag_norm_uT, and mag_norm_uT with another unit are "
          "errors naming file and line",
          "[io][csv][mag_unit]") {
  const std::string header = "t,gyr_x,gyr_y,gyr_z,acc_x,acc_y,acc_z,mag_x,mag_y,mag_z\n";
  const std::string row = "0,0,0,0,0,0,9.8,0,20,-45\n";
  expect_error("# scenario = x\n# mag_unit = furlong\n" + header + row, "trial.csv:2: header key mag_unit 'furlong'",
               "accepted: uT (the default), gauss (also G), nT, mT, normalised");
  expect_error("# mag_unit = ut\n" + header + row, "trial.csv:1:", "is not a magnetometer unit");  // case matters
  expect_error("# mag_unit =\n" + header + row, "trial.csv:1:", "mag_unit ''");
  expect_error("# field_norm = 1\n# mag_unit = normalised\n" + header + row, "trial.csv:2:",
               "needs mag_norm_uT");
  expect_error("# mag_unit = normalised\n# mag_norm_uT = 0\n" + header + row, "trial.csv:2:",
               "'mag_norm_uT' = 0 must be > 0");
  expect_error("# mag_unit = normalised\n# mag_norm_uT = inf\n" + header + row, "trial.csv:2:", "not finite");
  expect_error("# mag_norm_uT = 50\n" + header + row, "trial.csv:1:", "only for mag_unit = normalised");
  expect_error("# mag_unit = gauss\n# mag_norm_uT = 50\n" + header + row, "trial.csv:1:",
               "given with mag_unit 'gauss'");
  // A 6D file's unit is checked too: the header is the same header.
  expect_error("# mag_unit = furlong\n" + kHeader + "0,0,0,0,0,0,9.8\n", "trial.csv:1:", "furlong");
}

TEST_CASE("magnetometer_scale_to_uT: the one table of units", "[io][mag_unit]") {
  // Closed forms: 1 G = 100 µT, 1 nT = 1e-3 µT, 1 mT = 1e3 µT.
  CHECK(magnetometer_scale_to_uT("uT") == 1.0);
  CHECK(magnetometer_scale_to_uT("gauss") == 100.0);
  CHECK(magnetometer_scale_to_uT("G") == 100.0);
  CHECK(magnetometer_scale_to_uT("nT") == 1e-3);
  CHECK(magnetometer_scale_to_uT("mT") == 1000.0);
  CHECK(magnetometer_scale_to_uT("normalised", 49.0) == 49.0);
  CHECK(magnetometer_scale_to_uT("normalized", 0.25) == 0.25);
  CHECK_THROWS_AS(magnetometer_scale_to_uT("T"), Error);
  CHECK_THROWS_WITH(magnetometer_scale_to_uT("normalised"), Catch::Contains("needs mag_norm_uT"));
  CHECK_THROWS_WITH(magnetometer_scale_to_uT("normalised", -1.0), Catch::Contains("positive finite"));
  CHECK_THROWS_WITH(magnetometer_scale_to_uT("normalised", std::nan("")), Catch::Contains("positive finite"));
  CHECK_THROWS_WITH(magnetometer_scale_to_uT("uT", 50.0), Catch::Contains("only for mag_unit = normalised"));
  SensorDescription s;
  s.mag_unit = "gauss";
  s.mag_noise = 0.004;
  s.earth_field_enu = Vec3(0.0, 0.2, -0.4);
  s.field_norm = 0.5;
  s.gyro_noise_rad_s = 0.01;
  scale_magnetometer_to_uT(s, 100.0);
  CHECK(s.mag_unit == "uT");
  CHECK(s.mag_noise == Approx(0.4));
  CHECK(s.earth_field_enu.isApprox(Vec3(0.0, 20.0, -40.0)));
  CHECK(s.field_norm == Approx(50.0));
  CHECK(s.gyro_noise_rad_s == 0.01);  // no magnetometer quantity
}

TEST_CASE("CSV and trace writers refuse a hand-built trial they would read past or mislabel", "[io][csv]") {
  SyntheticOptions o;
  o.duration_s = 0.5;
  const Trial good = make_synthetic_trial(o);
  CHECK_NOTHROW(format_csv_trial(good));
  Trial short_truth = good;
  short_truth.truth.resize(good.size() / 2);
  CHECK_THROWS_WITH(format_csv_trial(short_truth),
                    Catch::Contains(std::to_string(good.size() / 2) + " truth attitudes for " +
                                    std::to_string(good.size()) + " samples"));
  Trial short_eval = good;
  short_eval.eval.assign(3, 1);
  CHECK_THROWS_AS(format_csv_trial(short_eval), Error);
  const std::vector<Quat> estimates(good.size(), Quat::Identity());
  CHECK_NOTHROW(format_trace_csv(good, estimates, {}));
  CHECK_THROWS_WITH(format_trace_csv(short_truth, estimates, {}), Catch::Contains("truth attitudes for"));
  CHECK_THROWS_WITH(format_trace_csv(short_eval, estimates, {}), Catch::Contains("3 eval flags for"));
  // A label other than uT: the file would say uT (or a reader would convert it again).
  Trial gauss = good;
  gauss.sensor.mag_unit = "gauss";
  CHECK_THROWS_WITH(format_csv_trial(gauss), Catch::Contains("mag_unit is 'gauss'"));
}
