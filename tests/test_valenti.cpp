// `valenti` (Valenti, Dryanovski, Xiao 2015): the algebraic delta quaternions, the gain law,
// the frame conversion, the bias estimator, and the filter on synthetic trials and BROAD.
// The scenarios every filter runs (wrong start, bias, turn, disturbance, no magnetometer)
// are in test_filter_scenarios.cpp.
#include <catch2/catch.hpp>

#include <cmath>
#include <random>

#include "afckf/core/io.hpp"
#include "afckf/core/metrics.hpp"
#include "afckf/core/runner.hpp"
#include "afckf/core/synthetic.hpp"
#include "afckf/filters/builtin.hpp"
#include "afckf/filters/valenti.hpp"
#include "broad_regression.hpp"
#include "test_support.hpp"

using namespace afckf;

namespace {

const Vec3 kField(0.0, 20.0, -44.0);  // µT, ENU: north and down, 65.6° dip

SyntheticOptions base_options(double duration_s, double rate_hz = 100.0) {
  SyntheticOptions o;
  o.duration_s = duration_s;
  o.rate_hz = rate_hz;
  o.gravity_enu_m_s2 = Vec3(0, 0, -9.81);
  o.earth_field_enu_uT = kField;
  return o;
}

struct RunResult {
  std::vector<Quat> estimates;
  std::vector<double> acc_gain;
  Vec3 final_bias = Vec3::Zero();
};

RunResult run_valenti(const Trial& trial, const Quat& q0, const ValentiParams& params = {}) {
  Valenti filter(params, trial.sensor);
  filter.reset(q0);
  RunResult r;
  for (const auto& s : trial.samples) {
    filter.update(s);
    r.estimates.push_back(filter.attitude());
    r.acc_gain.push_back(filter.current_acc_gain());
  }
  r.final_bias = filter.gyro_bias_rad_s();
  return r;
}

double max_error_deg(const Trial& t, const std::vector<Quat>& est, double from_s,
                     double BroadErrors::*which = &BroadErrors::total) {
  double worst = 0.0;
  for (std::size_t i = 0; i < t.size(); ++i)
    if (t.samples[i].t >= from_s) worst = std::max(worst, broad_errors(est[i], t.truth[i]).*which * kDegPerRad);
  return worst;
}

Vec3 random_unit(std::mt19937_64& rng) {
  std::normal_distribution<double> n;
  Vec3 v(n(rng), n(rng), n(rng));
  return v.normalized();
}

}  // namespace

TEST_CASE("valenti: the accelerometer delta quaternion is the shortest arc from e_z to gravity, both hemispheres",
          "[valenti]") {
  std::mt19937_64 rng(42);
  int lower = 0;
  for (int i = 0; i < 2000; ++i) {
    const Vec3 g = random_unit(rng);
    if (g.z() < 0) ++lower;
    const Quat dq = valenti_acc_delta_quaternion(g);
    CHECK(std::abs(dq.norm() - 1.0) < 1e-12);
    CHECK(dq.w() >= 0.0);
    CHECK(std::abs(dq.z()) < 1e-12);  // eq. 47: no turn about the vertical, so no heading change
    // Paper convention R(Δq) e_z = g, i.e. Δq ⊗ e_z ⊗ Δq* = g.
    CHECK((rotate_body_to_earth(dq, Vec3::UnitZ()) - g).norm() < 1e-12);
    // Eq. 25 (both branches) also maps e_z onto the direction; its a_z < 0 form turns about z.
    const Quat q_acc = valenti_acc_quaternion(g);
    CHECK((rotate_body_to_earth(q_acc, Vec3::UnitZ()) - g).norm() < 1e-12);
  }
  CHECK(lower > 800);  // the lower hemisphere is exercised
  // The exact antipode, singular for eq. 47, is a half turn about a horizontal axis.
  const Quat flip = valenti_acc_delta_quaternion(-Vec3::UnitZ());
  CHECK((rotate_body_to_earth(flip, Vec3::UnitZ()) + Vec3::UnitZ()).norm() < 1e-12);
  CHECK(std::abs(flip.z()) == 0.0);
  CHECK((rotate_body_to_earth(valenti_acc_quaternion(-Vec3::UnitZ()), Vec3::UnitZ()) + Vec3::UnitZ()).norm() < 1e-12);
}

