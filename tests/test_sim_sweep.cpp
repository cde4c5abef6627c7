// The simulator's "calibration-sweep" scenario (sim/src/calibration_sweep.cpp): a hand-held
// ground calibration with the same sensor as the flights of the same seed and preset.
#include <catch2/catch.hpp>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <set>
#include <string>

#include "afckf/core/calibration.hpp"
#include "afckf/identification/identification.hpp"
#include "afckf/sim/simulator.hpp"
#include "test_support.hpp"

using namespace afckf;
using namespace afckf::sim;

namespace {

/// Truth keys of the drawn sensor (everything the SensorSuite constructor decides).
std::vector<std::string> sensor_constant_keys() {
  std::vector<std::string> keys;
  for (const char* prefix : {"gyro_offset_", "acc_offset_", "mag_offset_", "lever_arm_"})
    for (const char* axis : {"x", "y", "z"}) {
      const std::string p = prefix;
      const std::string unit = p == "gyro_offset_"  ? "_rad_s"
                               : p == "acc_offset_" ? "_m_s2"
                               : p == "mag_offset_" ? "_uT"
                                                    : "_m";
      keys.push_back(p + axis + unit);
    }
  for (const char* prefix : {"gyro_matrix_", "acc_matrix_", "mag_matrix_", "gyro_g_sensitivity_"})
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) {
        const std::string p = prefix;
        keys.push_back(p + std::to_string(i) + std::to_string(j) +
                       (p == "gyro_g_sensitivity_" ? "_rad_s_per_m_s2" : ""));
      }
  for (const char* k : {"earth_field_e_uT", "earth_field_n_uT", "earth_field_u_uT", "field_norm_uT", "gyro_noise_rad_s",
                        "acc_noise_m_s2", "mag_noise_uT", "gyro_range_rad_s", "omega1_m", "omega2_m"})
    keys.push_back(k);
  return keys;
}

/// Smallest eigenvalue of the mean of d dᵀ over unit directions d (1/3 for the six faces).
double direction_spread(const std::vector<Vec3>& directions) {
  Mat3 s = Mat3::Zero();
  for (const Vec3& d : directions) s += d.normalized() * d.normalized().transpose();
  s /= static_cast<double>(directions.size());
  return Eigen::SelfAdjointEigenSolver<Mat3>(s).eigenvalues().minCoeff();
}

}  // namespace

TEST_CASE("sweep: the scenario is listed with its keys and its length follows from them", "[sim][sweep]") {
  bool listed = false;
  for (const auto& s : list_scenarios())
    if (s.name == "calibration-sweep") listed = !s.description.empty();
  CHECK(listed);
  bool has_key = false;
  for (const auto& k : list_keys("calibration-sweep"))
    if (k.name == "sweep_orientations") has_key = k.default_value == "24";
  CHECK(has_key);
  // 24 poses of 3 s with 23 turns of 1.5 s.
  const SimulationConfig c = make_config("calibration-sweep", {});
  CHECK(c.plan.duration_s == Approx(24 * 3.0 + 23 * 1.5));
  CHECK(make_config("calibration-sweep", {{"sweep_orientations", "10"}}).plan.duration_s == Approx(10 * 3.0 + 9 * 1.5));
  CHECK(make_config("calibration-sweep", {{"hold_duration_s", "2"}, {"move_duration_s", "1"}}).plan.duration_s ==
        Approx(24 * 2.0 + 23 * 1.0));
  // duration_s given: it wins (shorter cuts the sweep).
  CHECK(make_config("calibration-sweep", {{"duration_s", "20"}}).plan.duration_s == 20.0);
  CHECK_THROWS_WITH(make_config("calibration-sweep", {{"sweep_orientations", "27"}}),
                    Catch::Contains("sweep_orientations"));
  const auto out = simulate("calibration-sweep", 1, {{"duration_s", "20"}});
  CHECK(out.trial.size() == 20 * 512);
}

