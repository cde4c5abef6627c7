// Calibration files and their application (core/calibration.hpp).
#include <catch2/catch.hpp>

#include "afckf/core/calibration.hpp"
#include "afckf/core/synthetic.hpp"

using namespace afckf;

namespace {

Calibration example_calibration() {
  Calibration c;
  AxisCalibration gyro;
  gyro.offset = Vec3(0.01, -0.02, 0.003);
  gyro.matrix << 1.01, 0.002, -0.001, 0.003, 0.99, 0.0005, 0.0, 0.001, 1.002;
  c.gyro = gyro;
  AxisCalibration mag;
  mag.offset = Vec3(10.0, -5.0, 2.5);
  mag.matrix << 1.02, 0.01, 0.0, 0.01, 0.98, 0.02, 0.0, 0.02, 1.0;
  c.mag = mag;
  c.field_norm_uT = 49.0;
  c.omega1_m = -0.01;
  c.omega2_m = 0.006;
  c.lever_arm_m = Vec3(0.01, -0.006, 0.002);
  c.gyro_noise_rad_s = 0.0014;
  c.set_statistic("gyro_offset_x_rad_s_std", 1e-5);
  c.set_statistic("gyro_residual_rms", 2e-4);
  c.set_statistic("gyro_samples", 1234);
  c.notes.push_back("a note");
  return c;
}

}  // namespace

TEST_CASE("Calibration INI round trip keeps every constant and statistic exactly", "[calibration]") {
  const Calibration c = example_calibration();
  const std::string text = format_calibration_ini(c, "header line");
  const Calibration r = parse_calibration_ini(text, "memory");
  REQUIRE(r.gyro);
  CHECK(r.gyro->offset == c.gyro->offset);
  CHECK(r.gyro->matrix == c.gyro->matrix);
  REQUIRE(r.mag);
  CHECK(r.mag->matrix == c.mag->matrix);
  CHECK_FALSE(r.acc);
  CHECK(*r.field_norm_uT == 49.0);
  CHECK(*r.omega1_m == -0.01);
  CHECK(*r.omega2_m == 0.006);
  CHECK(*r.lever_arm_m == *c.lever_arm_m);
  CHECK(*r.gyro_noise_rad_s == 0.0014);
  CHECK_FALSE(r.acc_noise_m_s2);
  CHECK(*r.statistic("gyro_offset_x_rad_s_std") == 1e-5);
  CHECK(*r.statistic("gyro_residual_rms") == 2e-4);
  CHECK(*r.statistic("gyro_samples") == 1234);
  CHECK(r.ignored_keys.empty());
  // The std follows its constant in the file.
  CHECK(text.find("gyro_offset_x_rad_s = ") < text.find("gyro_offset_x_rad_s_std = "));
  CHECK(text.find("gyro_offset_x_rad_s_std = ") < text.find("gyro_offset_y_rad_s = "));
}

TEST_CASE("A simulator truth file reads as a calibration with its flight statistics ignored", "[calibration]") {
  std::string text = "# truth\nseed = 1\nmean_yaw_rate_rad_s = 15.5\nomega1_m = -0.01\nomega2_m = 0.006\n";
  for (const char* axis : {"x", "y", "z"}) text += std::string("acc_offset_") + axis + "_m_s2 = 0.1\n";
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j)
      text += "acc_matrix_" + std::to_string(i) + std::to_string(j) + " = " + (i == j ? "1.01" : "0.001") + "\n";
  text += "gyro_g_sensitivity_00_rad_s_per_m_s2 = 1e-5\n";
  const Calibration c = parse_calibration_ini(text, "truth.ini");
  REQUIRE(c.acc);
  CHECK(c.acc->offset == Vec3::Constant(0.1));
  CHECK(c.acc->matrix(0, 0) == 1.01);
  CHECK(c.ignored_keys.size() == 3);
}

