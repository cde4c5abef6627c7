// The simulator's "handheld" scenario (sim/src/handheld.cpp): an IMU moved by hand, BROAD-like,
// with still periods and optional magnets. Kinematic: the truth is checked against second
// methods (integrating the gyro, differencing the position, the dipole's closed form).
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <string>

#include "afckf/core/metrics.hpp"
#include "afckf/core/runner.hpp"
#include "afckf/filters/builtin.hpp"
#include "afckf/sim/simulator.hpp"
#include "common/trial_source.hpp"
#include "test_support.hpp"

using namespace afckf;
using namespace afckf::sim;

namespace {

std::string key_default(const std::string& scenario, const std::string& key) {
  for (const auto& k : list_keys(scenario))
    if (k.name == key) return k.default_value;
  FAIL("no key " << key);
  return "";
}

/// q̇ = ½ q ⊗ (0, ω) over one step h by classical RK4, the rate at the step's start, middle
/// and end given.
Quat rk4_step(const Quat& q, const Vec3& w0, const Vec3& w_mid, const Vec3& w1, double h) {
  auto f = [](const Quat& p, const Vec3& w) {
    const Quat d = quat_multiply(p, quat_pure(w));
    return Vec4(0.5 * to_wxyz(d));
  };
  const Vec4 y = to_wxyz(q);
  const Vec4 k1 = f(q, w0);
  const Vec4 k2 = f(from_wxyz(y + 0.5 * h * k1), w_mid);
  const Vec4 k3 = f(from_wxyz(y + 0.5 * h * k2), w_mid);
  const Vec4 k4 = f(from_wxyz(y + h * k3), w1);
  return from_wxyz(y + h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)).normalized();
}

double angle_between(const Quat& a, const Quat& b) { return rotation_angle(quat_multiply(quat_conjugate(a), b)); }

}  // namespace

TEST_CASE("handheld: listed with BROAD's rates and range, which a sensor preset keeps, others unchanged",
          "[sim][handheld]") {
  bool listed = false;
  for (const auto& s : list_scenarios())
    if (s.name == "handheld") listed = !s.description.empty();
  CHECK(listed);
  CHECK(key_default("handheld", "imu_rate_hz") == "286");
  CHECK(key_default("handheld", "mag_rate_hz") == "286");
  CHECK(key_default("handheld", "gyro_range_deg_s") == "2000");
  CHECK(key_default("handheld", "duration_s") == "90");
  CHECK(key_default("handheld", "handheld_rate_rms_rad_s") == "3");
  CHECK(key_default("handheld", "handheld_acc_rms_m_s2") == "3");
  CHECK(key_default("handheld", "stationary_magnet_distance_m") == "0");
  CHECK(key_default("handheld", "attached_magnet_distance_m") == "0");
  // The flights keep theirs.
  CHECK(key_default("damaged-rotor", "imu_rate_hz") == "512");
  CHECK(key_default("damaged-rotor", "gyro_range_deg_s") == "1000");
  // Every key of the scenario is documented: a unit and a meaning.
  for (const auto& k : list_keys("handheld")) {
    INFO(k.name);
    CHECK(!k.unit.empty());
    CHECK(!k.meaning.empty());
  }
  for (const std::string preset : {"ideal", "uncalibrated", "calibrated"}) {
    const SimulationConfig c = make_config("handheld", {{"sensor_preset", preset}});
    CHECK(c.sensors.imu_rate_hz == 286.0);
    CHECK(c.sensors.mag_rate_hz == 286.0);
    CHECK(c.sensors.gyro.range_rad_s == Approx(2000.0 * kRadPerDeg));
  }
  // A key given after the preset still wins.
  CHECK(make_config("handheld", {{"sensor_preset", "ideal"}, {"imu_rate_hz", "100"}, {"mag_rate_hz", "50"}})
            .sensors.imu_rate_hz == 100.0);
  const auto out = simulate("handheld", 1, {{"duration_s", "10"}});
  CHECK(out.trial.size() == 2860);
  CHECK(out.trial.sensor.imu_rate_hz == 286.0);
  CHECK(out.trial.source == "sim:handheld");
}

