// `mekf` (multiplicative EKF with gyro bias states; filters/include/afckf/filters/mekf.hpp):
// the transition matrix and the measurement sensitivities against numerical
// differentiation, bias estimation at rest, the magnetometer's inability to tilt the
// estimate, the covariance staying symmetric positive definite, and the specific-force
// prefilter on a spinning sensor. The scenarios every
// filter runs are in test_filter_scenarios.cpp.
#include <catch2/catch.hpp>

#include <Eigen/Cholesky>
#include <cmath>
#include <memory>

#include "afckf/core/metrics.hpp"
#include "afckf/core/synthetic.hpp"
#include "afckf/filters/builtin.hpp"
#include "afckf/filters/mekf.hpp"
#include "afckf_test_support.hpp"
#include "broad_regression.hpp"

using namespace afckf;

namespace {

/// The registered filter for `trial` (so the sensor description's sigmas reach it), as the
/// concrete class, whose state() holds P and the bias.
std::unique_ptr<Mekf> make_mekf(const Trial& trial, const std::vector<std::pair<std::string, double>>& set = {}) {
  const FilterInfo& info = builtin_registry().get("mekf");
  ParamSet values = info.defaults();
  for (const auto& [name, value] : set) values.set(name, value);
  std::unique_ptr<Estimator> e = info.make(values, trial.sensor);
  auto* m = dynamic_cast<Mekf*>(e.get());
  REQUIRE(m != nullptr);
  e.release();
  return std::unique_ptr<Mekf>(m);
}

double inclination_deg(const Quat& estimate, const Quat& truth) {
  return broad_errors(estimate, truth).inclination * kDegPerRad;
}
double heading_deg(const Quat& estimate, const Quat& truth) {
  return broad_errors(estimate, truth).heading * kDegPerRad;
}

}  // namespace

TEST_CASE("mekf: the closed-form transition matrix matches the propagated error", "[mekf]") {
  // Nominal: q̂1 = q̂0 ⊗ exp(ω̂Δt). Truth: q0 = q̂0 ⊗ exp(δθ0), bias b̂ + Δb0, so the true rate is
  // ω̂ − Δb0 (the same gyro reading). δθ1 = log(q̂1* ⊗ q1) must be Φ11 δθ0 + Φ12 Δb0 to first
  // order, for a large step angle too (0.6 rad here, far outside any series).
  const Quat q_hat0 = quat_from_euler(0.3, -0.2, 1.1);
  for (const double dt : {0.002, 0.05}) {
    const Vec3 rate = Vec3(4.0, -7.0, 9.0);  // rad/s; |ω̂| Δt = 0.025 and 0.62 rad
    Mat3 phi11, phi12;
    mekf_transition(rate, dt, phi11, phi12);
    const Quat q_hat1 = quat_multiply(q_hat0, quat_exp(rate * dt));
    const double eps = 1e-7;
    for (int i = 0; i < 6; ++i) {
      Vec3 d_theta = Vec3::Zero(), d_bias = Vec3::Zero();
      (i < 3 ? d_theta : d_bias)[i % 3] = eps;
      const Quat q1 = quat_multiply(quat_multiply(q_hat0, quat_exp(d_theta)), quat_exp((rate - d_bias) * dt));
      const Vec3 numeric = quat_log(quat_multiply(quat_conjugate(q_hat1), q1)) / eps;
      const Vec3 analytic = i < 3 ? Vec3(phi11.col(i)) : Vec3(phi12.col(i - 3));
      INFO("dt " << dt << " column " << i << ": numeric " << numeric.transpose() << ", analytic "
                 << analytic.transpose());
      CHECK((numeric - analytic).norm() < 1e-6 * std::max(1.0, analytic.norm()));
    }
  }
}

