// The project's CSV reader and writer: round trip and every rejection.
#include <catch2/catch.hpp>
#include <atomic>
#include <chrono>
#include <filesystem>
#include <thread>

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include "afckf/core/io.hpp"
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
