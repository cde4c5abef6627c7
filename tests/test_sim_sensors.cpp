// The simulator's sensor models (sim/sensors.hpp) and its output (truth, CSV round trip,
// determinism).
#include <algorithm>
#include <catch2/catch.hpp>
#include <cmath>
#include <set>

#include "afckf/core/io.hpp"
#include "afckf/sim/sensors.hpp"
#include "afckf/sim/simulator.hpp"
#include "afckf/sim/vehicle.hpp"
#include "test_support.hpp"

using namespace afckf;
using namespace afckf::sim;

namespace {

const std::array<Vec3, 4>& hubs() {
  static const VehicleModel model{VehicleParams{}};
  return model.rotor_position_m;
}

struct Stats {
  Vec3 mean = Vec3::Zero();
  Vec3 sd = Vec3::Zero();
};

Stats stats(const std::vector<Vec3>& v) {
  Stats s;
  for (const Vec3& x : v) s.mean += x;
  s.mean /= static_cast<double>(v.size());
  for (const Vec3& x : v) s.sd += (x - s.mean).cwiseAbs2();
  s.sd = (s.sd / static_cast<double>(v.size() - 1)).cwiseSqrt();
  return s;
}

}  // namespace

TEST_CASE("sensors: at rest and level the accelerometer reads +g on the up axis within noise", "[sim]") {
  SensorParams p = sensor_preset("ideal");
  p.acc.noise_on = true;
  SensorSuite suite(p, 11, hubs());
  const double sigma = suite.truth().acc_noise_m_s2;
  REQUIRE(sigma == Approx(400e-6 * kStandardGravity * std::sqrt(260.0)));  // density·√bandwidth
  const Vec3 at_rest(0.0, 0.0, kStandardGravity);                          // level, ENU up = body z
  std::vector<Vec3> readings;
  for (int k = 0; k < 20000; ++k) readings.push_back(suite.accel(at_rest, RotorVibrationInput{}));
  const Stats s = stats(readings);
  const double tolerance = 4.0 * sigma / std::sqrt(20000.0);
  CHECK(std::abs(s.mean.z() - kStandardGravity) < tolerance);
  CHECK(std::abs(s.mean.x()) < tolerance);
  CHECK(std::abs(s.mean.y()) < tolerance);
  for (int i = 0; i < 3; ++i) CHECK(s.sd[i] == Approx(sigma).epsilon(0.03));

  // In the simulated hover (calibrated sensors, vibration off) the mean is +g within the
  // accelerometer's own offset bound.
  const auto out = simulate("healthy", 4, {{"first_move_s", "1000"}, {"duration_s", "4"}, {"acc_vibration", "off"}});
  std::vector<Vec3> hover;
  for (const auto& sample : out.trial.samples) hover.push_back(sample.acc);
  const Stats h = stats(hover);
  const double offset_bound = 0.020 * kStandardGravity;  // calibrated residual, sensors.hpp
  CHECK(std::abs(h.mean.z() - kStandardGravity) < offset_bound + 0.01 * kStandardGravity);  // + scale
  CHECK(std::abs(h.mean.x()) < offset_bound + 0.1);  // + lever arm ω̇ × r, misalignment
  CHECK(std::abs(h.mean.y()) < offset_bound + 0.1);
}

TEST_CASE("sensors: the gyro clips at its full-scale range", "[sim]") {
  SensorParams p = sensor_preset("ideal");
  p.gyro.saturation_on = true;
  p.gyro.quantisation_on = true;
  SensorSuite suite(p, 1, hubs());
  const double range = p.gyro.range_rad_s;
  const double lsb = range / 32768.0;
  const Vec3 reading = suite.gyro(Vec3(0.5 * range, -3.0 * range, 1.2 * range), Vec3::Zero(), RotorVibrationInput{});
  CHECK(std::abs(reading.x() - 0.5 * range) <= 0.5 * lsb);  // inside the range: quantised only
  CHECK(reading.y() == Approx(-range));                     // int16 code −32768
  CHECK(reading.z() == Approx(range - lsb));                // int16 code +32767
  // Without saturation the same rate goes through.
  p.gyro.saturation_on = false;
  SensorSuite open(p, 1, hubs());
  CHECK(open.gyro(Vec3(0, 0, 1.2 * range), Vec3::Zero(), RotorVibrationInput{}).z() == Approx(1.2 * range).margin(lsb));

  // In a damaged flight with a ±500 °/s gyro the spin clips.
  const auto out = simulate("damaged-rotor", 1, {{"duration_s", "12"}, {"gyro_range_deg_s", "500"}});
  double true_max = 0.0, read_max = 0.0;
  for (std::size_t i = 0; i < out.trial.size(); ++i) {
    true_max = std::max(true_max, std::abs(out.angular_rate_rad_s[i].z()));
    read_max = std::max(read_max, std::abs(out.trial.samples[i].gyr.z()));
  }
  const double range500 = 500.0 * kRadPerDeg;
  CHECK(true_max > 1.5 * range500);
  CHECK(read_max <= range500);
  CHECK(read_max >= range500 - range500 / 32768.0);
  CHECK(out.trial.sensor.gyro_range_rad_s == Approx(range500));
}

