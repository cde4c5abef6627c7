// AFCKF part D: gyro bias drift correction by integral feedback (eq. 39–42).
#include <catch2/catch.hpp>

#include "afckf_test_support.hpp"

using namespace afckf;
using namespace afckf::afckf_parts;

TEST_CASE("afckf D: eq. 42 rho = sqrt(3/4) omega_d", "[afckf]") {
  // √(3/4) · 0.2 = 0.8660254 · 0.2 = 0.1732051 rad/s².
  CHECK(bias_integral_gain(0.2) == Approx(0.1732051).epsilon(1e-6));
  // Eq. 41 with the same drift rate on each axis: |1/2 q (x) [0, w_d, w_d, w_d]|.
  const Vec4 q = to_wxyz(quat_from_euler(0.3, 0.1, -2.0));
  CHECK(quaternion_rate(q, Vec3(0.2, 0.2, 0.2)).norm() == Approx(bias_integral_gain(0.2)));
}

TEST_CASE("afckf D: eq. 40 sign: a positive bias tilt drives the bias estimate up", "[afckf]") {
  // A bias +b on gyro x integrates into a tilt +eps about body x. With the true up
  // direction measured, one integral step must raise the x estimate (printed "+" would
  // lower it).
  const double eps = 0.01;
  const Vec4 tilted = to_wxyz(quat_from_euler(eps, 0.0, 0.4));
  const Vec3 a_cor(0.0, 0.0, 1.0);
  const Vec3 omega_e = gravity_error(a_cor, tilted);
  CHECK(omega_e.x() == Approx(-std::sin(eps)));
  CHECK(omega_e.z() == Approx(0.0).margin(1e-15));  // nothing along gravity
  const Vec3 bias = bias_integral_step(Vec3::Zero(), omega_e, 0.1, 0.01);
  CHECK(bias.x() > 0.0);
  CHECK(bias.y() == Approx(0.0).margin(1e-15));
  // Same for pitch: +eps about y gives a positive y estimate.
  const Vec3 e_pitch = gravity_error(a_cor, to_wxyz(quat_from_euler(0.0, eps, 0.0)));
  CHECK(bias_integral_step(Vec3::Zero(), e_pitch, 0.1, 0.01).y() > 0.0);
}

TEST_CASE(
    "afckf D: a constant 1 deg/s bias on x and y at rest is learnt within 0.1 deg/s in "
    "60 s",
    "[afckf]") {
  SyntheticOptions o;
  o.duration_s = 60.0;
  o.rate_hz = 200.0;
  o.initial_attitude = quat_from_euler(0.05, -0.04, 0.3);
  o.gyro_bias_rad_s = Vec3(1.0, 1.0, 0.0) * kRadPerDeg;
  afckf::test::realistic_noise(o);
  const Trial trial = make_synthetic_trial(o);
  Afckf filter(AfckfParams{}, trial.sensor);
  const auto est = afckf::test::run_afckf(filter, trial, trial.truth[0]);
  const Vec3 b = filter.gyro_bias_rad_s() * kDegPerRad;
  INFO("bias estimate after 60 s: " << b.transpose() << " deg/s");
  CHECK(std::abs(b.x() - 1.0) < 0.1);
  CHECK(std::abs(b.y() - 1.0) < 0.1);
  // With the bias learnt, the tilt error is small again.
  CHECK(afckf::test::inclination_error_deg(est.back(), trial.truth.back()) < 0.5);

  // Without bias integration the gyro drift holds the tilt off by degrees: the gradient
  // step at rest (mu_min) balances 1.4 °/s of drift only with a large residual. (Every way
  // of learning a bias off: eq. 40 and the rest and heading extensions.)
  AfckfParams no_integral;
  no_integral.omega_d = 0.0;
  no_integral.rest_bias_tau_s = 0.0;
  no_integral.heading_bias_gain = 0.0;
  Afckf plain(no_integral, trial.sensor);
  const auto est_plain = afckf::test::run_afckf(plain, trial, trial.truth[0]);
  CHECK(plain.gyro_bias_rad_s().norm() == 0.0);
  CHECK(afckf::test::inclination_error_deg(est_plain.back(), trial.truth.back()) > 1.0);
}

TEST_CASE("afckf D: integration is frozen while the accelerometer gate is closed", "[afckf]") {
  SyntheticOptions o;
  o.duration_s = 5.0;
  o.rate_hz = 200.0;
  o.gyro_bias_rad_s = Vec3(0.02, -0.02, 0.0);
  o.linear_acc_enu_m_s2 = [](double) { return Vec3(0.0, 0.5 * kStandardGravity, 0.0); };
  const Trial trial = make_synthetic_trial(o);
  // Eq. 40 alone: the rest and heading extensions would rightly learn the bias from the
  // still gyro and from the magnetometer.
  const AfckfParams p = afckf_paper_params();
  Afckf filter(p, trial.sensor);
  afckf::test::run_afckf(filter, trial, trial.truth[0]);
  CHECK(filter.gyro_bias_rad_s() == Vec3::Zero());
}

