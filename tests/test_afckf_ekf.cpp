// AFCKF part C: the additive EKF on the quaternion (eq. 25–38 and the AEKF algorithm).
#include <catch2/catch.hpp>

#include <Eigen/Eigenvalues>

#include "afckf_test_support.hpp"

using namespace afckf;
using namespace afckf::afckf_parts;

namespace {

Vec4 random_quaternion(NormalSource& n) {
  Vec4 q(n(), n(), n(), n());
  return q / q.norm();
}

double min_eigenvalue(const Mat4& p) {
  return Eigen::SelfAdjointEigenSolver<Mat4>(p, Eigen::EigenvaluesOnly).eigenvalues().minCoeff();
}

}  // namespace

TEST_CASE("afckf C: eq. 26/31 prediction integrates q_dot = 1/2 q (x) (0, w)", "[afckf]") {
  const Vec4 q = to_wxyz(quat_from_euler(0.2, -0.1, 0.7));
  const Vec3 w(0.4, -0.3, 0.9);
  const double dt = 1e-3;
  const Vec4 predicted = predict_quaternion(q, w, dt);
  const Vec4 exact = to_wxyz(quat_multiply(from_wxyz(q), quat_exp(w * dt)));
  CHECK(std::abs(predicted.norm() - 1.0) < 1e-14);
  CHECK((predicted - exact).norm() < 1e-6);  // first-order step: O((|w| dt)^2)
  // Xi(q) v is q (x) [0, v].
  const Vec4 xi_v = xi_matrix(q) * w;
  const Vec4 product = to_wxyz(quat_multiply(from_wxyz(q), quat_pure(w)));
  CHECK((xi_v - product).norm() < 1e-14);
}

TEST_CASE("afckf C: eq. 31 Q equals (dt^2/4) Xi diag(sigma^2) Xi^T, eq. 33 R in closed form", "[afckf]") {
  NormalSource n(21);
  const Vec4 q = random_quaternion(n);
  const double dt = 0.005, sigma = 0.003;
  const Mat43 xi = xi_matrix(q);
  const Mat4 explicit_q = (dt * dt / 4.0) * xi * (sigma * sigma * Mat3::Identity()) * xi.transpose();
  CHECK((process_noise(q, dt, sigma) - explicit_q).norm() < 1e-20);
  CHECK((process_noise(q, dt, sigma) * q).norm() < 1e-20);  // no noise along q

  // Eq. 33, R = (μ σ/‖∇f‖)² J_gᵀ J_g, at q = identity worked out by hand: there ∂f_g/∂x =
  // [2z, 2w, −4x] = [0, 2, 0] and ∂f_g/∂y = [−2w, 2z, −4y] = [−2, 0, 0] while ∂f_g/∂w and
  // ∂f_g/∂z vanish, so J_gᵀ J_g = diag(0, 4, 4, 0); with μ = 0.002, ‖∇f‖ = 0.05, σ = 0.005 g
  // the scale is (0.002 · 0.005 / 0.05)² = (2e-4)² = 4e-8, and R = diag(0, 1.6e-7, 1.6e-7, 0).
  const double mu = 0.002, gnorm = 0.05, sig_g = 0.005;
  const Mat4 r_identity = measurement_noise(gravity_jacobian(Vec4(1, 0, 0, 0)), mu, gnorm, sig_g);
  Mat4 expected_r = Mat4::Zero();
  expected_r(1, 1) = expected_r(2, 2) = 1.6e-7;
  CHECK((r_identity - expected_r).cwiseAbs().maxCoeff() < 1e-21);
  // At any unit q: a rotation by ε about a horizontal earth axis moves q by (ε/2) t along the
  // unit tangent t = [0, e] ⊗ q and turns the body-frame up direction by ε, so |J_g t| = 2 and
  // tᵀ R t = 4 · 4e-8 = 1.6e-7; about the vertical the up direction does not move: R says
  // nothing about yaw (eq. 22's J_g annihilates that direction).
  const Mat4 r = measurement_noise(gravity_jacobian(q), mu, gnorm, sig_g);
  const Vec4 about_x = to_wxyz(quat_multiply(Quat(0, 1, 0, 0), from_wxyz(q)));
  const Vec4 about_y = to_wxyz(quat_multiply(Quat(0, 0, 1, 0), from_wxyz(q)));
  const Vec4 about_z = to_wxyz(quat_multiply(Quat(0, 0, 0, 1), from_wxyz(q)));
  CHECK(about_x.dot(r * about_x) == Approx(1.6e-7).epsilon(1e-12));
  CHECK(about_y.dot(r * about_y) == Approx(1.6e-7).epsilon(1e-12));
  CHECK((r * about_z).norm() < 1e-18);
}