TEST_CASE("sensors: with all disturbances off the magnetometer measures the earth field exactly", "[sim]") {
  const auto out = simulate("damaged-rotor", 5, {{"sensor_preset", "ideal"}, {"duration_s", "10"}});
  const Vec3 field = out.trial.sensor.earth_field_enu;
  CHECK(field.norm() == Approx(49.0));
  CHECK(out.trial.sensor.field_norm == Approx(49.0));
  // Delft, NED direction (0.389, 0.0018, 0.921) → ENU (0.0018, 0.389, −0.921): 67° dip.
  CHECK(std::atan2(-field.z(), field.head<2>().norm()) * kDegPerRad == Approx(67.1).margin(0.2));
  CHECK(field.y() > 0.0);
  std::size_t fresh = 0;
  for (std::size_t i = 0; i < out.trial.size(); ++i) {
    const auto& s = out.trial.samples[i];
    CHECK(std::abs(s.mag.norm() - 49.0) < 1e-9);
    if (!s.mag_fresh) continue;
    ++fresh;
    // Sampled at its own instant (≤ one IMU period earlier): direction within the rotation
    // of one IMU period at the spin rate.
    const Vec3 now = rotate_earth_to_body(out.trial.truth[i], field);
    const double angle = std::acos(std::clamp(now.dot(s.mag) / (49.0 * 49.0), -1.0, 1.0));
    CHECK(angle <= 20.0 / 512.0 + 1e-9);
  }
  CHECK(fresh == 1000);  // 100 Hz for 10 s
}

TEST_CASE("sensors: mag_fresh marks each new 100 Hz sample, held in between", "[sim]") {
  const auto out = simulate("healthy", 2, {{"duration_s", "3"}});
  const auto& samples = out.trial.samples;
  std::size_t fresh = 0;
  double previous_fresh_t = -1.0;
  for (std::size_t i = 0; i < samples.size(); ++i) {
    if (samples[i].mag_fresh) {
      ++fresh;
      if (previous_fresh_t >= 0.0) {
        const double gap = samples[i].t - previous_fresh_t;
        CHECK(gap >= 4.0 / 512.0 - 1e-12);  // 100 Hz on a 512 Hz grid: 5 or 6 IMU steps
        CHECK(gap <= 6.0 / 512.0 + 1e-12);
      }
      previous_fresh_t = samples[i].t;
    } else {
      REQUIRE(i > 0);
      CHECK(samples[i].mag == samples[i - 1].mag);  // held
    }
  }
  CHECK(fresh == 300);
  CHECK(samples.front().mag_fresh);
  CHECK(out.trial.sensor.mag_rate_hz == 100.0);
  CHECK(out.trial.sensor.imu_rate_hz == 512.0);
}