TEST_CASE("valenti: the algebraic solution (eqs. 25-36) recovers any attitude, upside down included", "[valenti]") {
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(-kPi, kPi);
  int upside_down = 0;
  for (int i = 0; i < 1000; ++i) {
    const Quat truth = quat_from_euler(u(rng), 0.5 * u(rng), u(rng));  // body → ENU
    const Vec3 acc = rotate_earth_to_body(truth, Vec3(0, 0, 9.81));
    const Vec3 mag = rotate_earth_to_body(truth, kField);
    if (acc.z() < 0) ++upside_down;
    const Quat global_in_local = valenti_algebraic_attitude(acc, mag);
    // Paper frame G is magnetic NWU (field north, no declination here): convert once.
    const Quat estimate = attitude_nwu_to_enu(quat_conjugate(global_in_local));
    CHECK(rotation_angle(quat_multiply(estimate, quat_conjugate(truth))) < 1e-9);
  }
  CHECK(upside_down > 300);
}

TEST_CASE("valenti: the magnetometer delta quaternion turns about z only and brings l to the x-z half-plane",
          "[valenti]") {
  std::mt19937_64 rng(7);
  for (int i = 0; i < 2000; ++i) {
    const Vec3 l = 40.0 * random_unit(rng);
    const Quat dq = valenti_mag_delta_quaternion(l);
    CHECK(std::abs(dq.norm() - 1.0) < 1e-12);
    CHECK(std::abs(dq.x()) + std::abs(dq.y()) < 1e-15);
    // R(Δq)ᵀ l = [√Γ, 0, l_z] (eqs. 28, 58).
    const Vec3 aligned = rotate_earth_to_body(dq, l);
    CHECK(std::abs(aligned.y()) < 1e-10);
    CHECK(aligned.x() == Approx(std::hypot(l.x(), l.y())).margin(1e-10));
    CHECK(aligned.z() == Approx(l.z()).margin(1e-10));
  }
  // l_x < 0, l_y = 0 (singular for eq. 58 alone): a half turn.
  const Quat half = valenti_mag_delta_quaternion(Vec3(-20, 0, -44));
  CHECK(rotation_angle(half) == Approx(kPi).margin(1e-12));
  // A vertical field carries no heading.
  CHECK(rotation_angle(valenti_mag_delta_quaternion(Vec3(0, 0, -44))) == 0.0);
}

TEST_CASE("valenti: LERP and SLERP towards the identity scale the correction angle", "[valenti]") {
  const Quat small = quat_exp(Vec3(0.1, -0.05, 0.0));  // w ≈ 0.9984 > ε: LERP
  const Quat large = quat_exp(Vec3(1.5, 0.7, 0.0));    // w ≈ 0.66 < ε: SLERP
  for (const Quat& dq : {small, large}) {
    CHECK(rotation_angle(valenti_scale_delta(dq, 0.0, 0.9)) < 1e-12);
    CHECK(rotation_angle(quat_multiply(quat_conjugate(valenti_scale_delta(dq, 1.0, 0.9)), dq)) < 1e-12);
  }
  // SLERP is exact: gain 0.25 gives a quarter of the angle about the same axis.
  const Quat quarter = valenti_scale_delta(large, 0.25, 0.9);
  CHECK((quat_log(quarter) - 0.25 * quat_log(large)).norm() < 1e-12);
  // LERP is first-order accurate for small corrections.
  const Quat lerp = valenti_scale_delta(small, 0.25, 0.9);
  CHECK((quat_log(lerp) - 0.25 * quat_log(small)).norm() < 1e-4);
  // −Δq is the same rotation: the short arc is taken.
  const Quat negated(-large.w(), -large.x(), -large.y(), -large.z());
  CHECK((quat_log(valenti_scale_delta(negated, 0.25, 0.9)) - 0.25 * quat_log(large)).norm() < 1e-12);
}