TEST_CASE("afckf C: eq. 35-38 gate: width in closed form, the squared-norm test equals |xi| <= lambda", "[afckf]") {
  // Eq. 38 as read, λ = α ‖Σ_a [1 1 1]ᵀ‖ / |g| = α √3 σ / |g|: for α = 3, σ = 0.05 m/s², |g| =
  // 9.81 m/s², 3 · 1.7320508 · 0.05 / 9.81 = 0.2598076 / 9.81 = 0.02648396 (2.6 % of g).
  const double lambda = accelerometer_gate_width(3.0, 0.05, 9.81);
  CHECK(lambda == Approx(0.02648396).epsilon(1e-6));
  const AccelerometerGate gate(lambda);
  CHECK(gate.open(Vec3(0, 0, 1.0)));
  CHECK(gate.open(Vec3(0, 0, 1.0 + 0.9 * lambda)));
  CHECK(gate.open(Vec3(0, 0, 1.0 - 0.9 * lambda)));
  CHECK_FALSE(gate.open(Vec3(0, 0, 1.0 + 1.1 * lambda)));
  CHECK_FALSE(gate.open(Vec3(0, 0, 1.0 - 1.1 * lambda)));
  CHECK_FALSE(gate.open(Vec3(0.5, 0, 1.0)));  // ‖a‖ = 1.118: ξ = 0.118 > λ
  CHECK_FALSE(gate.open(Vec3::Zero()));
  CHECK_FALSE(gate.open(Vec3(0, std::numeric_limits<double>::quiet_NaN(), 1.0)));
  // A gate wider than 1 g: the lower bound is 0, every vector up to 1 + λ passes.
  CHECK(AccelerometerGate(1.5).open(Vec3(0, 0, 0.01)));
  CHECK_FALSE(AccelerometerGate(1.5).open(Vec3(0, 0, 2.6)));
  // Against eq. 36 as printed (with the square root) on random vectors whose norm is not
  // within rounding of 1 ± λ, where the two may differ.
  NormalSource n(22);
  for (int k = 0; k < 20000; ++k) {
    const Vec3 a = n.vec3(1.0).normalized() * (1.0 + 0.1 * (2.0 * n.uniform01() - 1.0));
    const double xi = a.norm() - 1.0;
    if (std::abs(std::abs(xi) - lambda) < 1e-12) continue;
    CHECK(gate.open(a) == (std::abs(xi) <= lambda));
  }
}

TEST_CASE("afckf C: the update is the same for q_grad and -q_grad (hemisphere)", "[afckf]") {
  const Vec4 q0 = to_wxyz(quat_from_euler(0.1, 0.2, 0.3));
  const Vec4 meas = to_wxyz(quat_from_euler(0.12, 0.18, 0.3));
  const Mat4 p0 = 1e-4 * Mat4::Identity();
  const Mat4 r = 1e-4 * Mat4::Identity();
  Vec4 qa = q0, qb = q0;
  Mat4 pa = p0, pb = p0;
  REQUIRE(ekf_update(qa, pa, meas, r));
  REQUIRE(ekf_update(qb, pb, Vec4(-meas), r));
  CHECK((qa - qb).norm() < 1e-15);
  CHECK((pa - pb).norm() < 1e-20);
  // With P = R = p I the gain is K = P (P + R + tr(P + R) q qᵀ)⁻¹ = ½ (I − 0.8 q qᵀ):
  // half way in the tangent directions, (almost) no weight along q itself (the radial
  // direction carries no attitude information; see ekf_update).
  const Mat4 k = 0.5 * (Mat4::Identity() - 0.8 * q0 * q0.transpose());
  const Vec4 expected = (q0 + k * (meas - q0)).normalized();
  CHECK((qa - expected).norm() < 1e-9);
  CHECK((pa - (p0 - k * p0)).norm() < 1e-12);
  // In the tangent plane that is the half-way point.
  CHECK(rotation_angle(quat_multiply(from_wxyz(qa), quat_conjugate(from_wxyz((q0 + meas).normalized())))) < 1e-6);
}

