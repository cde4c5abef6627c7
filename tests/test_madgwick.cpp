// The Madgwick gradient-descent MARG filter (filters/madgwick.hpp): the printed objective
// and its gradient (and the `_2bx` defect of widely copied code), the frame convention, the
// bias drift integrator, the IMU form and a BROAD regression. The scenarios every filter
// runs (wrong start, bias, turn, disturbance, no magnetometer) are in test_filter_scenarios.cpp.
#include <catch2/catch.hpp>

#include <algorithm>

#include "afckf/core/io.hpp"
#include "afckf/core/metrics.hpp"
#include "afckf/core/runner.hpp"
#include "afckf/core/synthetic.hpp"
#include "afckf/filters/builtin.hpp"
#include "afckf/filters/madgwick.hpp"
#include "broad_regression.hpp"
#include "test_support.hpp"

using namespace afckf;

namespace {

const Vec3 kFieldEnu(0.0, 20.0, -44.0);   // µT, ENU
const Vec3 kGravityEnu(0.0, 0.0, -9.81);  // m/s², ENU (gravity points down)

/// The objective as printed (report eqs. 25 and 31), typed here independently of the
/// header: f_g,b(q, b, a, m) with q = [q1 q2 q3 q4], b = [0 bx 0 bz].
Vec6 printed_objective(const Vec4& q, double bx, double bz, const Vec3& a, const Vec3& m) {
  const double q1 = q[0], q2 = q[1], q3 = q[2], q4 = q[3];
  Vec6 f;
  f << 2 * (q2 * q4 - q1 * q3) - a.x(),                                           //
      2 * (q1 * q2 + q3 * q4) - a.y(),                                            //
      2 * (0.5 - q2 * q2 - q3 * q3) - a.z(),                                      //
      2 * bx * (0.5 - q3 * q3 - q4 * q4) + 2 * bz * (q2 * q4 - q1 * q3) - m.x(),  //
      2 * bx * (q2 * q3 - q1 * q4) + 2 * bz * (q1 * q2 + q3 * q4) - m.y(),        //
      2 * bx * (q1 * q3 + q2 * q4) + 2 * bz * (0.5 - q2 * q2 - q3 * q3) - m.z();
  return f;
}

/// Central-difference gradient of ½‖f‖² over the four components of q (not restricted to
/// the unit sphere, exactly as the filter differentiates).
template <class F>
Vec4 numerical_gradient(const F& half_squared_norm, const Vec4& q) {
  Vec4 g;
  const double h = 1e-6;
  for (int i = 0; i < 4; ++i) {
    Vec4 plus = q, minus = q;
    plus[i] += h;
    minus[i] -= h;
    g[i] = (half_squared_norm(plus) - half_squared_norm(minus)) / (2 * h);
  }
  return g;
}

MadgwickParams defaults() { return MadgwickParams{}; }

std::vector<Quat> run(Madgwick& f, const Trial& t, const Quat& q0) { return run_estimator(f, t, q0); }

SyntheticOptions base_options(double duration_s) {
  SyntheticOptions o;
  o.duration_s = duration_s;
  o.rate_hz = 200;
  o.gravity_enu_m_s2 = kGravityEnu;
  o.earth_field_enu_uT = kFieldEnu;
  return o;
}

}  // namespace

