// The VQF filter (filters/vqf.hpp): the strapdown and inclination parts, rest and motion bias estimation, magnetic
// disturbance rejection and acceptance of a new field, the 6D/9D split, the two ways to start, and the BROAD figures of
// the reference implementation. The scenarios every filter runs are in test_filter_scenarios.cpp.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <functional>

#include "afckf/core/io.hpp"
#include "afckf/io/trial.hpp"
#include "afckf/core/metrics.hpp"
#include "afckf/core/runner.hpp"
#include "afckf/core/synthetic.hpp"
#include "afckf/filters/builtin.hpp"
#include "afckf/filters/vqf.hpp"
#include "regression_numbers.hpp"
#include "test_support.hpp"

using namespace afckf;
using afckf::test::broad_trial;
using afckf::test::require_broad_data;

namespace {

constexpr double kRate = 200.0;

SyntheticOptions base_options(double duration_s) {
  SyntheticOptions o;
  o.duration_s = duration_s;
  o.rate_hz = kRate;
  o.gyro_noise_rad_s = 0.002;
  o.acc_noise_m_s2 = 0.03;
  o.mag_noise_uT = 0.2;
  return o;
}

/// Runs `filter` over `trial` from `q0`, calling `at_sample(index, filter)` after each update.
void run_with(Vqf& filter, const Trial& trial, const Quat& q0,
              const std::function<void(std::size_t, Vqf&)>& at_sample) {
  filter.reset(q0);
  for (std::size_t i = 0; i < trial.samples.size(); ++i) {
    filter.update(trial.samples[i]);
    at_sample(i, filter);
  }
}

double heading_error_deg(const Quat& estimate, const Quat& truth) {
  return broad_errors(estimate, truth).heading * kDegPerRad;
}

/// Steady rotation about the vertical at 30 °/s with a fixed 20° tilt: enough motion for the
/// acceptance of a new field (mag_new_min_gyr_rad_s = 20 °/s), and a field whose norm and
/// dip stay constant in the earth frame.
SyntheticOptions turning_options(double duration_s) {
  SyntheticOptions o = base_options(duration_s);
  o.initial_attitude = quat_from_euler(20.0 * kRadPerDeg, 0.0, 0.0);
  const Vec3 vertical_in_body = rotate_earth_to_body(o.initial_attitude, Vec3::UnitZ());
  o.body_rate_rad_s = [vertical_in_body](double) { return vertical_in_body * (30.0 * kRadPerDeg); };
  return o;
}

}  // namespace

TEST_CASE("vqf: at rest the bias is detected and learnt within 5 s, and rest is not detected while turning", "[vqf]") {
  SyntheticOptions o = base_options(30.0);
  o.initial_attitude = quat_from_euler(0.3, -0.2, 1.0);
  // 5 s of motion, then rest.
  o.body_rate_rad_s = [](double t) -> Vec3 {
    return t < 5.0 ? Vec3(Vec3(0.4, -0.3, 0.5) * std::sin(2.0 * t)) : Vec3(Vec3::Zero());
  };
  const Vec3 bias = Vec3(0.8, -0.5, 1.2) * kRadPerDeg;  // within the 2 °/s bias range
  o.gyro_bias_rad_s = bias;
  const Trial trial = make_synthetic_trial(o);
  Vqf vqf(VqfParams{}, trial.sensor);
  bool rest_while_moving = false;
  double first_rest_s = -1.0;
  double error_at_rest_plus_5s = 1.0;
  run_with(vqf, trial, trial.truth.front(), [&](std::size_t i, Vqf& f) {
    const double t = trial.samples[i].t;
    const bool rest = f.state().rest_detected;
    if (t < 5.0 && rest) rest_while_moving = true;
    if (rest && first_rest_s < 0.0) first_rest_s = t;
    if (first_rest_s > 0.0 && std::abs(t - (first_rest_s + 5.0)) < 0.5 / kRate)
      error_at_rest_plus_5s = (f.state().gyro_bias_rad_s - bias).cwiseAbs().maxCoeff();
  });
  CHECK_FALSE(rest_while_moving);
  // Rest needs the low-pass references (0.5 s) to settle after the motion, about 1 s, and
  // then rest_min_time_s = 1.5 s of steady gyro and accelerometer.
  CHECK(first_rest_s > 6.5);
  CHECK(first_rest_s < 8.5);
  CHECK(vqf.state().rest_detected);
  // Every axis, the vertical included (no magnetometer needed at rest).
  CHECK(error_at_rest_plus_5s < 0.05 * kRadPerDeg);
  CHECK((vqf.state().gyro_bias_rad_s - bias).cwiseAbs().maxCoeff() < 0.03 * kRadPerDeg);
}