TEST_CASE("afckf C: at rest with realistic noise roll/pitch error < 0.5 deg after 10 s", "[afckf]") {
  SyntheticOptions o;
  o.duration_s = 15.0;
  o.rate_hz = 200.0;
  o.initial_attitude = quat_from_euler(0.3, -0.2, 1.0);
  afckf::test::realistic_noise(o);
  const Trial trial = make_synthetic_trial(o);
  Afckf filter(AfckfParams{}, trial.sensor);
  // Start 10° off in roll and pitch (as from a poor first sample).
  const Quat start = quat_from_euler(0.3 + 7 * kRadPerDeg, -0.2 - 7 * kRadPerDeg, 1.0);
  const auto est = afckf::test::run_afckf(filter, trial, start, Start::kEstimated);
  CHECK(afckf::test::inclination_error_deg(est[0], trial.truth[0]) > 9.0);
  CHECK(afckf::test::max_inclination_error_deg(est, trial, 2000) < 0.5);
}

TEST_CASE("afckf C: the gate skips updates under a sustained 0.5 g horizontal acceleration", "[afckf]") {
  SyntheticOptions o;
  o.duration_s = 10.0;
  o.rate_hz = 200.0;
  o.body_rate_rad_s = [](double t) { return Vec3(0.05 * std::sin(t), 0.04 * std::cos(t), 0.1); };
  o.linear_acc_enu_m_s2 = [](double t) { return t >= 1.0 ? Vec3(0.5 * kStandardGravity, 0.0, 0.0) : Vec3::Zero(); };
  afckf::test::realistic_noise(o);
  const Trial trial = make_synthetic_trial(o);

  // Eq. 35–36 on the raw â_cor (extension A off): the gate as printed. The default gate tests
  // the low-pass, which turns towards the apparent vertical over τ and passes the gate until
  // its norm leaves it: below.
  AfckfParams raw_gate;
  raw_gate.acc_lowpass_tau_s = 0.0;
  raw_gate.alignment_s = 0.0;  // the start-up's last sample is the first one accelerated
  Afckf gated(raw_gate, trial.sensor);
  gated.reset(trial.truth[0]);
  std::size_t accepted_before = 0, accepted_during = 0;
  double worst = 0.0;
  for (std::size_t i = 0; i < trial.size(); ++i) {
    gated.update(trial.samples[i]);
    const bool during = trial.samples[i].t >= 1.0;
    if (gated.accelerometer_accepted()) ++(during ? accepted_during : accepted_before);
    worst = std::max(worst, afckf::test::inclination_error_deg(gated.attitude(), trial.truth[i]));
  }
  CHECK(accepted_before > 150);  // the gate is open at rest (most of the first 200 samples)
  CHECK(accepted_during == 0);   // and closed throughout the acceleration
  CHECK(worst < 0.3);            // the estimate follows the gyro instead

  // The defaults: the low-pass passes the gate while |‖LP‖ − 1| ≤ λ_a, i.e. while it is
  // within acos(1/(1 + λ_a)) ≈ 13° of gravity, so the onset of a sustained acceleration is let
  // in and the tilt follows it at the EKF's rate until the low-pass's norm closes the gate.
  // Measured when written: 4.5° worst. The bound: more than the raw gate's 0.3°, less than
  // the low-pass's 13° at the gate's edge.
  Afckf defaults(AfckfParams{}, trial.sensor);
  const auto est_defaults = afckf::test::run_afckf(defaults, trial, trial.truth[0]);
  const double worst_defaults = afckf::test::max_inclination_error_deg(est_defaults, trial, 0);
  INFO("worst tilt error with the default low-pass gate: " << worst_defaults << " deg");
  CHECK(worst_defaults > 1.0);
  CHECK(worst_defaults < 13.0);

  // A gate too wide to reject it: the filter tilts towards the apparent vertical (26.6°).
  AfckfParams wide = raw_gate;
  wide.alpha_acc = 50.0;
  Afckf ungated(wide, trial.sensor);
  const auto est = afckf::test::run_afckf(ungated, trial, trial.truth[0]);
  CHECK(afckf::test::inclination_error_deg(est.back(), trial.truth.back()) > 5.0);
}