TEST_CASE("afckf D: anti-windup clips the integrated gravity error at the gate width", "[afckf]") {
  const Vec3 big(0.3, -0.4, 0.0);  // norm 0.5, a ≈ 30° attitude error
  const Vec3 clipped = clip_gravity_error(big, 0.02);
  CHECK(clipped.norm() == Approx(0.02));
  CHECK(clipped.normalized().isApprox(big.normalized(), 1e-15));
  const Vec3 small(0.001, 0.002, -0.001);
  CHECK(clip_gravity_error(small, 0.02) == small);
  // In the filter: a 30° wrong start at rest winds up much less than 0.5 °/s of bias.
  SyntheticOptions o;
  o.duration_s = 20.0;
  o.rate_hz = 200.0;
  afckf::test::realistic_noise(o);
  const Trial trial = make_synthetic_trial(o);
  Afckf filter(AfckfParams{}, trial.sensor);
  const auto est = afckf::test::run_afckf(filter, trial, quat_from_euler(0.0, 30 * kRadPerDeg, 0.0), Start::kEstimated);
  // Unclipped, sin(30°)·ρ·Δt per sample integrated over the transient gives ≈ 2 °/s.
  const double false_bias_deg_s = filter.gyro_bias_rad_s().norm() * kDegPerRad;
  INFO("bias after the transient: " << (filter.gyro_bias_rad_s() * kDegPerRad).transpose());
  CHECK(false_bias_deg_s < 0.5);
  CHECK(afckf::test::inclination_error_deg(est.back(), trial.truth.back()) < 1.0);
}

namespace {

/// Still, level, with rotor-like vibration: 0.5 m/s² on the accelerometer and 0.01 rad/s on
/// the gyro at 150 Hz (a multicopter hovering), sampled at 1 kHz; gyro bias `bias`.
std::vector<MargSample> vibrating_still(double seconds, const Vec3& bias, const Vec3& rate = Vec3::Zero()) {
  std::vector<MargSample> out;
  for (int i = 0; i < static_cast<int>(seconds * 1000.0); ++i) {
    MargSample s;
    s.t = i * 1e-3;
    const double v = std::sin(2.0 * kPi * 150.0 * s.t);
    s.gyr = bias + rate + Vec3(0.01, -0.01, 0.005) * v;
    s.acc = Vec3(0.3, -0.3, kStandardGravity + 0.3) * v + Vec3(0.0, 0.0, kStandardGravity);
    out.push_back(s);
  }
  return out;
}

}  // namespace

TEST_CASE(
    "afckf D ext: rest is detected through rotor vibration, not while turning, not with a bias "
    "beyond the threshold",
    "[afckf]") {
  const RestThresholds th{AfckfParams{}.rest_gyro_threshold_rad_s, AfckfParams{}.rest_acc_threshold_m_s2,
                          AfckfParams{}.rest_min_s};
  auto rest_seconds = [&](const std::vector<MargSample>& samples, const Vec3& bias_estimate) {
    RestDetector d;
    double at_rest = 0.0;
    for (const MargSample& s : samples)
      if (d.update(s.gyr, s.acc, bias_estimate, 1e-3, th)) at_rest += 1e-3;
    return at_rest;
  };
  const Vec3 bias(0.005, -0.004, 0.006);  // 0.5 °/s, a calibration residual
  // 5 s still: at rest from 1.5 s (rest_min_s) on, give or take the filters' settling.
  CHECK(rest_seconds(vibrating_still(5.0, bias), Vec3::Zero()) > 3.0);
  // Turning at 0.2 rad/s (11 °/s): never.
  CHECK(rest_seconds(vibrating_still(5.0, bias, Vec3(0.0, 0.0, 0.2)), Vec3::Zero()) == 0.0);
  // A bias of 5 °/s not yet estimated is more than the 2 °/s threshold: not at rest ...
  CHECK(rest_seconds(vibrating_still(5.0, Vec3(0.0, 0.0, 5.0 * kRadPerDeg)), Vec3::Zero()) == 0.0);
  // ... until the estimate is near it.
  CHECK(rest_seconds(vibrating_still(5.0, Vec3(0.0, 0.0, 5.0 * kRadPerDeg)), Vec3(0.0, 0.0, 4.5 * kRadPerDeg)) > 3.0);
}

