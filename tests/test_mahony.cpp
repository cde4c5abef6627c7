// The Mahony explicit complementary filter (filters/mahony.hpp): the innovation's sign and
// heading-only magnetometer term, the integral (bias) term, the gravity-only form and a
// BROAD regression. The scenarios every filter runs (wrong start, bias, turn, disturbance,
// no magnetometer) are in test_filter_scenarios.cpp.
#include <catch2/catch.hpp>

#include <algorithm>

#include "afckf/core/io.hpp"
#include "afckf/core/metrics.hpp"
#include "afckf/core/runner.hpp"
#include "afckf/core/synthetic.hpp"
#include "afckf/filters/builtin.hpp"
#include "afckf/filters/mahony.hpp"
#include "broad_regression.hpp"
#include "test_support.hpp"

using namespace afckf;

namespace {

const Vec3 kFieldEnu(0.0, 20.0, -44.0);   // µT, ENU
const Vec3 kGravityEnu(0.0, 0.0, -9.81);  // m/s², ENU (gravity points down)

std::vector<Quat> run(Mahony& f, const Trial& t, const Quat& q0) { return run_estimator(f, t, q0); }

double max_total_error_deg(const Trial& t, const std::vector<Quat>& est, double from_s, double to_s) {
  double worst = 0.0;
  for (std::size_t i = 0; i < t.size(); ++i)
    if (t.samples[i].t >= from_s && t.samples[i].t <= to_s)
      worst = std::max(worst, broad_errors(est[i], t.truth[i]).total);
  return worst * kDegPerRad;
}

SyntheticOptions base_options(double duration_s) {
  SyntheticOptions o;
  o.duration_s = duration_s;
  o.rate_hz = 200;
  o.gravity_enu_m_s2 = kGravityEnu;
  o.earth_field_enu_uT = kFieldEnu;
  return o;
}

}  // namespace

TEST_CASE("mahony: the innovation vanishes at the truth and points back towards it", "[mahony]") {
  NormalSource n(5);
  for (int trial = 0; trial < 50; ++trial) {
    const Quat truth = quat_exp(n.vec3(1.5));
    const Vec3 acc_unit = rotate_earth_to_body(truth, -kGravityEnu).normalized();
    const Vec3 mag = rotate_earth_to_body(truth, kFieldEnu);
    CHECK(mahony_innovation(truth, acc_unit, mag, true, 1.0, 1.0).norm() < 1e-12);
    // Estimate = truth ⊗ exp(δ), δ a body-frame error of a few degrees. The correction
    // k_P ω_mes added to the body rate must oppose δ: to first order the gravity term is −δ
    // for a pure tilt error and the magnetic term is −δ for a pure heading error. (The
    // magnetic term also reacts to a tilt error, by about tan(dip) times it about the
    // vertical: the field is projected on the estimated horizontal plane.)
    const Vec3 up_body = rotate_earth_to_body(truth, Vec3::UnitZ());
    const Vec3 raw = n.vec3(0.05);
    const Vec3 tilt = raw - raw.dot(up_body) * up_body;
    const Vec3 heading = raw.dot(up_body) * up_body;
    const Vec3 w_tilt = mahony_innovation(quat_multiply(truth, quat_exp(tilt)), acc_unit, mag, false, 1.0, 1.0);
    CHECK((w_tilt + tilt).norm() < 0.05 * tilt.norm());
    const Vec3 w_heading = mahony_innovation(quat_multiply(truth, quat_exp(heading)), acc_unit, mag, true, 1.0, 1.0);
    CHECK((w_heading + heading).norm() < 0.05 * heading.norm());
    // For a mixed error the gravity term alone always reduces the tilt error.
    const Quat estimate = quat_multiply(truth, quat_exp(raw));
    const Vec3 w = mahony_innovation(estimate, acc_unit, mag, false, 1.0, 1.0);
    const Quat stepped = quat_multiply(estimate, quat_exp(0.1 * w));
    CHECK(broad_errors(stepped, truth).inclination < broad_errors(estimate, truth).inclination);
  }
}