TEST_CASE("sensors: a known lever arm gives the expected centrifugal term in a steady spin", "[sim]") {
  const Vec3 lever(0.01, -0.006, 0.002);
  auto flight = [&](bool lever_on) {
    return simulate("damaged-rotor", 6,
                    {{"sensor_preset", "ideal"},
                     {"lever_arm", lever_on ? "on" : "off"},
                     {"duration_s", "14"},
                     {"lever_arm_x_m", "0.01"},
                     {"lever_arm_y_m", "-0.006"},
                     {"lever_arm_z_m", "0.002"}});
  };
  const auto with = flight(true), without = flight(false);
  REQUIRE(truth_value(with, "omega1_m") == -lever.x());
  REQUIRE(truth_value(with, "omega2_m") == -lever.y());
  double worst = 0.0, mean_x = 0.0, mean_y = 0.0, mean_wz2 = 0.0, worst_without = 0.0;
  std::size_t n = 0;
  for (std::size_t i = 0; i < with.trial.size(); ++i) {
    if (with.trial.samples[i].t < 10.0) continue;  // steady spin
    const Vec3& w = with.angular_rate_rad_s[i];
    const Vec3 centrifugal = w.cross(w.cross(lever));
    const Vec3 measured = with.trial.samples[i].acc - without.trial.samples[i].acc;
    worst = std::max(worst, (measured - centrifugal).norm());  // ω̇ × r is ~0 in a steady spin
    worst_without = std::max(worst_without, without.trial.samples[i].acc.head<2>().norm());
    mean_x += with.trial.samples[i].acc.x();
    mean_y += with.trial.samples[i].acc.y();
    mean_wz2 += w.z() * w.z();
    ++n;
  }
  mean_x /= n;
  mean_y /= n;
  mean_wz2 /= n;
  INFO("worst residual " << worst << " m/s², mean acc xy (" << mean_x << ", " << mean_y << ")");
  CHECK(worst < 0.02);
  // ~2.4 m/s² per cm at 15.5 rad/s; without the lever arm the xy specific force is tiny.
  CHECK(std::abs(mean_x) > 2.0);
  CHECK(worst_without < 0.1);
  // The paper's crude model (eq. 13) a_c = ω_z² (ω1, ω2) within the tilt of the spin axis.
  CHECK(mean_x == Approx(mean_wz2 * truth_value(with, "omega1_m")).epsilon(0.1));
  CHECK(mean_y == Approx(mean_wz2 * truth_value(with, "omega2_m")).epsilon(0.1));
}

TEST_CASE("sensors: raw = distort(true) with the truth (M, b), which corrects it exactly", "[sim]") {
  SensorParams p = sensor_preset("uncalibrated");
  p.gyro.noise_on = p.gyro.bias_walk_on = p.gyro.g_sensitivity_on = p.gyro.vibration_on = false;
  p.gyro.quantisation_on = p.gyro.saturation_on = false;
  p.acc.noise_on = p.acc.bias_walk_on = p.acc.vibration_on = p.acc.quantisation_on = p.acc.saturation_on = false;
  p.mag.noise_on = p.mag.quantisation_on = p.mag.motor_field_on = false;
  SensorSuite suite(p, 21, hubs());
  const SensorTruth& t = suite.truth();
  const Vec3 rate(0.3, -1.2, 15.0), force(2.0, -1.0, 9.5), field(10.0, -20.0, 40.0);
  const Vec3 raw_gyro = suite.gyro(rate, force, RotorVibrationInput{});
  const Vec3 raw_acc = suite.accel(force, RotorVibrationInput{});
  const Vec3 raw_mag = suite.mag(field, {});
  CHECK((t.gyro.correct(raw_gyro) - rate).norm() < 1e-12);
  CHECK((t.acc.correct(raw_acc) - force).norm() < 1e-12);
  CHECK((t.mag.correct(raw_mag) - field).norm() < 1e-10);
  // The errors are there (uncalibrated magnitudes).
  CHECK((raw_gyro - rate).norm() > 0.05);
  CHECK((raw_mag - field).norm() > 5.0);
  // The mounting of the raw Bebop 2 magnetometer: yaw 180°, pitch 8.5°.
  const Mat3 mount = t.mag_sensor_from_body;
  CHECK(mount(0, 0) == Approx(-std::cos(8.5 * kRadPerDeg)).margin(1e-9));
}

TEST_CASE("sensors: the motor-current field changes when the rotor fails", "[sim]") {
  const auto out =
      simulate("damaged-rotor", 8, {{"sensor_preset", "ideal"}, {"mag_motor_field", "on"}, {"duration_s", "12"}});
  // Before the failure (hover) and after it (spin) the field differs from the earth field
  // by a body-fixed offset of a few µT; its norm changes with the current pattern.
  double before = 0.0, after = 0.0;
  std::size_t nb = 0, na = 0;
  for (std::size_t i = 0; i < out.trial.size(); ++i) {
    const auto& s = out.trial.samples[i];
    if (!s.mag_fresh) continue;
    const double excess = (s.mag - rotate_earth_to_body(out.trial.truth[i], out.trial.sensor.earth_field_enu)).norm();
    if (s.t < 1.5) before += excess, ++nb;
    if (s.t > 10.0) after += excess, ++na;
  }
  before /= nb;
  after /= na;
  INFO("motor field before " << before << " uT, after " << after << " uT");
  CHECK(before > 0.1);
  CHECK(after > 1.0);
  CHECK(std::abs(after - before) > 0.5);
  const Vec3 truth_field(truth_value(out, "mag_motor_field_x_uT"), truth_value(out, "mag_motor_field_y_uT"),
                         truth_value(out, "mag_motor_field_z_uT"));
  CHECK(truth_field.norm() == Approx(after).epsilon(0.15));  // the spin's steady field
  CHECK(truth_value(out, "motor_current_a") > 3.0);
}

