// The two reference estimators, `gyro` and `accmag`: against closed-form motions and clean
// data, and on BROAD.
#include <catch2/catch.hpp>

#include "afckf/core/io.hpp"
#include "afckf/io/trial.hpp"
#include "afckf/core/metrics.hpp"
#include "afckf/core/runner.hpp"
#include "afckf/core/synthetic.hpp"
#include "afckf/filters/builtin.hpp"
#include "regression_numbers.hpp"
#include "test_support.hpp"

using namespace afckf;

namespace {
Trial clean_rotation(bool with_mag) {
  SyntheticOptions o;
  o.duration_s = 10;
  o.with_mag = with_mag;
  o.initial_attitude = quat_from_euler(0.2, -0.1, 2.0);
  o.body_rate_rad_s = [](double t) { return Vec3(0.8 * std::sin(t), 0.6 * std::cos(1.3 * t), 1.5); };
  return make_synthetic_trial(o);
}
ErrorMetrics run(const std::string& name, const Trial& t, InitMode mode) {
  const auto& info = builtin_registry().get(name);
  return compute_metrics(t, run_filter(info, info.defaults(), t, mode));
}
}  // namespace

namespace {

/// A trial sampled from a closed-form attitude q(t) = q0 ⊗ exp(a t) ⊗ C ⊗ exp(b t) (a, b
/// rotation-rate vectors, rad/s; C a constant rotation), with the gyro reading its exact body
/// rate at each sample time: from q̇ = ½ q ⊗ ω, ω(t) = Q(t)* a Q(t) + b with Q(t) = C ⊗ exp(b t).
/// Neither the truth nor the rate comes from a step-by-step integration, so the integrator
/// under test shares no formula with them.
Trial closed_form_trial(const Quat& q0, const Vec3& a, const Quat& c, const Vec3& b, double rate_hz,
                        double duration_s) {
  Trial t;
  t.name = "closed_form";
  t.sensor.imu_rate_hz = rate_hz;
  const auto n = static_cast<std::size_t>(std::llround(duration_s * rate_hz)) + 1;
  for (std::size_t k = 0; k < n; ++k) {
    const double time = static_cast<double>(k) / rate_hz;
    const Quat q_inner = quat_multiply(c, quat_exp(b * time));
    MargSample s;
    s.t = time;
    s.gyr = rotate_earth_to_body(q_inner, a) + b;
    s.acc = Vec3(0, 0, kStandardGravity);  // unused by the gyro filter
    t.samples.push_back(s);
    t.truth.push_back(quat_multiply(quat_multiply(q0, quat_exp(a * time)), q_inner));
  }
  return t;
}

struct GyroErrors {
  double max_total_deg = 0, max_heading_deg = 0, max_inclination_deg = 0, final_heading_deg = 0;
};

/// The registered gyro filter over `trial` from its true start, worst errors over the run.
GyroErrors gyro_errors(const Trial& trial) {
  const auto& info = builtin_registry().get("gyro");
  auto estimator = info.make(info.defaults(), trial.sensor);
  const std::vector<Quat> est = run_estimator(*estimator, trial, trial.truth.front());
  GyroErrors g;
  for (std::size_t i = 0; i < est.size(); ++i) {
    const BroadErrors e = broad_errors(est[i], trial.truth[i]);
    // The total from rotation_angle (atan2), not BROAD's 2 acos|w|, which cannot resolve
    // angles below ~1e-8 rad (acos near 1); heading and inclination are BROAD's.
    const double total = rotation_angle(quat_multiply(est[i], quat_conjugate(trial.truth[i])));
    g.max_total_deg = std::max(g.max_total_deg, total * kDegPerRad);
    g.max_heading_deg = std::max(g.max_heading_deg, e.heading * kDegPerRad);
    g.max_inclination_deg = std::max(g.max_inclination_deg, e.inclination * kDegPerRad);
  }
  g.final_heading_deg = broad_errors(est.back(), trial.truth.back()).heading * kDegPerRad;
  return g;
}

}  // namespace