TEST_CASE("afckf C: the gate hold time rejects brief crossings of 1 g under a sustained acceleration", "[afckf]") {
  // 0.5 g east, and a vertical acceleration swinging through the value at which ‖f‖ = g
  // (a_z = (√0.75 − 1) g) four times a second: at each crossing eq. 35–36 open the gate for
  // a few samples whose accelerometer direction is 30° off the vertical. (It starts 0.2 g
  // away from that value: a disturbance that begins exactly at ‖f‖ = g inherits the hold
  // time of the rest before it.)
  SyntheticOptions o;
  o.duration_s = 10.0;
  o.rate_hz = 200.0;
  o.body_rate_rad_s = [](double t) { return Vec3(0.05 * std::sin(t), 0.04 * std::cos(t), 0.1); };
  o.linear_acc_enu_m_s2 = [](double t) {
    if (t < 1.0) return Vec3::Zero().eval();
    const double az = (std::sqrt(0.75) - 1.0 + 0.2 * std::cos(2.0 * kPi * 2.0 * (t - 1.0))) * kStandardGravity;
    return Vec3(0.5 * kStandardGravity, 0.0, az);
  };
  afckf::test::realistic_noise(o);
  const Trial trial = make_synthetic_trial(o);
  auto run = [&](double hold_s, std::size_t* accepted_before, std::size_t* accepted_during) {
    AfckfParams p;
    p.gate_hold_s = hold_s;
    p.acc_lowpass_tau_s = 0.0;  // eq. 35–36 on the raw â_cor, whose crossings the hold is for
    p.alignment_s = 0.0;        // (the start-up ends on the first accelerated sample)
    Afckf filter(p, trial.sensor);
    filter.reset(trial.truth[0]);
    double worst = 0.0;
    for (std::size_t i = 0; i < trial.size(); ++i) {
      filter.update(trial.samples[i]);
      if (filter.accelerometer_accepted()) ++(trial.samples[i].t >= 1.0 ? *accepted_during : *accepted_before);
      worst = std::max(worst, afckf::test::inclination_error_deg(filter.attitude(), trial.truth[i]));
    }
    return worst;
  };
  std::size_t before_paper = 0, during_paper = 0, before_hold = 0, during_hold = 0;
  const double worst_paper = run(0.0, &before_paper, &during_paper);  // eq. 35–36 as printed
  const double worst_hold = run(0.05, &before_hold, &during_hold);
  INFO("accepted during the manoeuvre: paper " << during_paper << ", hold " << during_hold << "; worst tilt error "
                                               << worst_paper << " vs " << worst_hold << " deg");
  CHECK(during_paper > 20);  // the crossings pass the per-sample gate ...
  CHECK(worst_paper > 2.0);  // ... and pull the tilt towards the apparent vertical
  CHECK(during_hold == 0);   // 50 ms hold: none of them does
  CHECK(worst_hold < 0.3);   // and the estimate follows the gyro
  CHECK(before_hold > 150);  // at rest the gate still opens
}