TEST_CASE("handheld: bad keys are refused naming them", "[sim][handheld]") {
  CHECK_THROWS_WITH(make_config("handheld", {{"handheld_rest_every_s", "4"}}),
                    Catch::Contains("handheld_rest_every_s"));
  CHECK_THROWS_WITH(make_config("handheld", {{"handheld_rest_s", "29"}}), Catch::Contains("handheld_rest_s"));
  CHECK_THROWS_WITH(make_config("handheld", {{"handheld_rest_s", "-1"}}), Catch::Contains("handheld_rest_s"));
  CHECK_THROWS_WITH(make_config("handheld", {{"attached_magnet_distance_m", "0.001"}}),
                    Catch::Contains("attached_magnet_distance_m"));
  CHECK_THROWS_WITH(make_config("handheld", {{"stationary_magnet_distance_m", "-1"}}),
                    Catch::Contains("stationary_magnet_distance_m"));
  CHECK_THROWS_WITH(make_config("handheld", {{"handheld_freq_min_hz", "0"}}), Catch::Contains("handheld frequencies"));
  CHECK_THROWS_WITH(make_config("handheld", {{"handheld_freq_max_hz", "0.1"}}),
                    Catch::Contains("handheld frequencies"));
  CHECK_THROWS_WITH(make_config("handheld", {{"handheld_rate_rms_rad_s", "nan"}}),
                    Catch::Contains("handheld_rate_rms_rad_s"));
  CHECK_THROWS_WITH(make_config("handheld", {{"handheld_components", "0"}}), Catch::Contains("handheld_components"));
  CHECK_THROWS_WITH(make_config("handheld", {{"handheld_position_max_m", "0"}}),
                    Catch::Contains("handheld_position_max_m"));
  // The motion refuses a plan that did not go through make_config, too.
  FlightPlan plan = make_config("handheld", {}).plan;
  plan.handheld_components = 0;
  CHECK_THROWS_WITH(HandheldMotion(plan, 1), Catch::Contains("handheld_components"));
}

TEST_CASE("handheld: same seed bitwise the same, another seed, or intensity, moves only the motion",
          "[sim][handheld]") {
  const std::vector<std::pair<std::string, std::string>> keys = {{"duration_s", "20"},
                                                                 {"stationary_magnet_distance_m", "0.05"}};
  const auto a = simulate("handheld", 4, keys);
  const auto b = simulate("handheld", 4, keys);
  REQUIRE(a.trial.size() == b.trial.size());
  CHECK(test::same_recording(a.trial, b.trial));
  CHECK(format_truth_ini(a, "x") == format_truth_ini(b, "x"));
  const auto c = simulate("handheld", 5, keys);
  CHECK(c.trial.samples[1000].gyr != a.trial.samples[1000].gyr);
  // The sensor's constants are the damaged-rotor flight's of the same seed and preset (same
  // SensorSuite), whatever the motion keys.
  const auto flight = simulate("damaged-rotor", 4, {{"duration_s", "2"}});
  const auto fast = simulate("handheld", 4, {{"duration_s", "5"}, {"handheld_rate_rms_rad_s", "7"}});
  for (const char* key : {"gyro_offset_x_rad_s", "gyro_matrix_01", "acc_offset_z_m_s2", "mag_offset_y_uT",
                          "mag_matrix_22", "gyro_g_sensitivity_10_rad_s_per_m_s2"}) {
    INFO(key);
    CHECK(truth_value(a, key) == truth_value(flight, key));
    CHECK(truth_value(fast, key) == truth_value(flight, key));
  }
}

