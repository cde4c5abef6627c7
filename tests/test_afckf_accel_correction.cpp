// AFCKF part A: the accelerometer corrected for the centrifugal model (eq. 13–15).
#include <catch2/catch.hpp>

#include "afckf_test_support.hpp"

using namespace afckf;
using namespace afckf::afckf_parts;
using afckf::test::inclination_error_deg;

namespace {

constexpr double kSpinRate = 15.5;  // rad/s, the damaged-rotor yaw rate of the paper

/// A constant spin about body z with the IMU at lever arm `r` (m) from the spin axis: the
/// synthetic trial's specific force plus ω × (ω × r) (eq. 10 with ω̇ = 0, fixed sensor).
Trial spinning_trial(const Quat& q0, const Vec3& lever_arm_m, bool noise) {
  SyntheticOptions o;
  o.duration_s = 20.0;
  o.rate_hz = 500.0;
  o.initial_attitude = q0;
  o.body_rate_rad_s = [](double) { return Vec3(0.0, 0.0, kSpinRate); };
  if (noise) afckf::test::realistic_noise(o);
  Trial trial = make_synthetic_trial(o);
  const Vec3 w(0.0, 0.0, kSpinRate);
  for (auto& s : trial.samples) s.acc += w.cross(w.cross(lever_arm_m));
  return trial;
}

}  // namespace

TEST_CASE("afckf A: eq. 13 centrifugal model is w_z^2 times (w1, w2, 0)", "[afckf]") {
  const Vec3 a = centrifugal_acceleration(3.0, 0.01, -0.02);
  CHECK(a.x() == Approx(0.09));
  CHECK(a.y() == Approx(-0.18));
  CHECK(a.z() == 0.0);
  CHECK(centrifugal_acceleration(-3.0, 0.01, -0.02) == a);  // even in the rate
  // Eq. 14–15: subtraction, then division by |g| (not normalisation to unit length), by hand:
  // x (1 − 0.09)/9 = 0.91/9 = 0.1011111, y (2 + 0.18)/9 = 2.18/9 = 0.2422222, z 9/9 = 1.
  const Vec3 cor = corrected_accelerometer(Vec3(1.0, 2.0, 9.0), 3.0, 0.01, -0.02, 1.0 / 9.0);
  CHECK(cor.x() == Approx(0.1011111).epsilon(1e-6));
  CHECK(cor.y() == Approx(0.2422222).epsilon(1e-6));
  CHECK(cor.z() == Approx(1.0).epsilon(1e-15));
}

TEST_CASE("afckf A: with w1 = -r_x, w2 = -r_y the corrected accelerometer is gravity in a spin", "[afckf]") {
  const Vec3 r(0.006, -0.004, 0.0);
  const Quat q0 = quat_from_euler(5.0 * kRadPerDeg, -3.0 * kRadPerDeg, 0.4);
  const Trial trial = spinning_trial(q0, r, /*noise=*/false);
  for (std::size_t i = 0; i < trial.size(); i += 97) {
    const auto& s = trial.samples[i];
    const Vec3 a_cor = corrected_accelerometer(s.acc, s.gyr.z(), -r.x(), -r.y(), 1.0 / trial.sensor.gravity_m_s2);
    const Vec3 up = rotate_earth_to_body(trial.truth[i], Vec3(0, 0, 1));
    CHECK((a_cor - up).norm() < 1e-12);
    // Uncorrected, the lever arm adds 240 m/s² per metre: 1.7 m/s² here, about 10°.
    const Vec3 raw = corrected_accelerometer(s.acc, s.gyr.z(), 0.0, 0.0, 1.0 / trial.sensor.gravity_m_s2);
    CHECK(std::acos(raw.normalized().dot(up)) * kDegPerRad > 9.0);
  }
}