TEST_CASE("madgwick: the printed objective is zero at the true attitude in the project's convention", "[madgwick]") {
  // Pins the frame handling: Madgwick's q equals the project's body→earth q with the earth
  // frame relabelled ENU→NWU (not its conjugate), and eq. 46 gives the full field reference.
  NormalSource n(7);
  for (int trial = 0; trial < 50; ++trial) {
    const Quat q_enu = quat_exp(n.vec3(1.5));
    const Vec4 q = to_wxyz(attitude_enu_to_nwu(q_enu));
    const Vec3 a = rotate_earth_to_body(q_enu, -kGravityEnu).normalized();
    const Vec3 m = rotate_earth_to_body(q_enu, kFieldEnu).normalized();
    const MadgwickFieldReference b = madgwick_field_reference(q, m);
    // NWU field = (north, −east, up) = (20, 0, −44)/‖·‖: b_x is the whole horizontal part.
    CHECK(b.north == Approx(20.0 / kFieldEnu.norm()).margin(1e-12));
    CHECK(b.up == Approx(-44.0 / kFieldEnu.norm()).margin(1e-12));
    CHECK(madgwick_objective_marg(q, b, a, m).norm() < 1e-12);
    CHECK(madgwick_gradient_marg(q, b, a, m).norm() < 1e-12);
    CHECK(madgwick_objective_gravity(q, a).norm() < 1e-12);
    // The `_2bx` defect (half the reference field in f_b) leaves a residual −m/2 here.
    const MadgwickFieldReference halved{0.5 * b.north, 0.5 * b.up};
    CHECK(madgwick_objective_marg(q, halved, a, m).tail<3>().norm() == Approx(0.5).margin(1e-12));
    // The conjugate (the other reading of "earth relative to sensor") does not fit.
    const Vec4 q_conj(q[0], -q[1], -q[2], -q[3]);
    if (rotation_angle(q_enu) > 0.3)
      CHECK(madgwick_objective_gravity(q_conj, a).norm() + madgwick_objective_marg(q_conj, b, a, m).norm() > 1e-3);
  }
}

TEST_CASE("madgwick: gradient and Jacobians match numerical derivatives of the printed f_g,b (catches _2bx)",
          "[madgwick]") {
  NormalSource n(11);
  for (int trial = 0; trial < 50; ++trial) {
    // Unrelated q, b, a, m: the gradient must be right everywhere, not only at the optimum.
    const Vec4 q = to_wxyz(quat_exp(n.vec3(1.5)));
    const MadgwickFieldReference b{0.2 + n.uniform01(), n() * 0.8};
    const Vec3 a = n.vec3(1.0).normalized();
    const Vec3 m = n.vec3(1.0).normalized();
    auto marg = [&](const Vec4& x) { return 0.5 * printed_objective(x, b.north, b.up, a, m).squaredNorm(); };
    auto grav = [&](const Vec4& x) { return 0.5 * printed_objective(x, 0, 0, a, m).head<3>().squaredNorm(); };

    CHECK(madgwick_objective_marg(q, b, a, m).isApprox(printed_objective(q, b.north, b.up, a, m), 1e-14));
    const Vec4 numeric = numerical_gradient(marg, q);
    CHECK((madgwick_gradient_marg(q, b, a, m) - numeric).norm() < 1e-7);
    CHECK((madgwick_gradient_gravity(q, a) - numerical_gradient(grav, q)).norm() < 1e-7);

    // Jacobian column by column against central differences of the printed objective.
    const Mat64 jac = madgwick_jacobian_marg(q, b);
    for (int c = 0; c < 4; ++c) {
      Vec4 plus = q, minus = q;
      plus[c] += 1e-6;
      minus[c] -= 1e-6;
      const Vec6 column =
          (printed_objective(plus, b.north, b.up, a, m) - printed_objective(minus, b.north, b.up, a, m)) / 2e-6;
      CHECK((jac.col(c) - column).norm() < 1e-7);
    }
    CHECK(madgwick_jacobian_gravity(q).isApprox(jac.topRows<3>()));

    // What the `_2bx` code computes (b halved inside f_b and J_b) is measurably different
    // from the printed objective's gradient, so the checks above would fail on it.
    const MadgwickFieldReference halved{0.5 * b.north, 0.5 * b.up};
    CHECK((madgwick_gradient_marg(q, halved, a, m) - numeric).norm() > 1e-3);
  }
}