TEST_CASE("Calibration INI errors name the file, line and the missing keys", "[calibration]") {
  CHECK_THROWS_WITH(
      parse_calibration_ini("gyro_offset_x_rad_s = 0.1\n", "a.ini"),
      Catch::Contains("a.ini") && Catch::Contains("gyro offset incomplete") && Catch::Contains("gyro_offset_y_rad_s"));
  CHECK_THROWS_WITH(parse_calibration_ini("omega1_m = abc\n", "b.ini"), Catch::Contains("b.ini:1"));
  CHECK_THROWS_WITH(parse_calibration_ini("omega1_m = 1\nomega1_m = 2\n", "c.ini"), Catch::Contains("given twice"));
  CHECK_THROWS_WITH(parse_calibration_ini("seed = 1\n", "d.ini"), Catch::Contains("no calibration constants"));
  std::string singular;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) singular += "mag_matrix_" + std::to_string(i) + std::to_string(j) + " = 1\n";
  CHECK_THROWS_WITH(parse_calibration_ini(singular, "e.ini"), Catch::Contains("singular"));
}

TEST_CASE("Calibration values outside what a sensor can need are refused with file and line", "[calibration]") {
  const auto matrix = [](const std::string& prefix, double diagonal, double entry_01) {
    std::string text;
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j)
        text += prefix + "_matrix_" + std::to_string(i) + std::to_string(j) + " = " +
                (i == j             ? std::to_string(diagonal)
                 : i == 0 && j == 1 ? std::to_string(entry_01)
                                    : "0") +
                "\n";
    return text;
  };
  // One entry of 1e300 turned every later result into a 180 deg error.
  CHECK_THROWS_WITH(parse_calibration_ini(matrix("acc", 1.0, 1e300), "m.ini"),
                    Catch::Contains("m.ini:2") && Catch::Contains("'acc_matrix_01'") && Catch::Contains("outside"));
  // Entries in range but a matrix that nearly collapses a direction.
  CHECK_THROWS_WITH(parse_calibration_ini(matrix("gyro", 0.01, 0.0), "g.ini"),
                    Catch::Contains("g.ini") && Catch::Contains("singular values"));
  CHECK_NOTHROW(parse_calibration_ini(matrix("gyro", 1.05, 0.01), "ok.ini"));
  CHECK_THROWS_WITH(parse_calibration_ini("omega1_m = 1e6\n", "o.ini"), Catch::Contains("o.ini:1"));
  CHECK_THROWS_WITH(parse_calibration_ini("field_norm_uT = 0\n", "f.ini"), Catch::Contains("f.ini:1"));
  CHECK_THROWS_WITH(parse_calibration_ini("# c\ngyro_noise_rad_s = -1\n", "n.ini"), Catch::Contains("n.ini:2"));
  CHECK_THROWS_WITH(parse_calibration_ini("mag_offset_x_uT = 1e5\nmag_offset_y_uT = 0\nmag_offset_z_uT = 0\n", "h.ini"),
                    Catch::Contains("h.ini:1") && Catch::Contains("4900"));
  // Statistics are not constants: any number is kept.
  CHECK(parse_calibration_ini("omega1_m = 0.01\nomega1_m_std = 1e20\n", "s.ini").statistic("omega1_m_std") == 1e20);
  // A byte order mark is no part of the first key; garbage is quoted as a short excerpt.
  CHECK(parse_calibration_ini("\xef\xbb\xbfomega1_m = 0.01\n", "b.ini").omega1_m == 0.01);
  try {
    (void)parse_calibration_ini(std::string("\x01\x02\0\x1b", 4) + std::string(1000, 'x') + "\n", "bin.ini");
    FAIL("no error raised");
  } catch (const std::exception& e) {
    const std::string msg = e.what();
    CHECK(msg.find("bin.ini:1") == 0);
    CHECK(msg.find("\\x01\\x02\\x00\\x1b") != std::string::npos);
    CHECK(msg.size() < 200);
  }
}

TEST_CASE("apply_calibration undoes AxisCalibration distort and sets the field norm", "[calibration]") {
  SyntheticOptions o;
  o.duration_s = 2.0;
  o.rate_hz = 100.0;
  o.body_rate_rad_s = [](double t) { return Vec3(0.5 * std::sin(t), 0.3, -0.2 * t); };
  const Trial truth = make_synthetic_trial(o);
  Calibration c = example_calibration();
  c.field_norm_uT.reset();
  Trial raw = truth;
  for (auto& s : raw.samples) {
    s.gyr = c.gyro->distort(s.gyr);
    s.mag = c.mag->distort(s.mag);
  }
  raw.sensor.field_norm = 123.0;  // what a reader would estimate from raw data
  apply_calibration(raw, c);
  for (std::size_t i = 0; i < raw.size(); ++i) {
    CHECK((raw.samples[i].gyr - truth.samples[i].gyr).norm() < 1e-12);
    CHECK((raw.samples[i].mag - truth.samples[i].mag).norm() < 1e-9);
    CHECK(raw.samples[i].acc == truth.samples[i].acc);
  }
  CHECK(raw.sensor.field_norm == Approx(truth.sensor.earth_field_enu.norm()).epsilon(1e-9));
  CHECK(raw.sensor.gyro_noise_rad_s == 0.0014);
  CHECK(raw.metadata.back().first == "calibration");
}