TEST_CASE(
    "handheld: ideal sensors read the exact motion: the gyro integrates to the truth, the accelerometer is "
    "the differenced position plus gravity",
    "[sim][handheld]") {
  for (std::uint64_t seed : {1, 2}) {
    INFO("seed " << seed);
    const auto out = simulate("handheld", seed, {{"sensor_preset", "ideal"}});
    const Trial& trial = out.trial;
    REQUIRE(trial.size() == 90 * 286);
    const double dt = 1.0 / 286.0;
    const double g = trial.sensor.gravity_m_s2;
    // RK4 over pairs of samples (step 2 dt, the middle sample as the midpoint rate) from the
    // first truth attitude: a second method that only shares the body-rate definition. Its
    // local error is O(h⁵) (|ω| ≤ 7 rad/s, h = 7 ms): measured 3e-8 and 7e-8 rad at worst
    // over the 90 s (seeds 1, 2); the bound leaves a factor of 14, while a sign error in one
    // rate component or in the Euler kinematics gives degrees within a second.
    Quat q = trial.truth.front();
    double worst = 0.0;
    for (std::size_t k = 0; k + 2 < trial.size(); k += 2) {
      q = rk4_step(q, trial.samples[k].gyr, trial.samples[k + 1].gyr, trial.samples[k + 2].gyr, 2.0 * dt);
      worst = std::max(worst, angle_between(q, trial.truth[k + 2]));
    }
    CHECK(worst < 1e-6);
    CHECK(worst > 0.0);  // the check ran on a moving trial
    // Accelerometer: R(q) f − g e_z is the IMU's acceleration, here against the central second
    // difference of the IMU position (ideal: no lever arm, position_m is the IMU's). The
    // difference's error is dt²/12 · |p⁗|, ≲ 1e-5 s² · (0.8 m/s² · (2π · 3 Hz)²) ≈ 3e-3 m/s²
    // for one sinusoid at the top frequency; measured 0.9e-3 and 1.0e-3 m/s² at worst. A sign
    // or frame error is metres per second squared.
    double acc_error = 0.0, acc_rms = 0.0;
    for (std::size_t k = 1; k + 1 < trial.size(); ++k) {
      const Vec3 second_difference =
          (out.position_m[k + 1] - 2.0 * out.position_m[k] + out.position_m[k - 1]) / (dt * dt);
      const Vec3 measured = rotate_body_to_earth(trial.truth[k], trial.samples[k].acc) - Vec3(0.0, 0.0, g);
      acc_error = std::max(acc_error, (measured - second_difference).norm());
      acc_rms += second_difference.squaredNorm();
    }
    CHECK(acc_error < 5e-3);
    CHECK(std::sqrt(acc_rms / static_cast<double>(trial.size())) > 1.0);  // it moved
    // The gyro reads the exact body rate (ideal: no error term at all).
    for (std::size_t k = 0; k < trial.size(); k += 97) CHECK(trial.samples[k].gyr == out.angular_rate_rad_s[k]);
    // Still periods [0, 3), [30, 33), [60, 63) s: zero rate, constant attitude, and the
    // accelerometer reads R(q)ᵀ (0, 0, g) to rounding.
    std::size_t still = 0;
    for (std::size_t k = 0; k < trial.size(); ++k) {
      const double t = trial.samples[k].t;
      if (std::fmod(t, 30.0) >= 3.0 - 1e-9) continue;
      ++still;
      CHECK(trial.samples[k].gyr.norm() == 0.0);
      const std::size_t start = static_cast<std::size_t>(std::floor(t / 30.0) * 30.0 * 286.0 + 0.5);
      CHECK(trial.truth[k].coeffs() == trial.truth[start].coeffs());
      CHECK((trial.samples[k].acc - rotate_earth_to_body(trial.truth[k], Vec3(0.0, 0.0, g))).norm() < 1e-12);
    }
    CHECK(still == 3 * 858);  // 3 s at 286 Hz, three times
    // Level at the start, heading initial_yaw_deg (30).
    const EulerZYX e = euler_from_quat(trial.truth.front());
    CHECK(std::abs(e.roll) < 1e-12);
    CHECK(std::abs(e.pitch) < 1e-12);
    CHECK(e.yaw == Approx(30.0 * kRadPerDeg));
    // Moving: all but the three rests, and the first sample of each ramp (speed s(0) = 0).
    CHECK(truth_value(out, "handheld_moving_s") == Approx(90.0 - 3 * 3.0 - 3 * dt).margin(1e-9));
  }
}

