// The Madgwick gradient-descent MARG filter (filters/madgwick.hpp): the printed objective
// and its gradient (and the `_2bx` defect of widely copied code), the frame convention,
// convergence, bias drift compensation, heading, magnetic disturbance, IMU fallback and a
// BROAD regression.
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

const Vec3 kFieldEnu(0.0, 20.0, -44.0);  // µT, ENU
const Vec3 kGravityEnu(0.0, 0.0, -9.81);  // m/s², ENU (gravity points down)

/// The objective as printed (report eqs. 25 and 31), typed here independently of the
/// header: f_g,b(q, b, a, m) with q = [q1 q2 q3 q4], b = [0 bx 0 bz].
Vec6 printed_objective(const Vec4& q, double bx, double bz, const Vec3& a, const Vec3& m) {
  const double q1 = q[0], q2 = q[1], q3 = q[2], q4 = q[3];
  Vec6 f;
  f << 2 * (q2 * q4 - q1 * q3) - a.x(),                                            //
      2 * (q1 * q2 + q3 * q4) - a.y(),                                             //
      2 * (0.5 - q2 * q2 - q3 * q3) - a.z(),                                       //
      2 * bx * (0.5 - q3 * q3 - q4 * q4) + 2 * bz * (q2 * q4 - q1 * q3) - m.x(),   //
      2 * bx * (q2 * q3 - q1 * q4) + 2 * bz * (q1 * q2 + q3 * q4) - m.y(),         //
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

/// Heading error (rad) of each estimate against the trial's truth.
std::vector<double> heading_errors(const Trial& t, const std::vector<Quat>& est) {
  std::vector<double> out(t.size());
  for (std::size_t i = 0; i < t.size(); ++i) out[i] = broad_errors(est[i], t.truth[i]).heading;
  return out;
}

std::vector<Quat> run(Madgwick& f, const Trial& t, const Quat& q0) { return run_estimator(f, t, q0); }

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

TEST_CASE("madgwick: the printed objective is zero at the true attitude in the project's convention",
          "[madgwick]") {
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
      const Vec6 column = (printed_objective(plus, b.north, b.up, a, m) - printed_objective(minus, b.north, b.up, a, m)) / 2e-6;
      CHECK((jac.col(c) - column).norm() < 1e-7);
    }
    CHECK(madgwick_jacobian_gravity(q).isApprox(jac.topRows<3>()));

    // What the `_2bx` code computes (b halved inside f_b and J_b) is measurably different
    // from the printed objective's gradient, so the checks above would fail on it.
    const MadgwickFieldReference halved{0.5 * b.north, 0.5 * b.up};
    CHECK((madgwick_gradient_marg(q, halved, a, m) - numeric).norm() > 1e-3);
  }
}

TEST_CASE("madgwick: converges from a 30 degree wrong start at rest", "[madgwick]") {
  SyntheticOptions o = base_options(20.0);
  o.initial_attitude = quat_from_euler(10 * kRadPerDeg, -5 * kRadPerDeg, 40 * kRadPerDeg);
  SECTION("clean sensors") {}
  SECTION("noisy sensors") {
    o.gyro_noise_rad_s = 0.003;
    o.acc_noise_m_s2 = 0.05;
    o.mag_noise_uT = 0.3;
  }
  const Trial t = make_synthetic_trial(o);
  const Quat wrong = quat_multiply(t.truth.front(), quat_exp(Vec3(1, 1, 1).normalized() * 30 * kRadPerDeg));
  Madgwick f(defaults(), t.sensor);
  const auto est = run(f, t, wrong);
  CHECK(broad_errors(est.front(), t.truth.front()).total * kDegPerRad > 29.0);
  // β = 0.1 turns the estimate at about 2β = 0.2 rad/s (11°/s): 30° takes about 3 s.
  CHECK(max_total_error_deg(t, est, 10.0, 20.0) < (o.gyro_noise_rad_s > 0 ? 1.0 : 0.2));
}

TEST_CASE("madgwick: bias drift compensation learns a constant 1 deg/s gyro bias", "[madgwick]") {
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
  double worst_error = 0.0, bias_error_at_30s = 0.0, worst_late_bias_error = 0.0;
  for (std::size_t i = 0; i < t.size(); ++i) {
    f.update(t.samples[i]);
    const double ti = t.samples[i].t;
    if (ti >= 5.0) worst_error = std::max(worst_error, broad_errors(f.attitude(), t.truth[i]).total);
    if (ti <= 30.0) bias_error_at_30s = (f.gyro_bias_rad_s() - bias).norm();
    if (ti >= 100.0) worst_late_bias_error = std::max(worst_late_bias_error, (f.gyro_bias_rad_s() - bias).norm());
  }
  CHECK(worst_error * kDegPerRad < 1.0);
  CHECK(bias_error_at_30s * kDegPerRad < 0.6);        // of 1 °/s: moving towards it
  CHECK(worst_late_bias_error * kDegPerRad < 0.1);    // and within a tenth of it after 100 s

  // Without the integrator (ζ = 0) the estimate stays at zero bias.
  MadgwickParams off;
  off.zeta = 0.0;
  Madgwick g(off, t.sensor);
  run(g, t, t.truth.front());
  CHECK(g.gyro_bias_rad_s().norm() == 0.0);
}