TEST_CASE("mekf: the heading innovation's sensitivity to a turn about the vertical is one", "[mekf]") {
  // ν(δθ) for the truth q̂ ⊗ exp(δθ) and the field: zero at δθ = 0, and along δθ = α u (a turn
  // about the world vertical) ∂ν/∂α = 1 = uᵀu, the H = [uᵀ, 0] of eq. 5. Its dependence on
  // a tilt error (a tilted estimate turns the field's vertical part into the horizontal) is
  // what H deliberately leaves out: the magnetometer is not to inform the tilt. Checked here
  // only to be of the expected size, tan(dip) at most.
  const Quat q_hat = quat_from_euler(0.4, 0.25, -2.0);
  const Vec3 field_enu(0.0, 19.0, -45.0);
  const auto nu = [&](const Vec3& d_theta) {
    const Vec3 measured = rotate_earth_to_body(quat_multiply(q_hat, quat_exp(d_theta)), field_enu);
    return mekf_heading_innovation(rotate_body_to_earth(q_hat, measured));
  };
  CHECK(std::abs(nu(Vec3::Zero())) < 1e-12);
  const Vec3 up = rotate_earth_to_body(q_hat, Vec3::UnitZ());
  const double eps = 1e-6;
  CHECK((nu(up * eps) - nu(-up * eps)) / (2 * eps) == Approx(1.0).margin(1e-7));
  const Vec3 horizontal = up.cross(Vec3::UnitX()).normalized();
  CHECK(std::abs((nu(horizontal * eps) - nu(-horizontal * eps)) / (2 * eps)) <= 45.0 / 19.0 + 1e-6);
  // A field east of north by 10°, as the estimate sees it: the innovation is +10° (turn the
  // estimate counter-clockwise about up).
  CHECK(mekf_heading_innovation(Vec3(std::sin(0.1745), std::cos(0.1745), -2.0)) == Approx(0.1745));
}

TEST_CASE("mekf: the accelerometer variance grows with the held norm deviation", "[mekf]") {
  const double g = kStandardGravity;  // the synthetic trial's gravity
  CHECK(mekf_acc_variance(0.0, g, 0.05, 3.0) == Approx(0.0025 / (g * g)));
  CHECK(mekf_acc_variance(0.5, g, 0.05, 3.0) == Approx((0.0025 + 2.25) / (g * g)));
  // The hold: one sample 2 m/s² off, then samples at exactly g; the deviation used decays as
  // exp(−t/τ_a) (τ_a = 1 s by default), not at once.
  SyntheticOptions o;
  o.duration_s = 2.0;
  o.rate_hz = 100.0;
  Trial t = make_synthetic_trial(o);
  t.samples[10].acc *= (g + 2.0) / t.samples[10].acc.norm();
  auto filter = make_mekf(t);
  filter->reset(t.truth.front());
  for (std::size_t i = 0; i <= 60; ++i) filter->update(t.samples[i]);
  CHECK(filter->state().acc_deviation_m_s2 == Approx(2.0 * std::exp(-0.5)).epsilon(1e-6));
}