TEST_CASE("handheld: the intensity keys set the motion's RMS, and the hand stays in its box", "[sim][handheld]") {
  for (std::uint64_t seed : {1, 2, 3, 4, 5}) {
    INFO("seed " << seed);
    const auto base = simulate("handheld", seed, {{"sensor_preset", "ideal"}});
    // |ω|² = φ̇² + θ̇² + ψ̇² − 2 φ̇ ψ̇ sin θ: the key sets the sum's mean, the cross term and a
    // finite sum of five sinusoids per angle over 81 s move the realised value: measured
    // 2.90-3.01 rad/s and 2.78-3.08 m/s² over seeds 1-5. The 15 % band says the amplitudes'
    // scaling is right (a missing √3 or √2 is 40 % off).
    CHECK(truth_value(base, "handheld_rate_rms_rad_s") == Approx(3.0).epsilon(0.15));
    CHECK(truth_value(base, "handheld_acc_rms_m_s2") == Approx(3.0).epsilon(0.15));
    // The acceleration is linear in the amplitudes: twice the key, twice the RMS exactly,
    // while the position bound does not bind.
    const auto twice = simulate("handheld", seed, {{"sensor_preset", "ideal"}, {"handheld_acc_rms_m_s2", "6"}});
    if (truth_value(twice, "handheld_translation_scale_x") == 1.0 &&
        truth_value(twice, "handheld_translation_scale_y") == 1.0 &&
        truth_value(twice, "handheld_translation_scale_z") == 1.0)
      CHECK(truth_value(twice, "handheld_acc_rms_m_s2") ==
            Approx(2.0 * truth_value(base, "handheld_acc_rms_m_s2")).epsilon(1e-12));
    // Too strong for the box: the axes are scaled down and the IMU stays within ±0.25 m.
    const auto violent = simulate("handheld", seed, {{"sensor_preset", "ideal"}, {"handheld_acc_rms_m_s2", "40"}});
    CHECK(truth_value(violent, "handheld_translation_scale_x") < 1.0);
    double worst = 0.0;
    for (const Vec3& p : violent.position_m) worst = std::max(worst, (p - Vec3(0.0, 0.0, 1.0)).cwiseAbs().maxCoeff());
    CHECK(worst <= 0.25 + 1e-12);
    CHECK(worst > 0.1);
    CHECK(truth_value(violent, "handheld_acc_rms_m_s2") < 40.0);
    // No rotation: the attitude stays at its start; no translation: the accelerometer reads gravity.
    const auto still =
        simulate("handheld", seed,
                 {{"sensor_preset", "ideal"}, {"handheld_rate_rms_rad_s", "0"}, {"handheld_acc_rms_m_s2", "0"}});
    CHECK(truth_value(still, "handheld_max_rate_rad_s") == 0.0);
    CHECK(truth_value(still, "handheld_max_acc_m_s2") == 0.0);
  }
}