TEST_CASE("sweep: sensor constants equal those of the damaged-rotor flight of the same seed and preset",
          "[sim][sweep]") {
  for (const std::string preset : {"uncalibrated", "calibrated"})
    for (std::uint64_t seed : {1, 2, 3}) {
      INFO("preset " << preset << ", seed " << seed);
      const auto sweep = simulate("calibration-sweep", seed, {{"sensor_preset", preset}, {"duration_s", "5"}});
      const auto flight = simulate("damaged-rotor", seed, {{"sensor_preset", preset}, {"duration_s", "3"}});
      const auto healthy = simulate("healthy", seed, {{"sensor_preset", preset}, {"duration_s", "3"}});
      for (const auto& key : sensor_constant_keys()) {
        INFO(key);
        CHECK(truth_value(sweep, key) == truth_value(flight, key));  // bitwise
        CHECK(truth_value(sweep, key) == truth_value(healthy, key));
      }
      // No motors: no motor field, no current.
      for (const char* axis : {"x", "y", "z"}) {
        CHECK(truth_value(sweep, std::string("mag_motor_field_") + axis + "_uT") == 0.0);
        CHECK(truth_value(sweep, std::string("mag_motor_coeff_") + axis + "_uT_per_A") == 0.0);
      }
      CHECK(truth_value(sweep, "motor_current_a") == 0.0);
      // The truth file is a calibration file for this sensor.
      const Calibration cal = parse_calibration_ini(format_truth_ini(sweep, "truth"), "sweep.truth.ini");
      REQUIRE(cal.gyro);
      REQUIRE(cal.acc);
      REQUIRE(cal.mag);
      CHECK(cal.acc->offset.x() == truth_value(flight, "acc_offset_x_m_s2"));
      CHECK(cal.mag->matrix(2, 1) == truth_value(flight, "mag_matrix_21"));
      // Same sensor description as the flight.
      CHECK(sweep.trial.sensor.gyro_noise_rad_s == flight.trial.sensor.gyro_noise_rad_s);
      CHECK(sweep.trial.sensor.earth_field_enu == flight.trial.sensor.earth_field_enu);
      CHECK(sweep.trial.sensor.gravity_m_s2 == flight.trial.sensor.gravity_m_s2);
    }
  std::set<std::string> names;
  for (const auto& [k, v] : simulate("calibration-sweep", 1, {{"duration_s", "2"}}).truth_constants) {
    CHECK(std::isfinite(v));
    CHECK(names.insert(k).second);  // no duplicates
  }
}

TEST_CASE("sweep: same seed, bitwise the same recording", "[sim][sweep]") {
  const auto a = simulate("calibration-sweep", 7, {{"sensor_preset", "uncalibrated"}, {"duration_s", "30"}});
  const auto b = simulate("calibration-sweep", 7, {{"sensor_preset", "uncalibrated"}, {"duration_s", "30"}});
  REQUIRE(a.trial.size() == b.trial.size());
  CHECK(test::same_recording(a.trial, b.trial));
  CHECK(format_truth_ini(a, "x") == format_truth_ini(b, "x"));
}

TEST_CASE("sweep: ideal sensors, the gyro integrates to the truth attitude and the accelerometer reads R(q)T g",
          "[sim][sweep]") {
  const auto out = simulate("calibration-sweep", 1, {{"sensor_preset", "ideal"}});
  const Trial& trial = out.trial;
  REQUIRE(trial.size() == static_cast<std::size_t>(std::llround(106.5 * 512)));
  const double g = trial.sensor.gravity_m_s2;
  // Trapezoidal integration of the body rate from the first truth attitude. Each turn is
  // about a body-fixed axis, so the increments commute and the error is that of the
  // trapezoidal rule on the angle: inside a turn (Δt²/12)·|ω̇| ≤ 3.2e-7 · 2.6 rad/s² ≈ 1e-6
  // rad; over a whole rest-to-rest turn (ω̇ = 0 at both ends) it is O(Δt⁴), so at the rest
  // poses the integrated attitude is the truth to rounding.
  Quat q = trial.truth.front();
  double worst = 0.0, worst_at_rest = 0.0;
  for (std::size_t k = 1; k < trial.size(); ++k) {
    const double dt = trial.samples[k].t - trial.samples[k - 1].t;
    q = quat_multiply(q, quat_exp(0.5 * (trial.samples[k - 1].gyr + trial.samples[k].gyr) * dt)).normalized();
    const double e = rotation_angle(quat_multiply(quat_conjugate(trial.truth[k]), q));
    worst = std::max(worst, e);
    if (out.angular_rate_rad_s[k].isZero()) worst_at_rest = std::max(worst_at_rest, e);
  }
  CHECK(worst < 3e-6);
  CHECK(worst_at_rest < 1e-9);
  // Specific force at the IMU (the fixed point of the rotation): R(q)ᵀ [0, 0, g].
  double acc_error = 0.0, gyro_error = 0.0, mag_error = 0.0;
  std::size_t fresh = 0;
  for (std::size_t k = 0; k < trial.size(); ++k) {
    const Vec3 expected = rotate_earth_to_body(trial.truth[k], Vec3(0.0, 0.0, g));
    acc_error = std::max(acc_error, (trial.samples[k].acc - expected).norm());
    gyro_error = std::max(gyro_error, (trial.samples[k].gyr - out.angular_rate_rad_s[k]).norm());
    if (trial.samples[k].mag_fresh) {
      ++fresh;
      // Sampled at its own instant (≤ 1/512 s before this sample): within the rotation of
      // one IMU step of the field seen now.
      const Vec3 now = rotate_earth_to_body(trial.truth[k], trial.sensor.earth_field_enu);
      const double rate = out.angular_rate_rad_s[k].norm() + (k > 0 ? out.angular_rate_rad_s[k - 1].norm() : 0.0);
      mag_error = std::max(mag_error, (trial.samples[k].mag - now).norm() / (now.norm() * (rate / 512.0 + 1e-12)));
    }
  }
  CHECK(acc_error < 1e-12);
  CHECK(gyro_error == 0.0);
  CHECK(mag_error <= 1.0);
  CHECK(fresh == static_cast<std::size_t>(std::ceil(106.5 * 100)));
  // Rest to rest: every pose is reached with zero rate; the rate peaks inside the turns.
  const CalibrationSweep sweep(make_config("calibration-sweep", {}).plan);
  REQUIRE(sweep.poses().size() == 24);
  for (std::size_t i = 0; i < sweep.poses().size(); ++i) {
    const double t0 = sweep.hold_start_s(i);
    for (double t : {t0, t0 + 1.5, t0 + 3.0}) {
      const SweepMotion m = sweep.at(t);
      CHECK(m.rate_rad_s.norm() < 1e-12);
      CHECK(rotation_angle(quat_multiply(quat_conjugate(m.attitude), sweep.poses()[i])) < 1e-9);
    }
  }
  CHECK(truth_value(out, "sweep_max_rate_rad_s") < 1000.0 * kRadPerDeg);  // far inside the gyro range
  CHECK(truth_value(out, "max_tilt_deg") == Approx(180.0));               // upside down once
}