TEST_CASE("mekf: rest with a constant gyro bias: the bias is learnt on all three axes with the magnetometer",
          "[mekf]") {
  // A static sensor, tilted, with realistic noise and a bias of 0.6-0.9 °/s per axis (within
  // 2σ of the default prior 0.57 °/s on two axes, 1.6σ on the third). Within 60 s every axis
  // of the estimate is within 0.05 °/s of the truth, z (observable only through the
  // magnetometer) included, and it stays so to the end.
  SyntheticOptions o;
  o.duration_s = 120.0;
  o.rate_hz = 200.0;
  o.initial_attitude = quat_from_euler(0.3, -0.2, 0.8);
  o.gyro_bias_rad_s = Vec3(0.7, -0.9, 0.6) * kRadPerDeg;
  test::realistic_noise(o);
  const Trial t = make_synthetic_trial(o);
  auto filter = make_mekf(t);
  filter->reset(t.truth.front());
  double worst_after_60_deg_s = 0.0;
  for (const MargSample& s : t.samples) {
    filter->update(s);
    if (s.t >= 60.0) {
      const Vec3 error = filter->state().gyro_bias_rad_s - o.gyro_bias_rad_s;
      worst_after_60_deg_s = std::max(worst_after_60_deg_s, error.cwiseAbs().maxCoeff() * kDegPerRad);
    }
  }
  INFO("final bias estimate " << (filter->state().gyro_bias_rad_s * kDegPerRad).transpose() << " deg/s");
  CHECK(worst_after_60_deg_s < 0.05);

  // Without the magnetometer the horizontal axes are still learnt; the one along the
  // vertical (here the body's up) is not observable and stays near its prior mean.
  auto gravity_only = make_mekf(t, {{"use_magnetometer", 0.0}});
  gravity_only->reset(t.truth.front());
  for (const MargSample& s : t.samples) gravity_only->update(s);
  const Vec3 up = rotate_earth_to_body(t.truth.front(), Vec3::UnitZ());
  const Vec3 error = gravity_only->state().gyro_bias_rad_s - o.gyro_bias_rad_s;
  CHECK((error - up * up.dot(error)).norm() * kDegPerRad < 0.05);
}

TEST_CASE("mekf: magnetic disturbance: the magnetometer cannot tilt the MEKF", "[mekf]") {
  // Two filters with identical gyro and accelerometer data, one with the true field and one
  // with a field tilted by 40° and turned by 30°, on a tilted body turning about the
  // vertical (a turntable), with accelerometer and magnetometer noise. The magnetometer's
  // correction is a pure rotation about the world vertical and changes neither the
  // tilt-tilt nor the tilt-bias block of P (the one-step check below pins that exactly). The
  // inclinations then differ only where the propagation mixes the vertical blocks (which the
  // two filters hold differently) into the tilt: where the estimated rate is off the
  // vertical, through the estimated horizontal bias, and through the prefilter of (4), whose
  // strapdown frame integrates the gyro corrected by each filter's own bias (the z bias the
  // magnetometer teaches included), which f then lags by τ_f (a few thousandths of a degree
  // here: 0.0042° at the default τ_f = 3 s, 0.0016° at 1 s), and the gyro noise (a few
  // hundredths). The headings differ by degrees.
  SyntheticOptions o;
  o.duration_s = 60.0;
  o.rate_hz = 200.0;
  o.initial_attitude = quat_from_euler(0.2, -0.1, 0.5);
  // About the body-frame image of the world vertical, so the body up stays where it is.
  const Vec3 up0 = rotate_earth_to_body(o.initial_attitude, Vec3::UnitZ());
  o.body_rate_rad_s = [up0](double t) { return Vec3(up0 * 0.4 * std::sin(0.3 * t)); };
  test::realistic_noise(o);
  const double noisy_gyro = o.gyro_noise_rad_s;
  o.gyro_noise_rad_s = 0.0;
  const double limit_deg = GENERATE(0.0065, 0.05);
  if (limit_deg > 0.01) o.gyro_noise_rad_s = noisy_gyro;
  INFO("gyro noise " << o.gyro_noise_rad_s << " rad/s");
  const Trial clean = make_synthetic_trial(o);
  Trial disturbed = clean;
  const Mat3 turn = (Eigen::AngleAxisd(0.52, Vec3::UnitZ()) * Eigen::AngleAxisd(0.7, Vec3::UnitX())).toRotationMatrix();
  for (std::size_t i = 0; i < disturbed.size(); ++i)
    disturbed.samples[i].mag = rotate_earth_to_body(clean.truth[i], turn * o.earth_field_enu_uT);
  auto a = make_mekf(clean), b = make_mekf(disturbed);
  // Estimated starts: given, the true heading that b's field contradicts by 30° from its first
  // sample would be taken as known and the contradiction put into the z bias.
  a->reset(clean.truth.front(), Start::kEstimated);
  b->reset(clean.truth.front(), Start::kEstimated);
  double worst_inclination_gap_deg = 0.0, final_heading_gap_deg = 0.0;
  for (std::size_t i = 0; i < clean.size(); ++i) {
    a->update(clean.samples[i]);
    b->update(disturbed.samples[i]);
    worst_inclination_gap_deg = std::max(worst_inclination_gap_deg, inclination_deg(a->attitude(), b->attitude()));
    final_heading_gap_deg = heading_deg(a->attitude(), b->attitude());
  }
  CHECK(worst_inclination_gap_deg < limit_deg);
  CHECK(final_heading_gap_deg > 5.0);
  CHECK(heading_deg(a->attitude(), clean.truth.back()) < 1.0);

  // One update in isolation, on a moving, tilted estimate: with the accelerometer unusable,
  // a fresh sample of any field leaves the body-frame up unchanged, and changes the bias only
  // along it.
  auto c = make_mekf(clean);
  c->reset(quat_from_euler(0.5, -0.4, 1.0), Start::kEstimated);  // not the truth: an estimate
  MargSample s = clean.samples[5];
  s.acc = Vec3::Constant(std::nan(""));
  s.mag_fresh = false;
  for (int k = 0; k < 50; ++k) {
    s.t += 0.005;
    c->update(s);  // builds correlations between the states
  }
  const Quat before = c->attitude();
  const Vec3 bias_before = c->state().gyro_bias_rad_s;
  s.t += 0.005;
  s.gyr.setZero();
  s.mag = Vec3(30.0, -10.0, 25.0);
  s.mag_fresh = true;
  c->update(s);
  // The prediction of this step is the bias-corrected rate, −b̂: the same for the reference.
  const Quat predicted = quat_multiply(before, quat_exp(-bias_before * 0.005));
  CHECK((rotate_earth_to_body(c->attitude(), Vec3::UnitZ()) - rotate_earth_to_body(predicted, Vec3::UnitZ())).norm() <
        1e-12);
  const Vec3 bias_change = c->state().gyro_bias_rad_s - bias_before;
  const Vec3 up_now = rotate_earth_to_body(predicted, Vec3::UnitZ());
  CHECK((bias_change - up_now * up_now.dot(bias_change)).norm() < 1e-15);
  CHECK(rotation_angle(quat_multiply(quat_conjugate(predicted), c->attitude())) > 1e-4);  // it did turn
}