TEST_CASE("handheld: a stationary magnet disturbs the magnetometer near it only, as the dipole's closed form says",
          "[sim][handheld]") {
  const double d = 0.03, m = 0.01;
  const std::vector<std::pair<std::string, std::string>> ideal = {{"sensor_preset", "ideal"}, {"duration_s", "30"}};
  auto with_magnet = ideal;
  with_magnet.emplace_back("stationary_magnet_distance_m", "0.03");
  const auto clean = simulate("handheld", 3, ideal);
  const auto out = simulate("handheld", 3, with_magnet);
  const Trial& trial = out.trial;
  const Vec3 magnet(truth_value(out, "stationary_magnet_e_m"), truth_value(out, "stationary_magnet_n_m"),
                    truth_value(out, "stationary_magnet_u_m"));
  const Vec3 earth = trial.sensor.earth_field_enu;
  double closest = 1e9;
  std::size_t disturbed = 0, far = 0;
  for (std::size_t k = 0; k < trial.size(); ++k) {
    // Only the magnetometer changes.
    REQUIRE(trial.samples[k].gyr == clean.trial.samples[k].gyr);
    REQUIRE(trial.samples[k].acc == clean.trial.samples[k].acc);
    // The magnetometer runs at the IMU rate: every reading is of this instant.
    REQUIRE(trial.samples[k].mag_fresh);
    const Vec3 disturbance = rotate_body_to_earth(trial.truth[k], trial.samples[k].mag) - earth;
    const double r = (out.position_m[k] - magnet).norm();
    closest = std::min(closest, r);
    // A dipole's field is between 1 and 2 times (μ0/4π) m / r³ (beside it and on its axis).
    const double scale = 0.1 * m / (r * r * r);
    INFO("sample " << k << ", r = " << r);
    CHECK(disturbance.norm() >= scale * (1.0 - 1e-9) - 1e-9);
    CHECK(disturbance.norm() <= 2.0 * scale * (1.0 + 1e-9) + 1e-9);
    if (disturbance.norm() > 1.0) ++disturbed;
    if (r > 0.15) ++far;
  }
  // Closest approach: exactly the key's distance, east of the path, where the vertical
  // dipole's field is −(μ0/4π) m / d³ e_z = −37.04 µT, vertical.
  CHECK(closest == Approx(d).epsilon(1e-9));
  const auto k_closest =
      static_cast<std::size_t>(std::llround(truth_value(out, "stationary_magnet_closest_time_s") * 286.0));
  const Vec3 at_closest = rotate_body_to_earth(trial.truth[k_closest], trial.samples[k_closest].mag) - earth;
  CHECK(at_closest.x() == Approx(0.0).margin(1e-9));
  CHECK(at_closest.y() == Approx(0.0).margin(1e-9));
  CHECK(at_closest.z() == Approx(-0.1 * m / (d * d * d)).epsilon(1e-9));
  CHECK(truth_value(out, "stationary_magnet_max_field_uT") == Approx(0.1 * m / (d * d * d)).epsilon(1e-9));
  // Both sides of the band were exercised: strongly disturbed samples near the magnet, and
  // farther than 0.15 m (under 0.6 µT by the band) undisturbed ones.
  CHECK(disturbed > 0);
  CHECK(far > 0);
  // Without the magnet the reading is the earth field.
  for (std::size_t k = 0; k < trial.size(); k += 101)
    CHECK((rotate_body_to_earth(clean.trial.truth[k], clean.trial.samples[k].mag) - earth).norm() < 1e-9);
}

TEST_CASE("handheld: an attached magnet adds its constant body-frame field", "[sim][handheld]") {
  const auto out = simulate("handheld", 2,
                            {{"sensor_preset", "ideal"}, {"duration_s", "20"}, {"attached_magnet_distance_m", "0.02"}});
  // Beside a dipole along body z at 2 cm: −(μ0/4π) m / d³ e_z = −0.1 · 0.01 / 8e-6 = −125 µT.
  const Vec3 expected(0.0, 0.0, -125.0);
  CHECK(truth_value(out, "attached_magnet_field_z_uT") == Approx(-125.0).epsilon(1e-12));
  double worst = 0.0;
  for (std::size_t k = 0; k < out.trial.size(); ++k) {
    const Vec3 earth_body = rotate_earth_to_body(out.trial.truth[k], out.trial.sensor.earth_field_enu);
    worst = std::max(worst, (out.trial.samples[k].mag - earth_body - expected).norm());
  }
  CHECK(worst < 1e-9);
}