TEST_CASE("mahony: the magnetometer term corrects heading only, whatever the tilt", "[mahony]") {
  NormalSource n(9);
  for (int trial = 0; trial < 50; ++trial) {
    const Quat estimate = quat_exp(n.vec3(1.0));
    // A measurement consistent in tilt but off in heading by 20°, or a disturbed field
    // with a different dip: the magnetic part of ω_mes must lie along the estimated vertical.
    const Quat truth = quat_multiply(quat_exp(Vec3(0, 0, 20 * kRadPerDeg)), estimate);
    const Vec3 acc_unit = rotate_earth_to_body(estimate, -kGravityEnu).normalized();
    for (const Vec3& field : {kFieldEnu, Vec3(15.0, 5.0, -60.0)}) {
      const Vec3 mag = rotate_earth_to_body(truth, field);
      const Vec3 mag_part = mahony_innovation(estimate, acc_unit, mag, true, 0.0, 1.0);
      const Vec3 up_body = rotate_earth_to_body(estimate, Vec3::UnitZ());
      CHECK(mag_part.norm() > 0.1);
      CHECK((mag_part - mag_part.dot(up_body) * up_body).norm() < 1e-12);
      CHECK(mahony_innovation(estimate, acc_unit, mag, true, 1.0, 1.0).isApprox(mag_part, 1e-12));
    }
    // Without a magnetometer, or with one pointing straight up, there is no heading term.
    CHECK(mahony_innovation(estimate, acc_unit, Vec3::Zero(), true, 1.0, 1.0).norm() < 1e-12);
    CHECK(mahony_innovation(estimate, acc_unit, acc_unit * 40.0, true, 1.0, 1.0).norm() < 1e-12);
  }
}

TEST_CASE("mahony: the integral term learns a constant 1 deg/s gyro bias, without it the bias stays as an error",
          "[mahony]") {
  SyntheticOptions o = base_options(60.0);
  o.initial_attitude = quat_from_euler(0.1, 0.2, 1.0);
  o.body_rate_rad_s = [](double t) { return Vec3(0.2 * std::sin(0.3 * t), 0.15 * std::cos(0.2 * t), 0.1); };
  const Vec3 bias = Vec3(0.6, -0.48, 0.64) * kRadPerDeg;  // |bias| = 1 °/s
  o.gyro_bias_rad_s = bias;
  o.gyro_noise_rad_s = 0.003;
  o.acc_noise_m_s2 = 0.05;
  o.mag_noise_uT = 0.3;
  const Trial t = make_synthetic_trial(o);
  Mahony f(MahonyParams{}, t.sensor);
  f.reset(t.truth.front());
  double worst_late_bias_error = 0.0;
  for (std::size_t i = 0; i < t.size(); ++i) {
    f.update(t.samples[i]);
    if (t.samples[i].t >= 30.0)
      worst_late_bias_error = std::max(worst_late_bias_error, (f.gyro_bias_rad_s() - bias).norm());
  }
  CHECK(worst_late_bias_error * kDegPerRad < 0.1);  // of 1 °/s

  // Without the integral term the bias stays in the estimate as a steady error of about
  // |b| / k_P = 1° (the proportional correction has to cancel it).
  MahonyParams p_only;
  p_only.k_i = 0.0;
  Mahony g(p_only, t.sensor);
  const auto est = run(g, t, t.truth.front());
  CHECK(g.gyro_bias_rad_s().norm() == 0.0);
  CHECK(max_total_error_deg(t, est, 30.0, 60.0) > 0.5);
}

TEST_CASE("mahony: gravity-only leaves the heading alone, a magnetometer on every 10th sample corrects it",
          "[mahony]") {
  // That held or missing readings are ignored, and the 6D tilt accuracy, are checked for
  // every filter in test_filter_scenarios.cpp.
  SyntheticOptions o = base_options(20.0);
  o.body_rate_rad_s = [](double t) { return Vec3(0.3 * std::sin(t), 0.2 * std::cos(0.7 * t), 0.4); };
  o.gyro_noise_rad_s = 0.003;
  o.acc_noise_m_s2 = 0.05;
  const Trial six = without_magnetometer(make_synthetic_trial(o));
  const Quat q0 = quat_multiply(six.truth.front(), quat_exp(Vec3(0.2, -0.1, 0.3)));
  Mahony f(MahonyParams{}, six.sensor);
  CHECK(broad_errors(run(f, six, q0).back(), six.truth.back()).heading * kDegPerRad > 10.0);
  // Its loop gain is a tenth: only one step in ten carries the magnetic term.
  o.mag_every = 10;
  o.duration_s = 60.0;
  const Trial slow_mag = make_synthetic_trial(o);
  Mahony g(MahonyParams{}, slow_mag.sensor);
  CHECK(broad_errors(run(g, slow_mag, q0).back(), slow_mag.truth.back()).total * kDegPerRad < 1.0);
}

TEST_CASE("mahony: BROAD regression with default parameters", "[mahony][broad]") {
  // Its trials, their total / heading / inclination RMSE measured to 4 decimals with the command
  // that gave them, and the two-sided band (0.005 deg) with the reason for it:
  // tests/data/regression_numbers.json, "broad_regression".
  test::check_broad_regression("mahony");
}