TEST_CASE("sensors: the same seed gives bitwise the same file, another seed a different one", "[sim]") {
  const std::vector<std::pair<std::string, std::string>> o{{"duration_s", "4"}};
  const auto a = simulate("damaged-rotor", 7, o), b = simulate("damaged-rotor", 7, o),
             c = simulate("damaged-rotor", 8, o);
  CHECK(format_csv_trial(a.trial) == format_csv_trial(b.trial));
  CHECK(format_truth_ini(a, "x") == format_truth_ini(b, "x"));
  CHECK(format_csv_trial(a.trial) != format_csv_trial(c.trial));
  CHECK(truth_value(a, "gyro_offset_x_rad_s") != truth_value(c, "gyro_offset_x_rad_s"));
}

TEST_CASE("sensors: switching one error term off leaves the other terms' draws unchanged", "[sim]") {
  const std::vector<std::pair<std::string, std::string>> base{{"duration_s", "3"}};
  auto off = base;
  off.emplace_back("gyro_noise", "off");
  const auto a = simulate("healthy", 9, base), b = simulate("healthy", 9, off);
  std::size_t gyro_differs = 0;
  for (std::size_t i = 0; i < a.trial.size(); ++i) {
    CHECK(a.trial.samples[i].acc == b.trial.samples[i].acc);
    CHECK(a.trial.samples[i].mag == b.trial.samples[i].mag);
    gyro_differs += a.trial.samples[i].gyr != b.trial.samples[i].gyr;
  }
  CHECK(gyro_differs > a.trial.size() / 2);
  CHECK(truth_value(a, "gyro_offset_y_rad_s") == truth_value(b, "gyro_offset_y_rad_s"));
  CHECK(b.trial.sensor.gyro_noise_rad_s == 0.0);
  CHECK(a.trial.sensor.gyro_noise_rad_s == Approx(0.005 * kRadPerDeg * 16.0));  // 0.08 °/s
}

TEST_CASE("sensors: a simulated flight read back through the CSV reader equals the Trial", "[sim]") {
  const auto out = simulate("damaged-rotor", 3, {{"duration_s", "5"}, {"eval_from_s", "1"}});
  const Trial& t = out.trial;
  const Trial back = parse_csv_trial(format_csv_trial(t), "sim.csv");
  REQUIRE(back.size() == t.size());
  REQUIRE(back.truth.size() == t.truth.size());
  CHECK(test::same_recording(t, back));
  CHECK(back.eval == t.eval);
  CHECK(std::count(t.eval.begin(), t.eval.end(), 0) == 512);
  const SensorDescription &d = t.sensor, &e = back.sensor;
  CHECK(e.imu_rate_hz == d.imu_rate_hz);
  CHECK(e.mag_rate_hz == d.mag_rate_hz);
  CHECK(e.has_mag == d.has_mag);
  CHECK(e.gyro_noise_rad_s == d.gyro_noise_rad_s);
  CHECK(e.acc_noise_m_s2 == d.acc_noise_m_s2);
  CHECK(e.mag_noise == d.mag_noise);
  CHECK(e.gyro_range_rad_s == d.gyro_range_rad_s);
  CHECK(e.gravity_m_s2 == d.gravity_m_s2);
  CHECK(e.earth_field_enu == d.earth_field_enu);
  CHECK(e.field_norm == d.field_norm);
  CHECK(e.mag_unit == d.mag_unit);
}