TEST_CASE("vqf: in motion the bias is learnt from the inclination correction, and switching that off loses it",
          "[vqf]") {
  SyntheticOptions o = base_options(200.0);
  o.with_mag = false;
  o.initial_attitude = quat_from_euler(0.1, 0.2, 1.0);
  o.body_rate_rad_s = [](double t) {
    return Vec3(0.6 * std::sin(0.31 * t), 0.5 * std::cos(0.23 * t), 0.4 * std::sin(0.17 * t + 1.0));
  };
  const Vec3 bias = Vec3(0.6, -0.48, 0.64) * kRadPerDeg;
  o.gyro_bias_rad_s = bias;
  const Trial trial = make_synthetic_trial(o);
  Vqf with(VqfParams{}, trial.sensor);
  VqfParams off_params;
  off_params.motion_bias_estimation = false;
  Vqf without(off_params, trial.sensor);
  run_with(with, trial, trial.truth.front(), [](std::size_t, Vqf&) {});
  run_with(without, trial, trial.truth.front(), [](std::size_t, Vqf&) {});
  CHECK_FALSE(with.state().rest_detected);
  const double learnt = (with.state().gyro_bias_rad_s - bias).norm();
  CHECK(learnt < 0.1 * kRadPerDeg);
  CHECK(without.state().gyro_bias_rad_s.norm() == 0.0);
  // The learnt bias shows in the inclination.
  const ErrorMetrics m_with = compute_metrics(trial, run_estimator(with, trial, trial.truth.front()));
  const ErrorMetrics m_without = compute_metrics(trial, run_estimator(without, trial, trial.truth.front()));
  CHECK(m_with.inclination_rmse_deg < m_without.inclination_rmse_deg);
}

TEST_CASE("vqf: a 10 s magnetic disturbance is detected and rejected, without rejection the heading follows it",
          "[vqf]") {
  SyntheticOptions o = turning_options(60.0);
  // A local field (a magnet) from 30 s to 40 s: +30% norm and a different direction.
  o.mag_disturbance_enu = [](double t) { return t >= 30.0 && t < 40.0 ? Vec3(12.0, 6.0, -6.0) : Vec3::Zero(); };
  const Trial trial = make_synthetic_trial(o);
  Vqf rejecting(VqfParams{}, trial.sensor);
  VqfParams off;
  off.mag_disturbance_rejection = false;
  Vqf following(off, trial.sensor);

  bool reference_before = false, disturbed_throughout = true, undisturbed_after = false;
  double worst_during_deg = 0.0, worst_following_deg = 0.0;
  run_with(following, trial, trial.truth.front(), [&](std::size_t i, Vqf& f) {
    const double t = trial.samples[i].t;
    if (t > 31.0 && t < 40.0)
      worst_following_deg = std::max(worst_following_deg, heading_error_deg(f.attitude(), trial.truth[i]));
  });
  run_with(rejecting, trial, trial.truth.front(), [&](std::size_t i, Vqf& f) {
    const double t = trial.samples[i].t;
    const VqfState& s = f.state();
    if (t > 29.0 && t < 30.0) reference_before = !s.mag_disturbed && s.mag_ref_norm > 0.0;
    if (t > 30.1 && t < 40.0 && !s.mag_disturbed) disturbed_throughout = false;
    if (t > 30.0 && t < 40.0)
      worst_during_deg = std::max(worst_during_deg, heading_error_deg(f.attitude(), trial.truth[i]));
    if (t > 41.0 && t < 42.0) undisturbed_after = !s.mag_disturbed;
  });
  CHECK(reference_before);  // the first reference was accepted after 5 s of motion
  CHECK(disturbed_throughout);
  CHECK(undisturbed_after);  // back within mag_min_undisturbed_time_s = 0.5 s (+ filter)
  INFO("worst heading error during the disturbance: rejecting " << worst_during_deg << " deg, following "
                                                                << worst_following_deg << " deg");
  CHECK(worst_during_deg < 0.5);
  CHECK(worst_following_deg > 5.0);
}