TEST_CASE("mekf: moving trial with magnetometer: P stays symmetric positive definite over 10^6 steps", "[mekf]") {
  // 100 s of wobble at 200 Hz with a magnetic disturbance in the middle, replayed cyclically
  // (time running on) to 10⁶ steps; every 1000 steps P must be exactly symmetric (to 1e-12 of
  // its largest entry) and have a Cholesky factor.
  SyntheticOptions o;
  o.duration_s = 100.0;
  o.rate_hz = 200.0;
  o.body_rate_rad_s = [](double t) {
    return Vec3(0.9 * std::sin(0.7 * t), 0.7 * std::cos(0.5 * t), 1.2 * std::sin(0.3 * t));
  };
  o.linear_acc_enu_m_s2 = [](double t) { return Vec3(1.5 * std::sin(2.1 * t), 0.0, 0.8 * std::cos(1.3 * t)); };
  o.mag_disturbance_enu = [](double t) { return t > 40 && t < 60 ? Vec3(15.0, -8.0, 5.0) : Vec3::Zero(); };
  o.mag_every = 3;
  test::realistic_noise(o);
  const Trial t = make_synthetic_trial(o);
  auto filter = make_mekf(t);
  filter->reset(t.truth.front());
  std::size_t failures = 0, checks = 0;
  double worst_asymmetry = 0.0;
  const std::size_t steps = 1000000;
  for (std::size_t k = 0; k < steps; ++k) {
    MargSample s = t.samples[k % t.size()];
    s.t += static_cast<double>(k / t.size()) * (o.duration_s + 1.0 / o.rate_hz);
    filter->update(s);
    if (k % 1000 == 999) {
      const auto& p = filter->state().covariance;
      const double scale = p.cwiseAbs().maxCoeff();
      const double asymmetry = (p - p.transpose()).cwiseAbs().maxCoeff() / scale;
      worst_asymmetry = std::max(worst_asymmetry, asymmetry);
      Eigen::LLT<MekfState::Covariance> llt(p);
      if (llt.info() != Eigen::Success || !p.allFinite() || asymmetry > 1e-12) ++failures;
      ++checks;
    }
  }
  INFO("worst relative asymmetry " << worst_asymmetry);
  CHECK(checks == 1000);
  CHECK(failures == 0);
  CHECK(filter->attitude().coeffs().allFinite());
}