TEST_CASE("afckf C: P stays symmetric positive definite over 10^6 steps", "[afckf]") {
  SensorDescription sensor;
  sensor.imu_rate_hz = 200.0;
  sensor.has_mag = true;
  sensor.field_norm = Vec3(0.09, 19.06, -45.13).norm();
  Afckf filter(AfckfParams{}, sensor);
  filter.reset(Quat::Identity());
  NormalSource n(33);
  Quat truth = Quat::Identity();
  const double dt = 1.0 / sensor.imu_rate_hz;
  const Vec3 field(0.09, 19.06, -45.13);
  MargSample s;
  double worst_min_eig = 1.0, worst_asym = 0.0;
  for (int k = 0; k < 1000000; ++k) {
    const double t = k * dt;
    // Varied motion: slow tumbling, bursts of fast rotation, rest, accelerations.
    const double phase = std::fmod(t, 60.0);
    Vec3 w = phase < 20   ? Vec3(0.5 * std::sin(t), 0.7 * std::cos(0.3 * t), 0.4 * std::sin(0.1 * t))
             : phase < 30 ? Vec3(3.0 * std::sin(2 * t), -2.0, 6.0 * std::cos(t))
             : phase < 40 ? Vec3::Zero()
                          : Vec3(0.0, 0.0, 15.5);
    truth = (truth * quat_exp(w * dt)).normalized();
    const Vec3 lin = phase > 45 && phase < 50 ? Vec3(3.0, -2.0, 1.0) : Vec3::Zero();
    s.t = t;
    s.gyr = w + n.vec3(0.002);
    s.acc = rotate_earth_to_body(truth, lin + Vec3(0, 0, kStandardGravity)) + n.vec3(0.05);
    s.mag = rotate_earth_to_body(truth, field) + n.vec3(0.5);
    s.mag_fresh = true;
    filter.update(s);
    if (k % 1000 == 999) {
      const Mat4& p = filter.covariance();
      worst_asym = std::max(worst_asym, (p - p.transpose()).cwiseAbs().maxCoeff());
      worst_min_eig = std::min(worst_min_eig, min_eigenvalue(p));
    }
  }
  const Mat4& p = filter.covariance();
  INFO("final P diagonal " << p.diagonal().transpose() << ", smallest eigenvalue seen " << worst_min_eig);
  CHECK(p.allFinite());
  CHECK(worst_asym == 0.0);
  CHECK(worst_min_eig > 0.0);
  CHECK(min_eigenvalue(p) > 0.0);
  // And the estimate itself is still sane after 5000 s of this.
  CHECK(afckf::test::inclination_error_deg(filter.attitude(), truth) < 3.0);
}

TEST_CASE("afckf C: the measurement's yaw is turned onto the prediction's, its tilt kept", "[afckf]") {
  NormalSource n(41);
  for (int k = 0; k < 50; ++k) {
    const Vec4 pred = random_quaternion(n);
    // A measurement that differs by a tilt and a yaw (as q_∇ from q_{t−1} does).
    const Quat swing = quat_exp(Vec3(0.02 * n(), 0.02 * n(), 0.0));
    const Quat twist = quat_exp(Vec3(0.0, 0.0, 0.3 * n()));
    const Vec4 meas = to_wxyz(quat_multiply(quat_multiply(twist, swing), from_wxyz(pred)));
    const Vec4 aligned = align_measurement_yaw(meas, pred);
    // Tilt (body-frame gravity direction) unchanged: all the accelerometer measured.
    CHECK((gravity_direction_body(aligned) - gravity_direction_body(meas)).norm() < 1e-12);
    // What is left between prediction and measurement is a pure swing (no earth-z part).
    const Quat d = quat_multiply(from_wxyz(pred), quat_conjugate(from_wxyz(aligned)));
    CHECK(std::abs(d.z()) < 1e-12);
    CHECK(rotation_angle(d) == Approx(rotation_angle(swing)).epsilon(1e-6));
  }
}