TEST_CASE("vqf: a permanently changed field is accepted after mag_new_time_s of motion, not before", "[vqf]") {
  SyntheticOptions o = turning_options(70.0);
  // From 30 s on the field is another homogeneous field: 70% of the norm, another dip.
  o.mag_disturbance_enu = [](double t) { return t >= 30.0 ? Vec3(0.0, -5.0, 17.0) : Vec3::Zero(); };
  const Trial trial = make_synthetic_trial(o);
  const double new_norm = (o.earth_field_enu_uT + Vec3(0.0, -5.0, 17.0)).norm();
  const VqfParams params;
  Vqf vqf(params, trial.sensor);
  bool disturbed_before_time = true;
  bool accepted_after_time = false;
  double ref_norm_after = 0.0;
  run_with(vqf, trial, trial.truth.front(), [&](std::size_t i, Vqf& f) {
    const double t = trial.samples[i].t;
    if (t > 30.2 && t < 30.0 + params.mag_new_time_s - 0.5 && !f.state().mag_disturbed) disturbed_before_time = false;
    if (std::abs(t - (30.0 + params.mag_new_time_s + 0.5)) < 0.5 / kRate) {
      accepted_after_time = !f.state().mag_disturbed;
      ref_norm_after = f.state().mag_ref_norm;
    }
  });
  CHECK(disturbed_before_time);
  CHECK(accepted_after_time);
  CHECK(ref_norm_after == Approx(new_norm).epsilon(0.02));
}

TEST_CASE("vqf: the 6D output never sees the magnetometer, and use_magnetometer = false gives it", "[vqf]") {
  SyntheticOptions o = turning_options(20.0);
  o.mag_disturbance_enu = [](double t) { return Vec3(10.0 * std::sin(t), 5.0, 0.0); };
  const Trial with_mag = make_synthetic_trial(o);
  const Trial no_mag = without_magnetometer(with_mag);
  Vqf a(VqfParams{}, with_mag.sensor);
  Vqf b(VqfParams{}, no_mag.sensor);
  VqfParams six_d;
  six_d.use_magnetometer = false;
  Vqf c(six_d, with_mag.sensor);
  // Started 40° off in heading: the 9D output corrects it from the magnetometer, the 6D
  // output has nothing to correct it with.
  const Quat q0 = quat_exp(Vec3(0.0, 0.0, 40.0 * kRadPerDeg)) * with_mag.truth.front();
  a.reset(q0, Start::kEstimated);
  b.reset(q0, Start::kEstimated);
  c.reset(q0, Start::kEstimated);
  bool identical = true;
  for (std::size_t i = 0; i < with_mag.samples.size(); ++i) {
    a.update(with_mag.samples[i]);
    b.update(no_mag.samples[i]);
    c.update(with_mag.samples[i]);
    identical = identical && a.attitude_6d().coeffs() == b.attitude_6d().coeffs() &&
                c.attitude().coeffs() == a.attitude_6d().coeffs() && b.attitude().coeffs() == b.attitude_6d().coeffs();
  }
  CHECK(identical);
  CHECK(heading_error_deg(a.attitude(), with_mag.truth.back()) < 1.0);
  CHECK(heading_error_deg(a.attitude_6d(), with_mag.truth.back()) > 35.0);
}

TEST_CASE("vqf: an estimated start takes the first samples (the paper), a given one keeps q0 through a bad first sample",
          "[vqf]") {
  SyntheticOptions o = base_options(2.0);
  o.gyro_noise_rad_s = o.acc_noise_m_s2 = o.mag_noise_uT = 0.0;
  o.initial_attitude = quat_from_euler(0.2, -0.1, 0.7);
  Trial trial = make_synthetic_trial(o);
  // The first specific-force sample tilted by 10° (a knock), the first field sample turned by
  // 30° about the vertical (a nearby magnet).
  trial.samples[0].acc = quat_exp(Vec3(10.0 * kRadPerDeg, 0.0, 0.0)) * trial.samples[0].acc;
  const Quat q0 = trial.truth.front();
  const Vec3 field_body = trial.samples[0].mag;
  trial.samples[0].mag = rotate_earth_to_body(q0, quat_exp(Vec3(0, 0, 30.0 * kRadPerDeg)) * (q0 * field_body));

  Vqf settled(VqfParams{}, trial.sensor);
  Vqf unsettled(VqfParams{}, trial.sensor);
  settled.reset(q0, Start::kGiven);
  unsettled.reset(q0, Start::kEstimated);
  settled.update(trial.samples[0]);
  unsettled.update(trial.samples[0]);
  const BroadErrors e_settled = broad_errors(settled.attitude(), trial.truth[0]);
  const BroadErrors e_unsettled = broad_errors(unsettled.attitude(), trial.truth[0]);
  // Settled: the knock moves the low-pass (τ_acc = 3 s) by a fraction of a sample's weight.
  CHECK(e_settled.inclination * kDegPerRad < 0.05);
  CHECK(e_settled.heading * kDegPerRad < 0.01);
  // The paper's start: the average of one sample is that sample, and gain 1 for the first
  // field sample.
  CHECK(e_unsettled.inclination * kDegPerRad == Approx(10.0).margin(0.1));
  CHECK(e_unsettled.heading * kDegPerRad > 20.0);
}