TEST_CASE(
    "afckf A: spinning at 15.5 rad/s the corrected filter holds roll/pitch, the "
    "uncorrected one tilts",
    "[afckf]") {
  // 5.8 mm lever arm: 1.4 m/s² of centrifugal acceleration, small enough that the
  // uncorrected norm (1.01 g) passes the accelerometer gate and corrupts the tilt.
  const Vec3 r(0.005, -0.003, 0.0);
  const Quat q0 = quat_from_euler(4.0 * kRadPerDeg, 2.0 * kRadPerDeg, 1.0);
  const Trial trial = spinning_trial(q0, r, /*noise=*/true);
  const std::size_t after_1s = 500;

  AfckfParams corrected;
  corrected.omega_1_m = -r.x();
  corrected.omega_2_m = -r.y();
  REQUIRE(corrected.validate().empty());
  Afckf with_model(corrected, trial.sensor);
  Afckf without_model(AfckfParams{}, trial.sensor);  // ω₁ = ω₂ = 0
  auto worst_after_1s = [&](Afckf& filter, Start start) {
    return afckf::test::max_inclination_error_deg(afckf::test::run_afckf(filter, trial, q0, start), trial, after_1s);
  };
  // Estimated at the truth (`--init first`): the start-up's running mean holds the first
  // samples, the body-fixed centrifugal term included, which only the model removes.
  const double estimated_corrected = worst_after_1s(with_model, Start::kEstimated);
  const double estimated_plain = worst_after_1s(without_model, Start::kEstimated);
  // Given: the low-pass starts on the true vertical and, turning with the body, averages the
  // body-fixed term out; the model still removes what is left.
  const double worst_plain = worst_after_1s(without_model, Start::kGiven);
  const double worst_corrected = worst_after_1s(with_model, Start::kGiven);
  INFO("max inclination error after 1 s: given start: corrected " << worst_corrected << " deg, uncorrected "
                                                                  << worst_plain << " deg; estimated start: corrected "
                                                                  << estimated_corrected << ", uncorrected "
                                                                  << estimated_plain);
  CHECK(worst_corrected < 0.5);
  CHECK(estimated_corrected < 0.5);
  // Measured 2026-12-22: estimated 0.18° corrected, 1.03° uncorrected; given 0.078° and
  // 0.134°. The model's share is larger where the low-pass holds the term (the start).
  CHECK(estimated_plain > 3.0 * estimated_corrected);
  CHECK(worst_plain > 1.3 * worst_corrected);
  // Roll/pitch of C itself (its quaternion) agree with the output's inclination.
  CHECK(inclination_error_deg(with_model.roll_pitch_quaternion(), trial.truth.back()) < 0.5);
}

TEST_CASE(
    "afckf A ext: the transported low-pass carries an earth-fixed vector through rotation "
    "without lag",
    "[afckf]") {
  // A body turning at up to 3 rad/s about a wandering axis; the samples are the true
  // body-frame up direction, so the low-pass of a vector fixed in the earth must equal it.
  SyntheticOptions o;
  o.duration_s = 5.0;
  o.rate_hz = 500.0;
  o.body_rate_rad_s = [](double t) { return Vec3(2.0 * std::sin(1.3 * t), 1.5 * std::cos(0.8 * t), 2.5); };
  const Trial trial = make_synthetic_trial(o);
  Vec3 lowpass = trial.samples[0].acc / kStandardGravity;
  double worst_deg = 0.0;
  for (std::size_t i = 1; i < trial.size(); ++i) {
    const Vec3 up = trial.samples[i].acc / kStandardGravity;  // noise-free: exactly R^T e_z
    const double dt = 1.0 / o.rate_hz;
    lowpass = transported_lowpass_step(lowpass, up, trial.samples[i].gyr, dt, dt / (1.0 + dt));
    worst_deg = std::max(worst_deg, std::atan2(lowpass.cross(up).norm(), lowpass.dot(up)) * kDegPerRad);
  }
  CHECK(worst_deg < 0.01);
}

TEST_CASE("afckf A ext: the transported low-pass attenuates an acceleration that averages out", "[afckf]") {
  // Level and still, with a horizontal acceleration of 0.3 g at 1 Hz: the raw direction is
  // up to 16.7 deg off; a first-order low-pass with tau = 1 s passes 1/sqrt(1 + (2 pi)^2) of it.
  const double rate_hz = 500.0, dt = 1.0 / rate_hz;
  Vec3 lowpass(0.0, 0.0, 1.0);
  double worst_raw = 0.0, worst_lowpass = 0.0;
  for (int i = 1; i < 10 * 500; ++i) {
    const double t = i * dt;
    const Vec3 sample(0.3 * std::sin(2.0 * kPi * t), 0.0, 1.0);
    lowpass = transported_lowpass_step(lowpass, sample, Vec3::Zero(), dt, LowPassGain(1.0)(dt));
    if (t < 5.0) continue;  // past the start
    worst_raw = std::max(worst_raw, std::atan2(std::abs(sample.x()), sample.z()) * kDegPerRad);
    worst_lowpass = std::max(worst_lowpass, std::atan2(std::abs(lowpass.x()), lowpass.z()) * kDegPerRad);
  }
  INFO("worst direction error: raw " << worst_raw << " deg, low-passed " << worst_lowpass << " deg");
  CHECK(worst_raw > 16.0);
  CHECK(worst_lowpass < 3.0);
}