TEST_CASE("afckf C: the first sample after reset (dt = 0, mu = 0) keeps P0", "[afckf]") {
  SensorDescription sensor;
  sensor.imu_rate_hz = 100.0;
  AfckfParams p;
  p.p0 = 0.25;
  Afckf filter(p, sensor);
  filter.reset(quat_from_euler(0.1, 0.0, 0.0), Start::kEstimated);  // a given start has P0 = 0
  // P0 = p0 (I - q0 q0^T): "large" in the three directions a unit quaternion can move,
  // none along q0 itself (as Q_t of eq. 31; a radial variance has no attitude meaning and,
  // once q has turned, leaks into the tilt directions and makes the gain meaningless).
  const Vec4 q0 = to_wxyz(quat_from_euler(0.1, 0.0, 0.0));
  const Mat4 p0 = 0.25 * (Mat4::Identity() - q0 * q0.transpose());
  MargSample s;
  s.t = 3.0;
  s.gyr = Vec3(0.1, 0.2, 0.3);
  s.acc = Vec3(0.0, 0.0, kStandardGravity);
  filter.update(s);
  CHECK(filter.covariance() == p0);
  CHECK_FALSE(filter.accelerometer_accepted());
  CHECK(filter.attitude().isApprox(quat_from_euler(0.1, 0.0, 0.0), 1e-14));
  s.t = 3.01;
  filter.update(s);  // now a real step: the update runs and P shrinks
  CHECK(filter.accelerometer_accepted());
  CHECK(filter.covariance().trace() < 1.0);
}

TEST_CASE("afckf C: the LDLt factor reproduces S, rejects non-SPD, the gain is P S^-1", "[afckf]") {
  NormalSource normal(2024);
  for (int trial = 0; trial < 500; ++trial) {
    Eigen::Matrix4d a, b;
    for (int i = 0; i < 4; ++i)
      for (int j = 0; j < 4; ++j) {
        a(i, j) = normal();
        b(i, j) = normal();
      }
    const double scale = std::pow(10.0, -12.0 + 12.0 * normal.uniform01());
    Mat4 s = scale * (a * a.transpose());
    s.diagonal().array() += 1e-3 * scale;
    const Mat4 p = scale * (b * b.transpose());  // symmetric, like P
    Mat4 factor;
    REQUIRE(ldlt_factor(s, &factor));
    Mat4 l = factor.triangularView<Eigen::StrictlyLower>();
    l.diagonal().setOnes();
    const Mat4 d = factor.diagonal().asDiagonal();
    CHECK((l * d * l.transpose() - s).norm() <= 1e-12 * s.norm());
    CHECK((factor.triangularView<Eigen::StrictlyUpper>().toDenseMatrix()).isZero(0.0));
    const Mat4 expected = p * s.inverse();
    CHECK((kalman_gain(p, factor) - expected).norm() <= 1e-9 * expected.norm());
  }
  Mat4 factor;
  Mat4 indefinite = Mat4::Identity();
  indefinite(2, 2) = -1e-9;
  CHECK_FALSE(ldlt_factor(indefinite, &factor));
  CHECK_FALSE(ldlt_factor(Mat4::Zero(), &factor));
  Mat4 with_nan = Mat4::Identity();
  with_nan(3, 1) = with_nan(1, 3) = std::numeric_limits<double>::quiet_NaN();
  CHECK_FALSE(ldlt_factor(with_nan, &factor));
}