TEST_CASE("vqf: on BROAD the default start gives the reference implementation's total RMSE per trial within "
          "0.02 deg (mean 0.01), a settled (given) start within 0.3 deg (mean 0.1)",
          "[vqf][broad]") {
  // The total RMSE of the authors' reference implementation with its default parameters,
  // started from the first samples, on each trial: tests/data/regression_numbers.json,
  // "vqf_reference" (given to 0.01 deg, so each figure is itself within 0.005 deg of the
  // reference's value).
  //  - Started as the reference starts (the default), the port computes the same equations
  //    in another order of floating-point operations: per trial within 0.02 deg, the
  //    figure's rounding (0.005) with room for the port's rounding (measured 2026-12-15,
  //    docs/baselines.md: at most 0.005 off on every trial), and their mean within 0.01 deg
  //    (the roundings of 22 figures average out; measured -0.002). The bound is about the
  //    port's agreement with the reference, not a run of ours pinned.
  //  - Started settled at the first samples' attitude (that attitude given, Start::kGiven, as
  //    --init truth gives the truth), the first seconds
  //    differ from the reference's own start-up and so does each RMSE, by up to 0.12 deg
  //    (trial 07, measured 2026-12-15): per trial within 0.3 deg, the mean within 0.1.
  std::vector<std::pair<std::string, double>> reference;
  for (const auto& [stem, rmse] : test::regression_numbers().at("vqf_reference").at("trials").items())
    reference.emplace_back(stem, rmse.get<double>());
  REQUIRE(reference.size() == 22);
  if (!require_broad_data()) return;
  const FilterInfo& info = builtin_registry().get("vqf");
  double sum_default = 0.0, sum_settled = 0.0, sum_reference = 0.0;
  for (const auto& [stem, reference_deg] : reference) {
    INFO(stem);
    const Trial t = read_trial(broad_trial(stem));
    const double by_default =
        compute_metrics(t, run_filter(info, info.defaults(), t, InitMode::kFirstSample)).total_rmse_deg;
    const auto estimator = info.make(info.defaults(), t.sensor);
    const double by_settled =
        compute_metrics(t, run_estimator(*estimator, t, initial_attitude(t, InitMode::kFirstSample), Start::kGiven))
            .total_rmse_deg;
    CHECK(std::abs(by_default - reference_deg) < 0.02);
    CHECK(std::abs(by_settled - reference_deg) < 0.3);
    sum_default += by_default;
    sum_settled += by_settled;
    sum_reference += reference_deg;
  }
  const double n = static_cast<double>(std::size(reference));
  CHECK(std::abs(sum_default / n - sum_reference / n) < 0.01);
  CHECK(std::abs(sum_settled / n - sum_reference / n) < 0.1);
}

namespace {

/// Whether every attitude of `estimates` is finite and of unit norm.
bool all_finite_unit(const std::vector<Quat>& estimates) {
  return std::all_of(estimates.begin(), estimates.end(),
                     [](const Quat& q) { return q.coeffs().allFinite() && std::abs(q.norm() - 1.0) < 1e-9; });
}

/// A turning trial at `rate_hz` with a fresh magnetometer sample every `mag_every` samples.
Trial turning_trial_at(double rate_hz, int mag_every = 1, double duration_s = 20.0) {
  SyntheticOptions o = base_options(duration_s);
  o.rate_hz = rate_hz;
  o.mag_every = mag_every;
  o.initial_attitude = quat_from_euler(0.2, -0.1, 0.5);
  o.body_rate_rad_s = [](double t) { return Vec3(0.5 * std::sin(t), 0.4 * std::cos(0.7 * t), 0.6); };
  return make_synthetic_trial(o);
}

}  // namespace