TEST_CASE("afckf D ext: at rest the bias is learnt within seconds, eq. 40 alone takes tens of seconds", "[afckf]") {
  SyntheticOptions o;
  o.duration_s = 6.0;
  o.rate_hz = 200.0;
  o.initial_attitude = quat_from_euler(0.05, -0.04, 0.3);
  o.gyro_bias_rad_s = Vec3(0.5, -0.5, 0.4) * kRadPerDeg;
  afckf::test::realistic_noise(o);
  const Trial trial = make_synthetic_trial(o);
  Afckf with_rest(AfckfParams{}, trial.sensor);
  afckf::test::run_afckf(with_rest, trial, trial.truth[0]);
  AfckfParams integral_only;
  integral_only.rest_bias_tau_s = 0.0;
  integral_only.heading_bias_gain = 0.0;
  Afckf without(integral_only, trial.sensor);
  afckf::test::run_afckf(without, trial, trial.truth[0]);
  const double err_rest = (with_rest.gyro_bias_rad_s() - o.gyro_bias_rad_s).norm() * kDegPerRad;
  const double err_integral = (without.gyro_bias_rad_s() - o.gyro_bias_rad_s).norm() * kDegPerRad;
  INFO("bias error after 6 s: rest " << err_rest << " °/s, eq. 40 alone " << err_integral << " °/s");
  CHECK(err_rest < 0.05);
  CHECK(err_integral > 0.3);  // and it cannot see the vertical component at all
}

TEST_CASE("afckf D ext: the heading innovation learns the bias about the vertical, with the right sign", "[afckf]") {
  // heading_bias_step: ψ_ω ahead of ψ_m (innovation < 0) raises the bias along up.
  const Vec3 up(0.0, 0.0, 1.0);
  CHECK(heading_bias_step(Vec3::Zero(), -0.1, 1.0, 0.01, 0.01, up).z() > 0.0);
  CHECK(heading_bias_step(Vec3::Zero(), 0.1, 0.0, 0.01, 0.01, up) == Vec3::Zero());  // distrusted field
  // In the filter: level, turning slowly about the vertical (not at rest), with a 0.5 °/s
  // bias on z that gravity cannot see.
  SyntheticOptions o;
  o.duration_s = 120.0;
  o.rate_hz = 100.0;
  o.body_rate_rad_s = [](double t) { return Vec3(0.0, 0.0, 0.3 * std::sin(0.2 * t)); };
  o.gyro_bias_rad_s = Vec3(0.0, 0.0, 0.5 * kRadPerDeg);
  afckf::test::realistic_noise(o);
  const Trial trial = make_synthetic_trial(o);
  AfckfParams fast;
  fast.heading_bias_gain = 0.01;  // the critically damped gain, to finish within the trial
  Afckf learns(fast, trial.sensor);
  afckf::test::run_afckf(learns, trial, trial.truth[0]);
  AfckfParams off;
  off.heading_bias_gain = 0.0;
  Afckf blind(off, trial.sensor);
  afckf::test::run_afckf(blind, trial, trial.truth[0]);
  INFO("z bias after 120 s: learnt " << learns.gyro_bias_rad_s().z() * kDegPerRad << " °/s, without "
                                     << blind.gyro_bias_rad_s().z() * kDegPerRad << " °/s");
  CHECK(std::abs(learns.gyro_bias_rad_s().z() * kDegPerRad - 0.5) < 0.05);
  CHECK(std::abs(blind.gyro_bias_rad_s().z() * kDegPerRad) < 0.05);
}

TEST_CASE("afckf D ext: beyond the windup limit a large gravity error is not integrated", "[afckf]") {
  // 30° wrong start under gentle motion (not at rest), no gyro bias: any bias learnt is false.
  const Trial trial = afckf::test::gentle_motion_trial();
  auto largest_false_bias_deg_s = [&](double limit) {
    AfckfParams p;
    p.bias_windup_limit = limit;
    // Without the start-up, which removes a wrong start before anything is integrated (with
    // it both give 0.066 °/s): the limit is for a large error met later, as after a gap.
    p.alignment_s = 0.0;
    Afckf filter(p, trial.sensor);
    filter.reset(quat_from_euler(30.0 * kRadPerDeg, 0.0, 0.0));
    double largest = 0.0;
    for (const MargSample& s : trial.samples) {
      filter.update(s);
      largest = std::max(largest, filter.gyro_bias_rad_s().norm() * kDegPerRad);
    }
    return largest;
  };
  const double limited = largest_false_bias_deg_s(AfckfParams{}.bias_windup_limit);
  const double clip_only = largest_false_bias_deg_s(0.0);
  INFO("largest false bias: windup limit " << limited << " °/s, clip only " << clip_only << " °/s");
  CHECK(limited < 0.8 * clip_only);
}