TEST_CASE(
    "afckf C ext: the tilt-only update is a swing and keeps P's heading variance, the printed "
    "one collapses it",
    "[afckf]") {
  const Vec4 q = to_wxyz(quat_from_euler(0.2, -0.1, 0.7));
  // A measurement off in tilt and in heading, and a P with tilt-heading cross terms.
  const Vec4 meas = to_wxyz(quat_multiply(quat_from_euler(0.03, -0.02, 0.05), from_wxyz(q)));
  const Vec4 e_h(-q[3], -q[2], q[1], q[0]);
  Mat4 p = 1e-4 * (Mat4::Identity() - q * q.transpose());
  p += 3e-5 * (e_h * Vec4(-q[1], q[0], -q[3], q[2]).transpose() + Vec4(-q[1], q[0], -q[3], q[2]) * e_h.transpose());
  const GradientStep step = gradient_descent_step(q, Vec3(0.02, -0.03, 1.0).normalized(), 0.01);
  REQUIRE(step.valid);
  const double r_scale = 0.01 * 0.005 / step.gradient_norm;
  const Mat4 r = measurement_noise(step.jacobian, 0.01, step.gradient_norm, 0.005);

  Vec4 q_tilt = q;
  Mat4 p_tilt = p;
  REQUIRE(ekf_update_tilt(q_tilt, p_tilt, meas, step.jacobian, r_scale));
  Vec4 q_paper = q;
  Mat4 p_paper = p;
  REQUIRE(ekf_update(q_paper, p_paper, align_measurement_yaw(meas, q), r));

  // The update as a rotation in the earth frame, q_new ⊗ q*: its component about the vertical.
  auto twist = [&](const Vec4& q_new) {
    return std::abs(quat_multiply_wxyz(q_new, Vec4(q[0], -q[1], -q[2], -q[3]))[3]);
  };
  auto heading_variance = [&](const Vec4& qq, const Mat4& pp) {
    const Vec4 h(-qq[3], -qq[2], qq[1], qq[0]);
    return h.dot(pp * h);
  };
  CHECK(afckf::test::inclination_error_deg(from_wxyz(q_tilt), from_wxyz(q)) > 1.0);
  // Both are swings (the printed one because R_t, zero along the heading, pins it to the
  // aligned measurement's); the printed one pays for that by treating the heading as
  // measured: its P along the heading collapses.
  INFO("twist about the vertical: tilt-only " << twist(q_tilt) << ", printed " << twist(q_paper));
  CHECK(twist(q_tilt) < 1e-12);
  CHECK(twist(q_paper) < 1e-12);
  const double before = heading_variance(q, p);
  CHECK(heading_variance(q_tilt, p_tilt) > 0.5 * before);
  CHECK(heading_variance(q_paper, p_paper) < 1e-3 * before);
  // P stays symmetric positive semi-definite (it has no variance along q itself).
  CHECK((p_tilt - p_tilt.transpose()).norm() == 0.0);
  CHECK(Eigen::SelfAdjointEigenSolver<Mat4>(p_tilt).eigenvalues().minCoeff() > -1e-15);
}

TEST_CASE(
    "afckf C ext: while the body keeps turning the printed update stops correcting the tilt, "
    "the tilt-only update does not",
    "[afckf]") {
  // A 10 deg tilt error while turning at 2-4 rad/s about a wandering axis (fast rotation).
  SyntheticOptions o;
  o.duration_s = 30.0;
  o.rate_hz = 286.0;
  o.body_rate_rad_s = [](double t) {
    return Vec3(2.5 * std::sin(0.9 * t), 2.0 * std::cos(0.7 * t + 1.0), 1.5 * std::sin(0.5 * t + 2.0));
  };
  afckf::test::realistic_noise(o);
  const Trial trial = make_synthetic_trial(o);
  const Quat start = quat_multiply(quat_from_euler(7.0 * kRadPerDeg, -7.0 * kRadPerDeg, 0.0), trial.truth[0]);
  auto late_inclination = [&](double tilt_only) {
    AfckfParams p;
    p.tilt_only_update = tilt_only;
    Afckf filter(p, trial.sensor);
    const auto est = afckf::test::run_afckf(filter, trial, start, Start::kEstimated);
    return afckf::test::max_inclination_error_deg(est, trial, est.size() / 2);  // the last 15 s
  };
  const double printed = late_inclination(0.0), tilt_only = late_inclination(1.0);
  INFO("largest inclination error over the last 15 s: printed update " << printed << " deg, tilt-only " << tilt_only
                                                                       << " deg");
  CHECK(tilt_only < 1.0);
  CHECK(printed > 2.0 * tilt_only);
}
