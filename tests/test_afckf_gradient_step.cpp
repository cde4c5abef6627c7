// AFCKF part B: attitude from the accelerometer by one gradient-descent step (eq. 16–24).
#include <catch2/catch.hpp>

#include "afckf_test_support.hpp"

using namespace afckf;
using namespace afckf::afckf_parts;

namespace {

Vec4 random_quaternion(NormalSource& n) {
  Vec4 q(n(), n(), n(), n());
  return q / q.norm();
}

/// Inclination error of C's roll/pitch quaternion against the truth at the end of a run.
/// From a wrong start `q0`, an estimate (Start::kEstimated).
double final_inclination_error_deg(Afckf& filter, const Trial& trial, const Quat& q0) {
  const auto est = afckf::test::run_afckf(filter, trial, q0, Start::kEstimated);
  return afckf::test::inclination_error_deg(est.back(), trial.truth.back());
}

}  // namespace

TEST_CASE("afckf B: eq. 21 f_g is q* (x) (0 0 0 1) (x) q - a in the project's convention", "[afckf]") {
  NormalSource n(7);
  for (int k = 0; k < 50; ++k) {
    const Vec4 q = random_quaternion(n);
    const Vec3 a = n.vec3(1.0);
    const Vec3 expected = rotate_earth_to_body(from_wxyz(q), Vec3(0, 0, 1)) - a;
    CHECK((gravity_residual(q, a) - expected).norm() < 1e-14);
  }
}

TEST_CASE("afckf B: eq. 22 J_g is the 3x4 Jacobian of eq. 21 (numerical derivative)", "[afckf]") {
  NormalSource n(8);
  const double h = 1e-6;
  for (int k = 0; k < 50; ++k) {
    const Vec4 q = random_quaternion(n) * (0.8 + 0.4 * n.uniform01());  // unit or not
    const Vec3 a = n.vec3(1.0);
    const Mat34 j = gravity_jacobian(q);
    for (int c = 0; c < 4; ++c) {
      Vec4 dq = Vec4::Zero();
      dq[c] = h;
      const Vec3 numeric = (gravity_residual(q + dq, a) - gravity_residual(q - dq, a)) / (2 * h);
      CHECK((j.col(c) - numeric).norm() < 1e-8);
    }
  }
}

TEST_CASE("afckf B: the normalised step moves by mu and reduces the residual", "[afckf]") {
  NormalSource n(9);
  for (int k = 0; k < 50; ++k) {
    const Vec4 q = random_quaternion(n);
    const Vec3 a = rotate_earth_to_body(from_wxyz(random_quaternion(n)), Vec3(0, 0, 1));
    const double mu = 1e-3;
    const GradientStep step = gradient_descent_step(q, a, mu);
    REQUIRE(step.valid);
    CHECK(std::abs(step.quaternion.norm() - 1.0) < 1e-14);
    // Before re-normalisation the step length is exactly mu; after it, at most mu.
    CHECK((step.quaternion - q).norm() <= mu * (1 + 1e-9));
    CHECK(gravity_residual(step.quaternion, a).norm() < gravity_residual(q, a).norm());
  }
  // At the optimum the gradient vanishes: no direction, the step is not valid.
  const Vec4 q = random_quaternion(n);
  const GradientStep none = gradient_descent_step(q, gravity_direction_body(q), 0.01);
  CHECK_FALSE(none.valid);
  CHECK(none.quaternion == q);
}

TEST_CASE("afckf B: eq. 24 step grows with the gyro rate, mu_min is a floor on mu/dt", "[afckf]") {
  const double dt = 0.01, beta = 1.5;
  const Vec3 w(0.3, -0.4, 1.2);  // |w| = 1.3 rad/s
  // mu = beta |q_dot| dt with |q_dot| = |w|/2 for a unit quaternion (eq. 25), by hand:
  // 1.5 · 0.65 rad/s · 0.01 s = 0.00975; twice the rate, 0.0195.
  CHECK(gradient_step_size(w, dt, beta, 0.0) == Approx(0.00975).epsilon(1e-12));
  CHECK(gradient_step_size(2.0 * w, dt, beta, 0.0) == Approx(0.0195).epsilon(1e-12));
  CHECK(gradient_step_size(Vec3::Zero(), dt, beta, 0.0) == 0.0);  // the paper at rest
  // The floor acts only below it, and scales with dt like eq. 24 does: 0.1/s · 0.01 s =
  // 0.001, at 0.02 s 0.002; above it (0.975/s) eq. 24 alone.
  CHECK(gradient_step_size(Vec3::Zero(), dt, beta, 0.1) == Approx(0.001).epsilon(1e-12));
  CHECK(gradient_step_size(Vec3::Zero(), 2 * dt, beta, 0.1) == Approx(0.002).epsilon(1e-12));
  CHECK(gradient_step_size(w, dt, beta, 0.1) == Approx(0.00975).epsilon(1e-12));
  const Vec4 q(1, 0, 0, 0);
  CHECK(quaternion_rate(q, w).norm() == Approx(0.5 * w.norm()));
}

TEST_CASE(
    "afckf B: from a 30 deg wrong start under gentle motion the tilt converges to the "
    "accelerometer's",
    "[afckf]") {
  const Trial trial = afckf::test::gentle_motion_trial();
  const Quat wrong = quat_from_euler(30.0 * kRadPerDeg, 0.0, 0.0);  // truth starts at identity
  for (double mu_min : {0.0, AfckfParams{}.mu_min}) {
    INFO("mu_min = " << mu_min);
    AfckfParams p;
    p.mu_min = mu_min;
    Afckf filter(p, trial.sensor);
    const auto est = afckf::test::run_afckf(filter, trial, wrong, Start::kEstimated);
    CHECK(afckf::test::inclination_error_deg(est[0], trial.truth[0]) > 29.0);
    // Converged within 10 s and stays there.
    CHECK(afckf::test::max_inclination_error_deg(est, trial, 2000) < 1.0);
  }
}

TEST_CASE(
    "afckf B: mu_min = 0 reproduces the paper (no correction at rest), the default "
    "corrects at rest",
    "[afckf]") {
  SyntheticOptions o;
  o.duration_s = 10.0;
  o.rate_hz = 200.0;
  o.acc_noise_m_s2 = 0.05;  // a perfect gyro at rest: eq. 24 gives mu = 0 exactly
  const Trial trial = make_synthetic_trial(o);
  const Quat wrong = quat_from_euler(0.0, 10.0 * kRadPerDeg, 0.0);

  AfckfParams paper = afckf_paper_params();
  REQUIRE(paper.mu_min == 0.0);
  // Bias integration off: otherwise part D would integrate the tilt error into a bias,
  // make the corrected gyro rate non-zero and so re-open eq. 24 (test_afckf_bias.cpp).
  paper.omega_d = 0.0;
  Afckf stuck(paper, trial.sensor);
  CHECK(final_inclination_error_deg(stuck, trial, wrong) == Approx(10.0).margin(1e-6));

  Afckf corrects(AfckfParams{}, trial.sensor);
  CHECK(final_inclination_error_deg(corrects, trial, wrong) < 0.5);
}