TEST_CASE("valenti: adaptive gain law of eqs. 60-61", "[valenti]") {
  CHECK(valenti_magnitude_error(9.81 * 1.3, 9.81) == Approx(0.3));
  CHECK(valenti_magnitude_error(9.81 * 0.85, 9.81) == Approx(0.15));
  CHECK(valenti_gain_factor(0.0, 0.1, 0.2) == 1.0);
  CHECK(valenti_gain_factor(0.1, 0.1, 0.2) == 1.0);
  CHECK(valenti_gain_factor(0.15, 0.1, 0.2) == Approx(0.5));
  CHECK(valenti_gain_factor(0.175, 0.1, 0.2) == Approx(0.25));
  CHECK(valenti_gain_factor(0.2, 0.1, 0.2) == 0.0);
  CHECK(valenti_gain_factor(0.3, 0.1, 0.2) == 0.0);
  // Pinned reading of the printed eq. 61 (denominator t1): the linear piece is
  // (t2 − e)/(t2 − t1), which differs from (t2 − e)/t1 once t2 ≠ 2·t1.
  CHECK(valenti_gain_factor(0.2, 0.1, 0.4) == Approx(2.0 / 3.0));
  CHECK(valenti_gain_factor(std::nan(""), 0.1, 0.2) == 0.0);
}

TEST_CASE("valenti: reset and attitude convert the paper's frame exactly once (round trip, with declination)",
          "[valenti]") {
  for (const Vec3& field : {kField, Vec3(8.0, 18.0, -44.0), Vec3::Zero().eval()}) {
    SensorDescription sensor;
    sensor.earth_field_enu = field;
    Valenti filter(ValentiParams{}, sensor);
    for (const Quat& q0 : {Quat::Identity(), quat_from_euler(0.3, -0.4, 2.5), quat_from_euler(3.0, 1.2, -2.0)}) {
      filter.reset(q0);
      CHECK(rotation_angle(quat_multiply(filter.attitude(), quat_conjugate(q0))) < 1e-12);
    }
  }
  // At rest, level, facing north with an ideal field: the identity is a fixed point (a wrong
  // frame conversion would make the magnetometer correction turn it away from ENU north).
  const Trial t = make_synthetic_trial(base_options(5.0));
  const auto r = run_valenti(t, Quat::Identity());
  CHECK(max_error_deg(t, r.estimates, 0.0) < 1e-9);
  // With a declined field (15° east), "north" is magnetic north: the truth is still a fixed point.
  SyntheticOptions o = base_options(5.0);
  o.earth_field_enu_uT = Vec3(20.0 * std::sin(15 * kRadPerDeg), 20.0 * std::cos(15 * kRadPerDeg), -44.0);
  o.initial_attitude = quat_from_euler(0.1, 0.2, 1.0);
  const Trial td = make_synthetic_trial(o);
  CHECK(max_error_deg(td, run_valenti(td, o.initial_attitude).estimates, 0.0) < 1e-6);
}

TEST_CASE("valenti: converges from a start upside down (the lower-hemisphere branch of eq. 25)", "[valenti]") {
  SyntheticOptions o = base_options(30.0);
  o.initial_attitude = quat_from_euler(0.2, -0.3, 1.0);
  o.gyro_noise_rad_s = 0.002;
  o.acc_noise_m_s2 = 0.02;
  o.mag_noise_uT = 0.2;
  const Trial t = make_synthetic_trial(o);
  const Quat upside_down = quat_multiply(quat_exp(Vec3(kPi * 0.9, 0, 0)), o.initial_attitude);
  CHECK(max_error_deg(t, run_valenti(t, upside_down).estimates, 20.0) < 1.0);
}

TEST_CASE("valenti: estimates a constant 1 deg/s gyro bias in steady state, without it the bias stays as an error",
          "[valenti]") {
  SyntheticOptions o = base_options(60.0);
  const Vec3 bias = kRadPerDeg * Vec3(1.0, -1.0, 1.0);
  o.gyro_bias_rad_s = bias;
  o.gyro_noise_rad_s = 0.001;
  o.acc_noise_m_s2 = 0.02;
  o.mag_noise_uT = 0.2;
  o.initial_attitude = quat_from_euler(0.1, 0.05, -0.7);
  // At rest for 20 s, then a slow wobble (the bias estimator freezes while moving).
  o.body_rate_rad_s = [](double t) {
    return t < 20.0 ? Vec3::Zero().eval() : Vec3(0.3 * std::sin(0.5 * t), 0.2 * std::cos(0.4 * t), 0.4);
  };
  const Trial t = make_synthetic_trial(o);
  const auto with_bias = run_valenti(t, o.initial_attitude);
  CHECK((with_bias.final_bias - bias).norm() * kDegPerRad < 0.05);
  // Without bias estimation the same trial carries the bias as a steady error.
  ValentiParams off;
  off.bias_estimation = 0;
  const auto without = run_valenti(t, o.initial_attitude, off);
  CHECK(without.final_bias.norm() == 0.0);
  CHECK(max_error_deg(t, without.estimates, 5.0) > 1.0);
}