TEST_CASE("madgwick: the zeta integrator learns a constant 1 deg/s gyro bias, and zeta = 0 disables it", "[madgwick]") {
  // The attitude error under this bias is bounded for every filter in test_filter_scenarios.cpp;
  // here the bias estimate itself.
  SyntheticOptions o = base_options(120.0);
  o.initial_attitude = quat_from_euler(0.1, 0.2, 1.0);
  o.body_rate_rad_s = [](double t) { return Vec3(0.2 * std::sin(0.3 * t), 0.15 * std::cos(0.2 * t), 0.1); };
  const Vec3 bias = Vec3(0.6, -0.48, 0.64) * kRadPerDeg;  // |bias| = 1 °/s
  o.gyro_bias_rad_s = bias;
  o.gyro_noise_rad_s = 0.003;
  o.acc_noise_m_s2 = 0.05;
  o.mag_noise_uT = 0.3;
  const Trial t = make_synthetic_trial(o);

  MadgwickParams p;
  p.zeta = std::sqrt(0.75) * 0.2 * kRadPerDeg;  // the report's example drift rate, 0.2 °/s²
  Madgwick f(p, t.sensor);
  f.reset(t.truth.front());
  // The estimate approaches the bias roughly exponentially (time constant ~35 s here: once
  // the attitude error is at noise level only part of each unit step ω_ε points at it).
  double bias_error_at_30s = 0.0, worst_late_bias_error = 0.0;
  for (std::size_t i = 0; i < t.size(); ++i) {
    f.update(t.samples[i]);
    const double ti = t.samples[i].t;
    if (ti <= 30.0) bias_error_at_30s = (f.gyro_bias_rad_s() - bias).norm();
    if (ti >= 100.0) worst_late_bias_error = std::max(worst_late_bias_error, (f.gyro_bias_rad_s() - bias).norm());
  }
  CHECK(bias_error_at_30s * kDegPerRad < 0.6);      // of 1 °/s: moving towards it
  CHECK(worst_late_bias_error * kDegPerRad < 0.1);  // and within a tenth of it after 100 s

  // Without the integrator (ζ = 0) the estimate stays at zero bias.
  MadgwickParams off;
  off.zeta = 0.0;
  Madgwick g(off, t.sensor);
  run(g, t, t.truth.front());
  CHECK(g.gyro_bias_rad_s().norm() == 0.0);
}

TEST_CASE("madgwick: the IMU form leaves the heading alone, a magnetometer on every 10th sample corrects it",
          "[madgwick]") {
  // That held or missing readings are ignored, and the 6D tilt accuracy, are checked for
  // every filter in test_filter_scenarios.cpp.
  SyntheticOptions o = base_options(20.0);
  o.body_rate_rad_s = [](double t) { return Vec3(0.3 * std::sin(t), 0.2 * std::cos(0.7 * t), 0.4); };
  o.gyro_noise_rad_s = 0.003;
  o.acc_noise_m_s2 = 0.05;
  const Trial six = without_magnetometer(make_synthetic_trial(o));
  const Quat q0 = quat_multiply(six.truth.front(), quat_exp(Vec3(0.2, -0.1, 0.3)));
  Madgwick f(defaults(), six.sensor);
  const BroadErrors end = broad_errors(run(f, six, q0).back(), six.truth.back());
  CHECK(end.heading * kDegPerRad > 10.0);
  // About ten times more slowly than with every sample: only one step in ten carries the
  // magnetic gradient.
  o.mag_every = 10;
  o.duration_s = 60.0;
  const Trial slow_mag = make_synthetic_trial(o);
  Madgwick g(defaults(), slow_mag.sensor);
  CHECK(broad_errors(run(g, slow_mag, q0).back(), slow_mag.truth.back()).total * kDegPerRad < 1.0);
}

TEST_CASE("madgwick: BROAD regression with default parameters", "[madgwick][broad]") {
  // Its trials, their total / heading / inclination RMSE measured to 4 decimals with the command
  // that gave them, and the two-sided band (0.005 deg) with the reason for it:
  // tests/data/regression_numbers.json, "broad_regression".
  test::check_broad_regression("madgwick");
}