TEST_CASE("handheld: a consumer filter tracks the default motion, trial specs sim:handheld work", "[sim][handheld]") {
  // The evaluation path (run_filter + compute_metrics) on the default scenario, calibrated
  // sensors. VQF's inclination error measured 0.8-1.3 deg (seeds 1-3): the bound of 3 deg
  // says the accelerometer's specific force and the gyro agree with the truth under 3 m/s²
  // of motion (a frame error in either gives tens of degrees); above 0.1 deg says the
  // sensor errors are there.
  const FilterInfo& vqf = builtin_registry().get("vqf");
  for (const Trial& trial : cli::load_trial_specs({"sim:handheld:1-3"}, 1)) {
    INFO(trial.name);
    CHECK(trial.size() == 90 * 286);
    const ErrorMetrics m = compute_metrics(trial, run_filter(vqf, vqf.defaults(), trial, InitMode::kFirstSample));
    CHECK(m.inclination_rmse_deg < 3.0);
    CHECK(m.inclination_rmse_deg > 0.1);
    // Heading: the residual ±3 µT hard iron on a 19 µT horizontal field moves it by degrees.
    CHECK(m.heading_rmse_deg < 10.0);
  }
  CHECK(cli::simulated_samples({"sim:handheld:1-5"}) == 5ull * 90 * 286);
  CHECK(cli::simulated_samples({"sim:handheld:1-2:20"}) == 2ull * 20 * 286);
}

TEST_CASE("handheld: turned about a pivot, the IMU feels the centripetal acceleration of the rotation",
          "[sim][handheld]") {
  const double r = 0.25;
  const auto out = simulate(
      "handheld", 6,
      {{"sensor_preset", "ideal"}, {"duration_s", "30"}, {"handheld_pivot_m", "0.25"}, {"handheld_acc_rms_m_s2", "0"}});
  const Trial& trial = out.trial;
  const double dt = 1.0 / 286.0, g = trial.sensor.gravity_m_s2;
  // The pivot is still (no translation), so the IMU's acceleration is R (ω̇ × r + ω × (ω × r))
  // with r = (0.25, 0, 0): its body-x component is −r (ω_y² + ω_z²) exactly, from the rate
  // alone (ω̇ × r has no x component), a closed form independent of the ω̇ the simulator uses.
  double x_error = 0.0, centripetal = 0.0;
  for (std::size_t k = 0; k < trial.size(); ++k) {
    const Vec3 w = out.angular_rate_rad_s[k];
    const Vec3 linear = trial.samples[k].acc - rotate_earth_to_body(trial.truth[k], Vec3(0.0, 0.0, g));
    x_error = std::max(x_error, std::abs(linear.x() + r * (w.y() * w.y() + w.z() * w.z())));
    centripetal += r * (w.y() * w.y() + w.z() * w.z());
  }
  CHECK(x_error < 1e-12);
  // Sustained and one-sided: about r · (2/3) · 3² ≈ 1.5 m/s² on average while moving.
  CHECK(centripetal / static_cast<double>(trial.size()) > 0.5);
  // The whole acceleration, ω̇ term included, against the second difference of the IMU path
  // (ideal: no lever arm, position_m is the IMU's): measured 1.2e-3 m/s² at worst.
  double acc_error = 0.0;
  for (std::size_t k = 1; k + 1 < trial.size(); ++k) {
    const Vec3 second_difference =
        (out.position_m[k + 1] - 2.0 * out.position_m[k] + out.position_m[k - 1]) / (dt * dt);
    const Vec3 measured = rotate_body_to_earth(trial.truth[k], trial.samples[k].acc) - Vec3(0.0, 0.0, g);
    acc_error = std::max(acc_error, (measured - second_difference).norm());
  }
  CHECK(acc_error < 5e-3);
  // The IMU stays at r from the still pivot (the centre).
  for (std::size_t k = 0; k < trial.size(); k += 53)
    CHECK((out.position_m[k] - Vec3(0.0, 0.0, 1.0)).norm() == Approx(r));
  CHECK_THROWS_WITH(make_config("handheld", {{"handheld_pivot_m", "2"}}), Catch::Contains("handheld_pivot_m"));
}