TEST_CASE("merge_calibration overlays the later file's constants and keeps the rest", "[calibration]") {
  // A ground sweep (accelerometer, magnetometer, noise) and a flight (gyro, omega).
  Calibration sweep;
  AxisCalibration acc;
  acc.offset = Vec3(0.1, -0.2, 0.3);
  sweep.acc = acc;
  AxisCalibration mag;
  mag.offset = Vec3(5.0, 6.0, 7.0);
  sweep.mag = mag;
  sweep.field_norm_uT = 48.0;
  sweep.mag_noise_uT = 0.3;
  sweep.set_statistic("mag_residual_rms", 0.2);
  sweep.notes.push_back("sweep");
  AxisCalibration sweep_gyro;
  sweep_gyro.offset = Vec3(1.0, 1.0, 1.0);
  sweep.gyro = sweep_gyro;
  const Calibration flight = example_calibration();

  Calibration merged = sweep;
  merge_calibration(merged, flight);
  REQUIRE(merged.gyro);
  CHECK(merged.gyro->offset == flight.gyro->offset);  // the later file wins
  REQUIRE(merged.acc);
  CHECK(merged.acc->offset == acc.offset);  // absent in the flight: kept
  CHECK(merged.mag->offset == flight.mag->offset);
  CHECK(*merged.field_norm_uT == 49.0);
  CHECK(*merged.mag_noise_uT == 0.3);
  CHECK(*merged.omega1_m == -0.01);
  CHECK(*merged.statistic("mag_residual_rms") == 0.2);
  CHECK(*merged.statistic("gyro_samples") == 1234);
  CHECK(merged.notes == std::vector<std::string>{"sweep", "a note"});

  // Order matters: the sweep over the flight keeps the sweep's gyro.
  Calibration reversed = flight;
  merge_calibration(reversed, sweep);
  CHECK(reversed.gyro->offset == sweep_gyro.offset);
  CHECK(*reversed.field_norm_uT == 48.0);
}

TEST_CASE("Ignored calibration keys are named, a misspelt constant with the key it resembles", "[calibration]") {
  // A misspelt key was once only counted ("1 keys ... ignored"): the constant silently kept
  // its default, and the log did not say which line was wrong.
  const std::string text =
      "omega1_m = -0.01\ngyro_ofset_x_rad_s = 0.1\nomgea2_m = 0.006\nseed = 3\nlever_arm_y_mm = 0.2\n"
      "gyro_offset_q_rad_s = 1\n";
  const Calibration c = parse_calibration_ini(text, "cal.ini");
  REQUIRE(c.ignored_keys == std::vector<std::string>{"gyro_ofset_x_rad_s", "omgea2_m", "seed", "lever_arm_y_mm",
                                                      "gyro_offset_q_rad_s"});
  // One edit from a constant: named with it. Nothing near (seed), or as near to three
  // constants (the axis q: x, y or z?): named alone, no guess.
  CHECK(describe_ignored_keys(c.ignored_keys) ==
        "gyro_ofset_x_rad_s (did you mean gyro_offset_x_rad_s?), omgea2_m (did you mean omega2_m?), seed, "
        "lever_arm_y_mm (did you mean lever_arm_y_m?), gyro_offset_q_rad_s");
  // Many keys: twelve named, the rest counted; a key's odd bytes are escaped.
  std::vector<std::string> many(15, "stat");
  many[0] = std::string("bad\x01key");
  const std::string described = describe_ignored_keys(many);
  CHECK(described.find("bad\\x01key") == 0);
  CHECK(described.size() > 12 * 4);
  CHECK_THAT(described, Catch::EndsWith(", stat and 3 more"));
  CHECK(calibration_constant_keys().size() == 3 * 12 + 3 + 3 + 6);
}
