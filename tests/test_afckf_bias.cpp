// AFCKF part D: gyro bias drift correction by integral feedback (eq. 39–42).
#include <catch2/catch.hpp>

#include "afckf_test_support.hpp"

using namespace afckf;
using namespace afckf::afckf_parts;

TEST_CASE("afckf D: eq. 42 rho = sqrt(3/4) omega_d", "[afckf]") {
  CHECK(bias_integral_gain(0.2) == Approx(std::sqrt(0.75) * 0.2));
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

TEST_CASE("afckf D: a constant 1 deg/s bias on x and y at rest is learnt within 0.1 deg/s in "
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

TEST_CASE("afckf D: anti-windup clips the integrated gravity error at the gate width",
          "[afckf]") {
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
  const auto est = afckf::test::run_afckf(filter, trial, quat_from_euler(0.0, 30 * kRadPerDeg, 0.0));
  // Unclipped, sin(30°)·ρ·Δt per sample integrated over the transient gives ≈ 2 °/s.
  const double false_bias_deg_s = filter.gyro_bias_rad_s().norm() * kDegPerRad;
  INFO("bias after the transient: " << (filter.gyro_bias_rad_s() * kDegPerRad).transpose());
  CHECK(false_bias_deg_s < 0.5);
  CHECK(afckf::test::inclination_error_deg(est.back(), trial.truth.back()) < 1.0);
}