TEST_CASE("sweep: the rest poses spread gravity and the earth field over the sphere", "[sim][sweep]") {
  const auto out = simulate("calibration-sweep", 2, {{"sensor_preset", "ideal"}});
  const CalibrationSweep sweep(make_config("calibration-sweep", {}).plan);
  std::vector<Vec3> up, field;
  std::set<std::string> distinct;
  for (const Quat& q : sweep.poses()) {
    up.push_back(rotate_earth_to_body(q, Vec3::UnitZ()));
    field.push_back(rotate_earth_to_body(q, out.trial.sensor.earth_field_enu));
    const Vec3 u = up.back();
    char key[64];
    std::snprintf(key, sizeof key, "%.3f %.3f %.3f", u.x() + 0.0, u.y() + 0.0, u.z() + 0.0);
    distinct.insert(key);
  }
  CHECK(distinct.size() == 24);           // 24 different gravity directions in body axes
  CHECK(direction_spread(up) > 0.25);     // all three axes (six faces alone: 1/3)
  CHECK(direction_spread(field) > 0.25);  // the field too, not only one plane
  // Headings vary with the pose (golden-angle steps), so the field in body axes visits
  // every octant of the sphere, not only the cone around the gravity directions.
  std::set<int> octants;
  for (const Vec3& b : field) octants.insert((b.x() > 0) + 2 * (b.y() > 0) + 4 * (b.z() > 0));
  CHECK(octants.size() == 8);
  std::set<int> yaw_octants;
  for (const Quat& q : sweep.poses())
    yaw_octants.insert(static_cast<int>(std::floor((euler_from_quat(q).yaw + kPi) / (kPi / 4))));
  CHECK(yaw_octants.size() >= 6);
}

TEST_CASE("sweep: rest segments, one per pose", "[sim][sweep][identification]") {
  for (const std::string preset : {"uncalibrated", "calibrated"})
    for (std::uint64_t seed : {1, 2, 3, 6}) {
      INFO("preset " << preset << ", seed " << seed);
      const auto out = simulate("calibration-sweep", seed, {{"sensor_preset", preset}});
      const auto rest = identification::detect_rest_segments(out.trial);
      // One per pose. Seed 6 (uncalibrated) has a pose whose raw field norm is 10 µT (the hard
      // iron nearly cancels the 49 µT field): it needs the field-norm scale of the
      // magnetometer's stillness test (identification/src/common.cpp).
      CHECK(rest.size() == 24);
      for (const auto& seg : rest) CHECK(seg.size() >= 2 * 512);  // ≥ 2 s of the 3 s hold
    }
}
