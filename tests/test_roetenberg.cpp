// `roetenberg` (Roetenberg, Luinge, Baten, Veltink 2005): complementary error-state Kalman
// filter with gyro-offset and Gauss–Markov magnetic-disturbance states: the noise model, the
// covariance, the offset and disturbance states and the learnt field. The scenarios every
// filter runs (wrong start, bias, turn, disturbance, no magnetometer) are in
// test_filter_scenarios.cpp.
#include <catch2/catch.hpp>

#include <Eigen/Eigenvalues>
#include <cmath>

#include "afckf/core/io.hpp"
#include "afckf/core/metrics.hpp"
#include "afckf/core/runner.hpp"
#include "afckf/core/synthetic.hpp"
#include "afckf/filters/builtin.hpp"
#include "afckf/filters/roetenberg.hpp"
#include "broad_regression.hpp"
#include "test_support.hpp"

using namespace afckf;

namespace {

const Vec3 kField(0.0, 20.0, -44.0);  // µT, ENU

SyntheticOptions base_options(double duration_s) {
  SyntheticOptions o;
  o.duration_s = duration_s;
  o.rate_hz = 100.0;
  o.gravity_enu_m_s2 = Vec3(0, 0, -9.81);
  o.earth_field_enu_uT = kField;
  o.gyro_noise_rad_s = 0.002;
  o.acc_noise_m_s2 = 0.02;
  o.mag_noise_uT = 0.2;
  o.initial_attitude = quat_from_euler(0.1, -0.05, 0.7);
  return o;
}

// A slow body-segment motion: a few tens of degrees of wobble on every axis.
Vec3 slow_wobble(double t) { return Vec3(0.2 * std::sin(0.7 * t), 0.15 * std::cos(0.5 * t), 0.3 * std::sin(0.3 * t)); }

struct Run {
  std::vector<Quat> estimates;
  std::vector<Vec3> bias;
  std::vector<Vec3> disturbance;
};

Run run_roetenberg(const Trial& trial, const Quat& q0, const RoetenbergParams& params = {}) {
  Roetenberg filter(params, trial.sensor);
  filter.reset(q0);
  Run r;
  for (const auto& s : trial.samples) {
    filter.update(s);
    r.estimates.push_back(filter.attitude());
    r.bias.push_back(filter.gyro_bias_rad_s());
    r.disturbance.push_back(filter.magnetic_disturbance());
  }
  return r;
}

double max_error_deg(const Trial& t, const std::vector<Quat>& est, double from_s, double to_s = 1e9,
                     double BroadErrors::*which = &BroadErrors::total) {
  double worst = 0.0;
  for (std::size_t i = 0; i < t.size(); ++i)
    if (t.samples[i].t >= from_s && t.samples[i].t < to_s)
      worst = std::max(worst, broad_errors(est[i], t.truth[i]).*which * kDegPerRad);
  return worst;
}

// The field turned by `angle` about up, minus the field: a disturbance that keeps the
// norm and the dip and only rotates the horizontal component.
Vec3 horizontal_rotation_disturbance(double angle) { return Eigen::AngleAxisd(angle, Vec3::UnitZ()) * kField - kField; }

}  // namespace

TEST_CASE("roetenberg: the inclination noise grows with the acceleration magnitude error", "[roetenberg]") {
  const double g = 9.81;
  CHECK(roetenberg_inclination_variance(g, g, 0.05, 5.0) == Approx(0.0025));
  CHECK(roetenberg_inclination_variance(1.3 * g, g, 0.05, 5.0) == Approx(0.0025 + 2.25));
  CHECK(roetenberg_inclination_variance(0.7 * g, g, 0.05, 5.0) == Approx(0.0025 + 2.25));
  CHECK(roetenberg_inclination_variance(1.3 * g, g, 0.05, 0.0) == Approx(0.0025));
}

TEST_CASE("roetenberg: clean data from the true start stays accurate and the covariance stays symmetric PD",
          "[roetenberg]") {
  SyntheticOptions o = base_options(30.0);
  o.body_rate_rad_s = slow_wobble;
  const Trial t = make_synthetic_trial(o);
  // Given (`--init truth`), the start is held, but with its attitude known (zero covariance)
  // the first measurements' noise goes into the gyro offset (σ 0.01 rad/s at the start), whose
  // estimate wanders before it settles: 0.55° at 30 s (with initial_bias_sigma_rad_s = 1e-4
  // it is 0.09°, so it is the offset state's transient). Bounded at 0.75°: a filter that lost
  // the attitude would be degrees off.
  {
    Roetenberg given(RoetenbergParams{}, t.sensor);
    given.reset(o.initial_attitude, Start::kGiven);
    double worst_given = 0.0, worst_first_second = 0.0;
    for (std::size_t i = 0; i < t.size(); ++i) {
      given.update(t.samples[i]);
      const double e = broad_errors(given.attitude(), t.truth[i]).total * kDegPerRad;
      worst_given = std::max(worst_given, e);
      if (i < 100) worst_first_second = std::max(worst_first_second, e);
    }
    CHECK(worst_first_second < 0.1);
    CHECK(worst_given < 0.75);
  }
  // Estimated at the true attitude (as `--init first` from an exact first sample): the start
  // attitude's covariance takes the first measurements, and it stays within 0.5°.
  Roetenberg filter(RoetenbergParams{}, t.sensor);
  filter.reset(o.initial_attitude, Start::kEstimated);
  double worst = 0.0;
  for (std::size_t i = 0; i < t.size(); ++i) {
    filter.update(t.samples[i]);
    worst = std::max(worst, broad_errors(filter.attitude(), t.truth[i]).total * kDegPerRad);
  }
  CHECK(worst < 0.5);
  const auto& p = filter.covariance();
  CHECK((p - p.transpose()).cwiseAbs().maxCoeff() < 1e-15);
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, 9, 9>> eig(p);
  CHECK(eig.eigenvalues().minCoeff() > 0.0);
}