TEST_CASE("gyro: a constant-rate rotation about a fixed axis is integrated to round-off", "[gyro]") {
  // q(t) = q0 ⊗ exp(ω t): every step's exp(ω Δt) commutes with the others, so the exact
  // axis-angle step is exact here and only rounding remains (2001 products of unit
  // quaternions, ~1e-16 each, plus the time steps taken as stamp differences: < 1e-12 rad).
  // A first-order step (q + ½ q ω Δt, normalised) would be 0.004 deg off after 10 s at
  // |ω| = 1.5 rad/s and 200 Hz (per step tan⁻¹ vs the angle, θ³/12 with θ = 7.5 mrad); a
  // sign or order error in the product, degrees. The bound, 1e-8 deg, is far from both.
  const Vec3 omega = Vec3(0.3, -0.6, 1.3).normalized() * 1.5;
  const Trial t = closed_form_trial(quat_from_euler(0.2, -0.1, 2.0), omega, Quat::Identity(), Vec3::Zero(), 200.0, 10.0);
  const GyroErrors g = gyro_errors(t);
  INFO("max total " << g.max_total_deg << " heading " << g.max_heading_deg << " deg");
  CHECK(g.max_total_deg < 1e-8);
  CHECK(g.max_heading_deg < 1e-8);
}

TEST_CASE("gyro: on a coning motion the error is that of a first-order step, as derived", "[gyro]") {
  // Classic coning: q(t) = q0 ⊗ exp(Ω t ẑ) ⊗ exp(β x̂) ⊗ exp(−Ω t ẑ), cone half-angle β about
  // the earth's vertical of q0, at Ω = 2π rad/s; the body rate |ω| = 2Ω sin(β/2) turns
  // around the body's z at Ω, so the steps do not commute and no step scheme is exact.
  //
  // The filter steps q_k = q_{k−1} ⊗ exp(ω(t_k) Δt): the rate at the end of the step, where
  // the midpoint rule (second order) would take it at t_k − Δt/2. To first order it is the
  // midpoint rule applied to the motion shifted by h = Δt/2, started at q0: q̂(t) ≈ q0 ⊗
  // q(h)* ⊗ q(t + h). Its error, q(t + h) q(t)* ⊗ (q(h) q0*)*, is a rotation by h times the
  // earth-frame rate's change since t = 0, ω_e(t) − ω_e(0): ω_e keeps its vertical part
  // Ω(1 − cos β) and turns its horizontal part, of norm Ω sin β, about the vertical, so the
  // error is an inclination error of at most 2 h Ω sin β = Δt Ω sin β (0.62 deg at 200 Hz,
  // reached each half cone period), with no heading part. What remains is the midpoint
  // rule's own error per step, in the body frame −Δt³ (ω × ω̇ / 12 + ω̈ / 24) (the
  // non-commutativity term of the rotation vector and the rule's error in ∫ω). With
  // ω = Ω(u − ẑ), u = ẑ turned by β and then by Ω t about ẑ: ω × ω̇ = Ω³ (1 − cos β)(ẑ + u),
  // ω̈ = −Ω³ (u − cos β ẑ); in the earth frame u is the cone axis and ẑ turns around it at
  // β, so over a cycle the two average to Ω³ sin²β and −Ω³ sin²β times the axis: a heading
  // drift of Δt² Ω³ sin²β (1/12 − 1/24) per second (1.7 mdeg/s at 200 Hz; the heading is
  // the earth vertical's part, so the cone axis is the vertical here, q0 level).
  //
  // Hence the bounds, each within 1 % of the value derived (the terms left out are of
  // relative size ΩΔt ~ 3 % at their worst but average out over whole cycles; measured
  // 2026-12-22: both within 2e-5 at 200 and at 100 Hz): the worst inclination error, Δt Ω
  // sin β (a second-order integrator would give ~0, a wrong step far more), and the heading
  // error after 10 s, the drift above (1 % rejects the other sign of either term, 1/8 or 0
  // instead of 1/24). Both rates are checked, so the orders (Δt, Δt²) are too.
  const double omega = 2.0 * kPi, beta = 20.0 * kRadPerDeg, duration = 10.0;
  const Quat q0 = quat_from_euler(0.0, 0.0, -0.4);
  auto coning = [&](double rate_hz) {
    return gyro_errors(closed_form_trial(q0, Vec3(0, 0, omega), quat_exp(Vec3(beta, 0, 0)), Vec3(0, 0, -omega),
                                         rate_hz, duration));
  };
  for (const double rate_hz : {200.0, 100.0}) {
    const double dt = 1.0 / rate_hz;
    const GyroErrors g = coning(rate_hz);
    const double first_order_deg = dt * omega * std::sin(beta) * kDegPerRad;
    const double drift_deg = dt * dt * std::pow(omega, 3) * std::pow(std::sin(beta), 2) * (1.0 / 12 - 1.0 / 24) *
                             duration * kDegPerRad;
    INFO(rate_hz << " Hz: max inclination " << g.max_inclination_deg << " (derived " << first_order_deg
                 << "), final heading " << g.final_heading_deg << " (derived " << drift_deg << "), max total "
                 << g.max_total_deg << " deg");
    CHECK(g.max_inclination_deg == Approx(first_order_deg).epsilon(0.01));
    CHECK(g.final_heading_deg == Approx(drift_deg).epsilon(0.01));
    CHECK(g.max_heading_deg <= 1.05 * drift_deg);  // it grows steadily: the worst is at the end
  }
}