TEST_CASE("sensors: the truth file holds every constant identification needs", "[sim]") {
  const auto out = simulate("damaged-rotor", 1, {{"duration_s", "12"}});
  std::set<std::string> names;
  for (const auto& [k, v] : out.truth_constants) {
    CHECK(std::isfinite(v));
    CHECK(names.insert(k).second);  // no duplicates
  }
  std::vector<std::string> required{
      "lever_arm_x_m", "lever_arm_y_m",    "lever_arm_z_m",  "omega1_m",     "omega2_m",
      "field_norm_uT", "gyro_noise_rad_s", "acc_noise_m_s2", "mag_noise_uT", "mean_yaw_rate_rad_s",
      "seed",          "motor_current_a"};
  for (const char* axis : {"x", "y", "z"}) {
    for (const char* prefix : {"gyro_offset_", "acc_offset_", "mag_offset_", "mag_motor_field_", "mag_motor_coeff_"}) {
      const std::string unit = std::string(prefix) == "gyro_offset_"       ? "_rad_s"
                               : std::string(prefix) == "acc_offset_"      ? "_m_s2"
                               : std::string(prefix) == "mag_motor_coeff_" ? "_uT_per_A"
                                                                           : "_uT";
      required.push_back(prefix + std::string(axis) + unit);
    }
  }
  for (const char* m : {"gyro_matrix_", "acc_matrix_", "mag_matrix_"})
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) required.push_back(m + std::to_string(i) + std::to_string(j));
  for (const auto& k : required) {
    INFO(k);
    CHECK(names.count(k) == 1);
  }
  CHECK(truth_value(out, "seed") == 1.0);
  CHECK(truth_value(out, "field_norm_uT") == Approx(49.0));
  // The calibrated defaults are small residuals (sensors.hpp).
  CHECK(std::abs(truth_value(out, "gyro_offset_x_rad_s")) <= 0.5 * kRadPerDeg);
  CHECK(std::abs(truth_value(out, "gyro_matrix_00") - 1.0) < 0.01);
  CHECK(std::abs(truth_value(out, "mag_offset_z_uT")) <= 3.0);
  // The INI round-trips exactly.
  const std::string ini = format_truth_ini(out, "header");
  CHECK(ini.rfind("# header\n", 0) == 0);
  CHECK(ini.find("lever_arm_x_m = 0.01\n") != std::string::npos);
}

TEST_CASE("sensors: a fixed gyro scale error sets that axis of the distortion and no random draw", "[sim]") {
  const std::vector<std::pair<std::string, std::string>> base{{"duration_s", "3"}};
  auto scaled = base;
  scaled.emplace_back("gyro_scale_error_z", "0.02");
  const auto a = simulate("damaged-rotor", 4, base), b = simulate("damaged-rotor", 4, scaled);
  // The truth matrix is the inverse of the distortion diag(1 + s)(I + K): its z column
  // scales by (1 + s_z) / (1 + s_z + 0.02).
  const double ratio = truth_value(b, "gyro_matrix_22") / truth_value(a, "gyro_matrix_22");
  const double s_z = 1.0 / truth_value(a, "gyro_matrix_22") - 1.0;  // to first order (K is 0.3 %)
  CHECK(ratio == Approx((1.0 + s_z) / (1.0 + s_z + 0.02)).epsilon(1e-4));
  // x and y change only through the 0.3 % cross-coupling of the inverse (second order).
  CHECK(truth_value(b, "gyro_matrix_00") == Approx(truth_value(a, "gyro_matrix_00")).epsilon(1e-5));
  CHECK(truth_value(b, "gyro_matrix_11") == Approx(truth_value(a, "gyro_matrix_11")).epsilon(1e-5));
  CHECK(truth_value(b, "gyro_offset_z_rad_s") == truth_value(a, "gyro_offset_z_rad_s"));
  // Accelerometer and magnetometer are untouched; the gyro z reading grows by about 2 %.
  double rate_a = 0.0, rate_b = 0.0;
  for (std::size_t i = 0; i < a.trial.size(); ++i) {
    CHECK(a.trial.samples[i].acc == b.trial.samples[i].acc);
    if (a.trial.samples[i].t > 2.5) rate_a += a.trial.samples[i].gyr.z(), rate_b += b.trial.samples[i].gyr.z();
  }
  CHECK(rate_b / rate_a == Approx(1.02).epsilon(0.003));
  CHECK_THROWS_WITH(simulate("damaged-rotor", 4, {{"gyro_scale_error_z", "0.6"}}), Catch::Contains("scale"));
}