TEST_CASE("vqf: a low-pass cut-off above the Nyquist frequency passes its input instead of diverging",
          "[vqf][hostile]") {
  // rest_filter_tau_s at its lower bounds puts f_c = sqrt(2)/(2 pi tau) (22.5 Hz at 0.01 s,
  // 11.3 Hz at 0.02 s) above half these rates: the bilinear design's poles left the unit
  // circle, the rest-detection references grew without bound and the estimate became NaN.
  for (const auto& [tau_s, rate_hz] : {std::pair{0.01, 28.6}, {0.01, 40.8}, {0.02, 14.3}}) {
    INFO("rest_filter_tau_s " << tau_s << " at " << rate_hz << " Hz");
    VqfParams p;
    p.rest_filter_tau_s = tau_s;
    const Trial trial = turning_trial_at(rate_hz, 1, 120.0);
    Vqf vqf(p, trial.sensor);
    std::vector<Quat> estimates;
    double largest_deviation = 0.0;
    run_with(vqf, trial, trial.truth.front(), [&](std::size_t, Vqf& f) {
      estimates.push_back(f.attitude());
      const double d = std::sqrt(f.state().rest_gyr_deviation2) + std::sqrt(f.state().rest_acc_deviation2);
      largest_deviation = std::max(largest_deviation, std::isfinite(d) ? d : 1e300);
    });
    CHECK(all_finite_unit(estimates));
    // The references pass the input through (a cut-off above every frequency the samples
    // hold): no deviation from them at all, where the diverging ones reached 1e300.
    CHECK(largest_deviation == 0.0);
    // And the estimate is still an estimate: the paper's defaults give about 0.1 deg on this
    // turn; 2 deg separates tracking from a lost estimate.
    CHECK(compute_metrics(trial, estimates).inclination_rmse_deg < 2.0);
  }
}

TEST_CASE("vqf: a 6 Hz magnetometer keeps the field norm it sees finite and near the true one", "[vqf][hostile]") {
  // mag_current_tau_s = 0.05 s is a 4.5 Hz cut-off, above a 6 Hz magnetometer's 3 Hz
  // Nyquist frequency: the norm/dip low-pass diverged (mag_norm 2e136) and every field was
  // called disturbed.
  const Trial trial = turning_trial_at(102.0, 17);  // magnetometer at 6 Hz
  REQUIRE(trial.sensor.mag_rate_hz == Approx(6.0));
  Vqf vqf(VqfParams{}, trial.sensor);
  const auto signals = vqf.diagnostic_signals();
  const auto at = std::find_if(signals.begin(), signals.end(),
                               [](const DiagnosticSignal& s) { return std::string(s.name) == "mag_norm"; });
  REQUIRE(at != signals.end());
  std::vector<double> values(signals.size());
  const double field = trial.sensor.field_norm;
  double lowest = 1e300, highest = 0.0;
  run_with(vqf, trial, trial.truth.front(), [&](std::size_t, Vqf& f) {
    f.read_diagnostics(values);
    const double norm = values[static_cast<std::size_t>(at - signals.begin())];
    lowest = std::min(lowest, std::isfinite(norm) ? norm : 0.0);
    highest = std::max(highest, std::isfinite(norm) ? norm : 1e300);
  });
  // Passed through unfiltered, it is the measured norm: the true one within the 0.2 uT noise.
  CHECK(lowest > 0.98 * field);
  CHECK(highest < 1.02 * field);
  CHECK(vqf.state().mag_ref_norm == Approx(field).epsilon(0.02));
}

TEST_CASE("vqf: rates near zero and a 1e300 rad/s gyro sample give a finite unit attitude", "[vqf][hostile]") {
  const FilterInfo& info = builtin_registry().get("vqf");
  const Trial base = turning_trial_at(100.0);
  SECTION("rates of 0.5 Hz and 1e-300 Hz") {
    for (const double rate_hz : {0.5, 1e-300}) {
      INFO("rate " << rate_hz << " Hz");
      Trial t = base;
      t.sensor.imu_rate_hz = rate_hz;
      t.sensor.mag_rate_hz = rate_hz;
      for (std::size_t i = 0; i < t.samples.size(); ++i) t.samples[i].t = static_cast<double>(i) / rate_hz;
      CHECK(all_finite_unit(run_filter(info, info.defaults(), t, InitMode::kTruth)));
    }
  }
  SECTION("one gyro sample of 1e300 rad/s") {
    Trial t = base;
    t.samples[500].gyr = Vec3(1e300, 0.0, 0.0);
    const auto estimates = run_filter(info, info.defaults(), t, InitMode::kTruth);
    CHECK(all_finite_unit(estimates));
    // The sample is skipped (the attitude held over its step): the run stays on track.
    CHECK(compute_metrics(t, estimates).total_rmse_deg < 2.0);
  }
}
