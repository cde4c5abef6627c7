// The two reference estimators, `gyro` and `accmag`: exact on clean data, plausible on BROAD.
#include <catch2/catch.hpp>

#include "afckf/core/io.hpp"
#include "afckf/io/trial.hpp"
#include "afckf/core/metrics.hpp"
#include "afckf/core/runner.hpp"
#include "afckf/core/synthetic.hpp"
#include "afckf/filters/builtin.hpp"
#include "test_support.hpp"

using namespace afckf;

namespace {
Trial clean_rotation(bool with_mag) {
  SyntheticOptions o;
  o.duration_s = 10;
  o.with_mag = with_mag;
  o.initial_attitude = quat_from_euler(0.2, -0.1, 2.0);
  o.body_rate_rad_s = [](double t) { return Vec3(0.8 * std::sin(t), 0.6 * std::cos(1.3 * t), 1.5); };
  return make_synthetic_trial(o);
}
ErrorMetrics run(const std::string& name, const Trial& t, InitMode mode) {
  const auto& info = builtin_registry().get(name);
  return compute_metrics(t, run_filter(info, info.defaults(), t, mode));
}
}  // namespace

TEST_CASE("gyro integration is exact for the synthetic truth's integration scheme", "[gyro]") {
  const ErrorMetrics m = run("gyro", clean_rotation(false), InitMode::kTruth);
  CHECK(m.total_rmse_deg < 1e-5);  // round-off only (time steps from t differences)
}

TEST_CASE("gyro integration drifts with an uncompensated bias, and the bias parameter removes it", "[gyro]") {
  SyntheticOptions o;
  o.duration_s = 10;
  o.gyro_bias_rad_s = Vec3(0.01, 0, 0);
  const Trial t = make_synthetic_trial(o);
  const auto& info = builtin_registry().get("gyro");
  const auto drift = compute_metrics(t, run_filter(info, info.defaults(), t, InitMode::kTruth));
  // Level at rest, 0.01 rad/s about x: a pure tilt error of 0.01·t rad, whose RMSE over
  // 0..10 s is 0.1/√3 rad = 3.3°.
  CHECK(drift.inclination_rmse_deg == Approx(0.1 / std::sqrt(3.0) * kDegPerRad).epsilon(0.01));
  ParamSet p = info.defaults();
  p.set("gyro_bias_x_rad_s", 0.01);
  CHECK(compute_metrics(t, run_filter(info, p, t, InitMode::kTruth)).total_rmse_deg < 1e-5);
}

TEST_CASE("accmag is exact on clean data, and tilt-only without magnetometer", "[accmag]") {
  CHECK(run("accmag", clean_rotation(true), InitMode::kFirstSample).total_rmse_deg < 1e-6);
  const ErrorMetrics six = run("accmag", clean_rotation(false), InitMode::kFirstSample);
  CHECK(six.inclination_rmse_deg < 1e-6);
  CHECK(six.heading_rmse_deg > 10.0);  // no heading information at all
}

TEST_CASE("gyro and accmag on two BROAD trials give the errors measured when the case was written",
          "[gyro][accmag][broad]") {
  // The reference estimators have no parameters to tune and change only with the code, so
  // their errors are pinned (margin 0.1 deg): accmag from the first sample, gyro from the
  // true start (it cannot find the attitude itself).
  struct Case {
    const char* stem;
    double acc_total, acc_heading, acc_inclination, gyro_total;
  };
  const Case cases[] = {{"02_undisturbed_slow_rotation_B", 8.92, 8.01, 3.93, 26.10},
                        {"10_undisturbed_slow_translation_A", 27.00, 24.02, 12.55, 18.22}};
  if (!test::require_broad_data({cases[0].stem, cases[1].stem})) return;
  ErrorMetrics acc_of[2];
  for (int k = 0; k < 2; ++k) {
    const Case& c = cases[k];
    INFO(c.stem);
    const Trial t = read_trial(test::broad_trial(c.stem));
    const ErrorMetrics acc = run("accmag", t, InitMode::kFirstSample);
    const ErrorMetrics gyr = run("gyro", t, InitMode::kTruth);
    CHECK(acc.total_rmse_deg == Approx(c.acc_total).margin(0.1));
    CHECK(acc.heading_rmse_deg == Approx(c.acc_heading).margin(0.1));
    CHECK(acc.inclination_rmse_deg == Approx(c.acc_inclination).margin(0.1));
    CHECK(gyr.total_rmse_deg == Approx(c.gyro_total).margin(0.1));  // uncompensated drift
    acc_of[k] = acc;
  }
  // accmag takes every acceleration for gravity: the translation trial costs it three times
  // the inclination error of the rotation trial.
  CHECK(acc_of[1].inclination_rmse_deg > 2.5 * acc_of[0].inclination_rmse_deg);
}