TEST_CASE("gyro integration drifts with an uncompensated bias, and the bias parameter removes it", "[gyro]") {
  SyntheticOptions o;
  o.duration_s = 10;
  o.gyro_bias_rad_s = Vec3(0.01, 0, 0);
  const Trial t = make_synthetic_trial(o);
  const auto& info = builtin_registry().get("gyro");
  const auto drift = compute_metrics(t, run_filter(info, info.defaults(), t, InitMode::kTruth));
  // Level at rest, 0.01 rad/s about x: a pure tilt error of 0.01·t rad, whose RMSE over
  // 0..10 s is 0.1/√3 rad = 3.3°.
  CHECK(drift.inclination_rmse_deg == Approx(0.1 / std::sqrt(3.0) * kDegPerRad).epsilon(0.01));
  ParamSet p = info.defaults();
  p.set("gyro_bias_x_rad_s", 0.01);
  CHECK(compute_metrics(t, run_filter(info, p, t, InitMode::kTruth)).total_rmse_deg < 1e-5);
}

TEST_CASE("accmag is exact on clean data, and tilt-only without magnetometer", "[accmag]") {
  CHECK(run("accmag", clean_rotation(true), InitMode::kFirstSample).total_rmse_deg < 1e-6);
  const ErrorMetrics six = run("accmag", clean_rotation(false), InitMode::kFirstSample);
  CHECK(six.inclination_rmse_deg < 1e-6);
  CHECK(six.heading_rmse_deg > 10.0);  // no heading information at all
}

TEST_CASE("gyro and accmag on two BROAD trials give the errors measured when the case was written",
          "[gyro][accmag][broad]") {
  // The reference estimators have no parameters to tune and change only with the code, so
  // their errors are pinned: accmag from the first sample, gyro from the true start (it
  // cannot find the attitude itself). The numbers, the command that measured them and the
  // reason for the band (0.005 deg, either way): tests/data/regression_numbers.json,
  // "reference_filters_broad".
  const nlohmann::json& block = test::regression_numbers().at("reference_filters_broad");
  const double band = block.at("tolerance_deg").get<double>();
  const char* stems[] = {"02_undisturbed_slow_rotation_B", "10_undisturbed_slow_translation_A"};
  if (!test::require_broad_data({stems[0], stems[1]})) return;
  ErrorMetrics acc_of[2];
  for (int k = 0; k < 2; ++k) {
    INFO(stems[k]);
    const Trial t = read_trial(test::broad_trial(stems[k]));
    for (const auto& [filter, mode] : {std::pair{"accmag", InitMode::kFirstSample}, {"gyro", InitMode::kTruth}}) {
      INFO(filter);
      const nlohmann::json& recorded = block.at(filter).at(stems[k]);
      const ErrorMetrics m = run(filter, t, mode);
      CHECK(std::abs(m.total_rmse_deg - recorded.at(0).get<double>()) <= band);
      CHECK(std::abs(m.heading_rmse_deg - recorded.at(1).get<double>()) <= band);
      CHECK(std::abs(m.inclination_rmse_deg - recorded.at(2).get<double>()) <= band);
      if (std::string(filter) == "accmag") acc_of[k] = m;
    }
  }
  // accmag takes every acceleration for gravity: the translation trial costs it three times
  // the inclination error of the rotation trial.
  CHECK(acc_of[1].inclination_rmse_deg > 2.5 * acc_of[0].inclination_rmse_deg);
}