TEST_CASE("roetenberg: the offset state learns a constant 1 deg/s gyro offset", "[roetenberg]") {
  SyntheticOptions o = base_options(120.0);
  const Vec3 bias = kRadPerDeg * Vec3(1.0, -1.0, 1.0);
  o.gyro_bias_rad_s = bias;
  o.body_rate_rad_s = slow_wobble;
  const Trial t = make_synthetic_trial(o);
  const auto r = run_roetenberg(t, o.initial_attitude);
  CHECK((r.bias.back() - bias).norm() * kDegPerRad < 0.05);
}

TEST_CASE("roetenberg: a 90 degree turn is explained by the gyro, not taken for a disturbance", "[roetenberg]") {
  SyntheticOptions o = base_options(40.0);
  o.body_rate_rad_s = [](double t) {
    return (t >= 10.0 && t < 12.0) ? Vec3(0, 0, 0.25 * kPi * (1.0 - std::cos(kPi * (t - 10.0)))) : Vec3::Zero().eval();
  };
  const Trial t = make_synthetic_trial(o);
  const auto r = run_roetenberg(t, o.initial_attitude);
  const Quat turned = quat_multiply(o.initial_attitude, quat_exp(Vec3(0, 0, kPi / 2)));  // body-z turn
  CHECK(rotation_angle(quat_multiply(t.truth.back(), quat_conjugate(turned))) < 2e-3);
  double largest_disturbance = 0.0;
  for (const Vec3& d : r.disturbance) largest_disturbance = std::max(largest_disturbance, d.norm());
  CHECK(largest_disturbance < 1.0);  // µT, against a 48 µT field
}

TEST_CASE("roetenberg: the disturbance state takes up a 20 s magnetic disturbance (horizontal field rotated 30 deg)",
          "[roetenberg]") {
  // A slow body-segment motion throughout; from 20 s to 40 s the horizontal field is turned
  // by 30° (norm and dip unchanged, the hardest case: only the dynamics separate it from a
  // heading change). Step: appears and disappears at once. Ramp: 5 s in, 10 s held, 5 s out.
  SyntheticOptions step = base_options(80.0);
  step.body_rate_rad_s = slow_wobble;
  step.mag_disturbance_enu = [](double t) {
    return (t >= 20.0 && t < 40.0) ? horizontal_rotation_disturbance(30 * kRadPerDeg) : Vec3::Zero().eval();
  };
  SyntheticOptions ramp = step;
  ramp.mag_disturbance_enu = [](double t) {
    const double s = t < 20 ? 0 : t < 25 ? (t - 20) / 5 : t < 35 ? 1 : t < 40 ? (40 - t) / 5 : 0;
    return horizontal_rotation_disturbance(s * 30 * kRadPerDeg);
  };
  // The heading error under a step disturbance is bounded for every filter (against the
  // memoryless accmag, which follows it) in test_filter_scenarios.cpp; here the state.
  for (const SyntheticOptions& o : {step, ramp}) {
    const Trial t = make_synthetic_trial(o);
    const auto r = run_roetenberg(t, o.initial_attitude);
    CHECK(max_error_deg(t, r.estimates, 20.0, 40.0, &BroadErrors::heading) < 5.0);
    // Most of the 10.4 µT disturbance is in the disturbance estimate at its end.
    CHECK(r.disturbance[static_cast<std::size_t>(34.0 * 100)].norm() > 7.0);
  }
}

TEST_CASE("roetenberg: learns the reference field in ENU when the sensor description has none", "[roetenberg]") {
  SyntheticOptions o = base_options(30.0);
  o.body_rate_rad_s = slow_wobble;
  Trial t = make_synthetic_trial(o);
  t.sensor.earth_field_enu = Vec3::Zero();  // unknown field; field_norm stays known
  Roetenberg filter(RoetenbergParams{}, t.sensor);
  filter.reset(o.initial_attitude);
  for (int i = 0; i < 5; ++i) filter.update(t.samples[i]);
  CHECK(filter.reference_field_enu() == Vec3::Zero());  // still learning
  double worst = 0.0;
  for (std::size_t i = 5; i < t.size(); ++i) {
    filter.update(t.samples[i]);
    worst = std::max(worst, broad_errors(filter.attitude(), t.truth[i]).total * kDegPerRad);
  }
  CHECK((filter.reference_field_enu() - kField).norm() < 0.3);
  CHECK(filter.reference_field_enu().norm() == Approx(kField.norm()).epsilon(1e-12));  // scaled to field_norm
  CHECK(worst < 1.0);
}

TEST_CASE("roetenberg: BROAD regression on three trials with default parameters", "[roetenberg][broad]") {
  // Its trials, their total / heading / inclination RMSE measured to 4 decimals with the command
  // that gave them, and the two-sided band (0.005 deg) with the reason for it:
  // tests/data/regression_numbers.json, "broad_regression".
  test::check_broad_regression("roetenberg");
}