TEST_CASE("mekf: spinning with a body-fixed acceleration: the prefilter averages it out, the raw direction does not",
          "[mekf]") {
  // The case of an IMU off the spin axis of a vehicle turning about the vertical at 10 rad/s:
  // a specific force of 1.5 m/s² fixed in the body (here along body x, a centripetal
  // acceleration of 1.5 cm at 10 rad/s) on top of gravity. In the body frame it is steady,
  // so a white-noise gravity model explains it with a bias and a tilt; in the strapdown
  // frame it turns and averages out.
  SyntheticOptions o;
  o.duration_s = 60.0;
  o.rate_hz = 200.0;
  o.with_mag = false;
  const double spin_rad_s = 10.0;
  const Vec3 extra_body(1.5, 0.0, 0.0);
  o.body_rate_rad_s = [spin_rad_s](double) { return Vec3(0.0, 0.0, spin_rad_s); };
  // The truth starts level, so the body turns about ENU z: the extra force in ENU is the
  // body's x axis turned by spin·t.
  o.linear_acc_enu_m_s2 = [spin_rad_s, extra_body](double t) {
    return Vec3(quat_exp(Vec3(0.0, 0.0, spin_rad_s * t)) * extra_body);
  };
  test::realistic_noise(o);
  const Trial t = make_synthetic_trial(o);
  auto worst_tilt_after_30s = [&t](Mekf& filter) {
    filter.reset(t.truth.front());
    double worst = 0.0;
    for (std::size_t i = 0; i < t.samples.size(); ++i) {
      filter.update(t.samples[i]);
      if (t.samples[i].t >= 30.0) worst = std::max(worst, inclination_deg(filter.attitude(), t.truth[i]));
    }
    return worst;
  };
  auto prefiltered = make_mekf(t);
  auto raw = make_mekf(t, {{"acc_prefilter_tau_s", 0.0}});
  const double with_prefilter = worst_tilt_after_30s(*prefiltered);
  const double without = worst_tilt_after_30s(*raw);
  INFO("worst tilt error from 30 s: prefiltered " << with_prefilter << " deg, raw " << without << " deg");
  // Measured when written: 0.33° prefiltered, 6.7° raw; 0.19° prefiltered since the norm
  // deviation of (4) is f's (with τ_f = 3 s; at 1 s the bias drifted and it was 1.0°).
  CHECK(with_prefilter < 0.5);
  CHECK(without > 5.0 * with_prefilter);
}

TEST_CASE("mekf: BROAD regression with default parameters", "[mekf][broad]") {
  // Measured with the defaults when they were set (2026-12-22: the norm deviation of (4) from
  // the prefiltered f, τ_f = 3 s): a fast rotation, a fast translation and a stationary magnet
  // under vigorous motion, where the raw norm's deviation had kept r_a so large that the tilt
  // ran on the gyro (16: 4.12 / 2.18 inclination; 30: 3.79 / 2.47), and a magnet attached 2 cm
  // from the sensor (10.6 before).
  // Its trials, their total / heading / inclination RMSE measured to 4 decimals with the command
  // that gave them, and the two-sided band (0.005 deg) with the reason for it:
  // tests/data/regression_numbers.json, "broad_regression".
  test::check_broad_regression("mekf");
}