TEST_CASE("madgwick: heading follows a 90 degree turn with a clean magnetometer", "[madgwick]") {
  SyntheticOptions o = base_options(30.0);
  o.initial_attitude = quat_from_euler(0.05, -0.05, 0.3);
  // 90° about the vertical in 10 s (t = 5..15 s), then rest.
  o.body_rate_rad_s = [](double t) { return (t > 5.0 && t <= 15.0) ? Vec3(0, 0, kPi / 20) : Vec3::Zero(); };
  Trial t = make_synthetic_trial(o);
  // The body is nearly level, so body z is nearly vertical: a 5% gyro z scale error makes
  // plain gyro integration end about 4.5° short of the magnetometer's heading.
  for (auto& s : t.samples) s.gyr.z() *= 0.95;
  Madgwick f(defaults(), t.sensor);
  const auto est = run(f, t, t.truth.front());
  const auto heading = heading_errors(t, est);
  const double truth_turn = rotation_angle(quat_multiply(quat_conjugate(t.truth.front()), t.truth.back()));
  CHECK(truth_turn * kDegPerRad == Approx(90.0).margin(0.01));
  CHECK(heading.back() * kDegPerRad < 0.3);
  CHECK(*std::max_element(heading.begin(), heading.end()) * kDegPerRad < 5.0);
}

TEST_CASE("madgwick: is pulled by a 20 s magnetic disturbance (field rotated 30 degrees)", "[madgwick]") {
  // Contrast case: Madgwick has no disturbance rejection, so it follows the disturbed field.
  SyntheticOptions o = base_options(60.0);
  o.initial_attitude = quat_from_euler(0.1, 0.05, 0.7);
  o.body_rate_rad_s = [](double t) { return Vec3(0.1 * std::sin(0.5 * t), 0.1 * std::cos(0.4 * t), 0.0); };
  const Vec3 rotated = quat_from_euler(0, 0, 30 * kRadPerDeg).toRotationMatrix() * kFieldEnu;
  o.mag_disturbance_enu = [rotated](double t) {
    return (t >= 10.0 && t < 30.0) ? Vec3(rotated - kFieldEnu) : Vec3::Zero();
  };
  const Trial t = make_synthetic_trial(o);
  Madgwick f(defaults(), t.sensor);
  const auto est = run(f, t, t.truth.front());
  const auto heading = heading_errors(t, est);
  double worst_before = 0.0, worst_during = 0.0;
  for (std::size_t i = 0; i < t.size(); ++i) {
    const double ti = t.samples[i].t;
    if (ti < 10.0) worst_before = std::max(worst_before, heading[i]);
    if (ti >= 10.0 && ti < 30.0) worst_during = std::max(worst_during, heading[i]);
  }
  CHECK(worst_before * kDegPerRad < 0.5);
  CHECK(worst_during * kDegPerRad > 10.0);
  CHECK(worst_during * kDegPerRad < 31.0);  // it follows the field, it does not diverge
  CHECK(heading.back() * kDegPerRad < 0.5);  // and returns once the field is clean
}

TEST_CASE("madgwick: without a fresh usable magnetometer sample it is the IMU (gravity-only) form",
          "[madgwick]") {
  SyntheticOptions o = base_options(20.0);
  o.body_rate_rad_s = [](double t) { return Vec3(0.3 * std::sin(t), 0.2 * std::cos(0.7 * t), 0.4); };
  o.gyro_noise_rad_s = 0.003;
  o.acc_noise_m_s2 = 0.05;
  const Trial marg = make_synthetic_trial(o);
  Trial six = marg, stale = marg, unusable = marg;
  for (auto& s : six.samples) {
    s.mag.setZero();
    s.mag_fresh = false;
  }
  // A stale (not fresh) reading pointing anywhere must be ignored.
  for (auto& s : stale.samples) {
    s.mag = Vec3(40, -10, 5);
    s.mag_fresh = false;
  }
  for (auto& s : unusable.samples) s.mag = Vec3(std::numeric_limits<double>::quiet_NaN(), 0, 0);
  const Quat q0 = quat_multiply(marg.truth.front(), quat_exp(Vec3(0.2, -0.1, 0.3)));
  Madgwick f(defaults(), marg.sensor);
  const auto ref = run(f, six, q0);
  CHECK(run(f, stale, q0) == ref);
  CHECK(run(f, unusable, q0) == ref);
  MadgwickParams no_mag;
  no_mag.use_magnetometer = 0.0;
  Madgwick g(no_mag, marg.sensor);
  CHECK(run(g, marg, q0) == ref);
  // The IMU form corrects tilt but leaves the initial heading error alone.
  const BroadErrors end = broad_errors(ref.back(), marg.truth.back());
  CHECK(end.inclination * kDegPerRad < 1.0);
  CHECK(end.heading * kDegPerRad > 10.0);
  // With a magnetometer every 10th sample the heading is corrected too (about ten times
  // more slowly: only one step in ten carries the magnetic gradient).
  o.mag_every = 10;
  o.duration_s = 60.0;
  const Trial slow_mag = make_synthetic_trial(o);
  CHECK(broad_errors(run(f, slow_mag, q0).back(), slow_mag.truth.back()).total * kDegPerRad < 1.0);
}

TEST_CASE("madgwick: BROAD regression with default parameters", "[madgwick][broad]") {
  test::check_broad_regression("madgwick", {{"02_undisturbed_slow_rotation_B", 1.64, 1.43, 0.82},
                                            {"07_undisturbed_fast_rotation_B", 4.83, 4.28, 2.25},
                                            {"30_disturbed_stationary_magnet_C", 6.56, 2.18, 6.19}});
}