TEST_CASE("valenti: the accelerometer gain drops under acceleration (|a| = 1.3 g and 1.15 g)", "[valenti]") {
  SyntheticOptions o = base_options(12.0);
  // Extra specific force along up: |a| = 1.3 g for 4..6 s, 1.15 g for 8..10 s.
  o.linear_acc_enu_m_s2 = [](double t) {
    if (t >= 4.0 && t < 6.0) return Vec3(0, 0, 0.3 * 9.81);
    if (t >= 8.0 && t < 10.0) return Vec3(0, 0, 0.15 * 9.81);
    return Vec3::Zero().eval();
  };
  const Trial t = make_synthetic_trial(o);
  const auto r = run_valenti(t, o.initial_attitude);
  const ValentiParams defaults;
  auto gain_at = [&](double time) { return r.acc_gain[static_cast<std::size_t>(time * 100.0)]; };
  CHECK(gain_at(2.0) == Approx(defaults.acc_gain));
  CHECK(gain_at(5.0) == 0.0);
  CHECK(gain_at(9.0) == Approx(0.5 * defaults.acc_gain));
  CHECK(gain_at(11.0) == Approx(defaults.acc_gain));
  ValentiParams fixed;
  fixed.adaptive_gain = 0;
  CHECK(run_valenti(t, o.initial_attitude, fixed).acc_gain[500] == Approx(defaults.acc_gain));
}

TEST_CASE("valenti: a horizontal acceleration does not pull the tilt while the gain is off", "[valenti]") {
  SyntheticOptions o = base_options(10.0);
  // 0.8 g east for 2 s: |a| = 1.29 g, direction 39° off the vertical.
  o.linear_acc_enu_m_s2 = [](double t) { return (t >= 3.0 && t < 5.0) ? Vec3(0.8 * 9.81, 0, 0) : Vec3::Zero().eval(); };
  const Trial t = make_synthetic_trial(o);
  CHECK(max_error_deg(t, run_valenti(t, o.initial_attitude).estimates, 0.0, &BroadErrors::inclination) < 1e-6);
  ValentiParams fixed;
  fixed.adaptive_gain = 0;
  CHECK(max_error_deg(t, run_valenti(t, o.initial_attitude, fixed).estimates, 0.0, &BroadErrors::inclination) > 20.0);
}

TEST_CASE("valenti: a magnetic disturbance changes heading only, never the tilt", "[valenti]") {
  SyntheticOptions o = base_options(20.0);
  o.initial_attitude = quat_from_euler(0.3, -0.2, 0.5);
  // A strong disturbance with vertical and horizontal parts from 5 s on.
  o.mag_disturbance_enu = [](double t) { return t >= 5.0 ? Vec3(30.0, -10.0, 40.0) : Vec3::Zero().eval(); };
  const Trial t = make_synthetic_trial(o);
  const auto r = run_valenti(t, o.initial_attitude);
  CHECK(max_error_deg(t, r.estimates, 0.0, &BroadErrors::inclination) < 1e-4);  // rounding only
  CHECK(max_error_deg(t, r.estimates, 0.0, &BroadErrors::heading) > 10.0);      // it does follow in heading
}

TEST_CASE("valenti: BROAD regression on three trials with default parameters", "[valenti][broad]") {
  // Its trials, their total / heading / inclination RMSE measured to 4 decimals with the command
  // that gave them, and the two-sided band (0.005 deg) with the reason for it:
  // tests/data/regression_numbers.json, "broad_regression".
  test::check_broad_regression("valenti");
}