TEST_CASE(
    "afckf A ext: under sustained oscillating accelerations the low-pass bounds the tilt error by "
    "its residual, which the gate cannot see",
    "[afckf]") {
  // Zero-mean accelerations of 0.3-0.6 g on three axes at 0.7-1.1 Hz (hand-held fast
  // translation): the norm of the specific force passes 1 g many times a second and eq. 35-36
  // accept those samples, whose direction is up to tens of degrees off the vertical. The
  // first-order low-pass leaves a/(ωτ) of each, 0.02-0.05 g at τ = 3 s, and a residual across
  // gravity changes the norm only to second order, so the gate (which tests the low-pass)
  // passes it: the tilt error is that residual's angle, 1-3°. The paper's raw a_cor, gated
  // per sample, is then no worse (2.3° here: its gate closes for most of each second); the
  // difference is on real motion, where the raw gate stays closed for tens of seconds and the
  // tilt drifts with the gyro (docs/afckf.md, BROAD by motion class).
  SyntheticOptions o;
  o.duration_s = 40.0;
  o.rate_hz = 286.0;
  o.body_rate_rad_s = [](double t) { return Vec3(0.3 * std::sin(0.9 * t), 0.25 * std::cos(0.6 * t), 0.2); };
  o.linear_acc_enu_m_s2 = [](double t) -> Vec3 {
    return Vec3(0.6 * std::sin(2.0 * kPi * 0.7 * t), 0.4 * std::sin(2.0 * kPi * 1.1 * t + 1.0),
                0.3 * std::sin(2.0 * kPi * 0.9 * t + 2.0)) *
           kStandardGravity;
  };
  afckf::test::realistic_noise(o);
  const Trial trial = make_synthetic_trial(o);
  auto inclination_rms = [&](double tau_s, Start start = Start::kGiven) {
    AfckfParams p;
    p.acc_lowpass_tau_s = tau_s;
    Afckf filter(p, trial.sensor);
    const auto est = afckf::test::run_afckf(filter, trial, trial.truth[0], start);
    double sum2 = 0.0;
    for (std::size_t i = 0; i < est.size(); ++i) sum2 += std::pow(inclination_error_deg(est[i], trial.truth[i]), 2);
    return std::sqrt(sum2 / static_cast<double>(est.size()));
  };
  const double raw = inclination_rms(0.0), lowpassed = inclination_rms(AfckfParams{}.acc_lowpass_tau_s);
  INFO("inclination RMS: raw a_cor " << raw << " deg, low-passed " << lowpassed << " deg; estimated start: raw "
                                     << inclination_rms(0.0, Start::kEstimated) << ", low-passed "
                                     << inclination_rms(AfckfParams{}.acc_lowpass_tau_s, Start::kEstimated));
  // Measured 2026-12-22 from the given true start: raw 2.06°, low-passed 0.66° (τ = 3 s); from
  // an estimated start at the truth (the start-up alignment running while the tilt error
  // exceeds λ_a) raw 2.31°, low-passed 1.46°. The upper bound is the residual's angle: 0.05 g
  // is 2.9°, and RMS over three axes of different amplitude stays below 4°.
  const double worst_residual_deg = std::atan(0.6 / (2.0 * kPi * 0.7 * AfckfParams{}.acc_lowpass_tau_s)) * kDegPerRad;
  CHECK(lowpassed < 1.5 * worst_residual_deg);
  // The residual is there (the gate does not see it): well above the 0.01-0.03° these noise
  // levels give at rest from a given start (test_contract.cpp).
  CHECK(lowpassed > 0.2);
  CHECK(raw > 1.0);
}
