// The evaluation step (core/evaluation.hpp) that every command, the tuner and the Python
// module go through: checked against the step-by-step path it replaced (run_filter, then
// compute_metrics over the kept estimates), which shares only the accumulator with it, and
// for its failure policy.
#include <catch2/catch.hpp>

#include <cmath>
#include <cstring>

#include "afckf/core/error.hpp"
#include "afckf/core/evaluation.hpp"
#include "afckf/core/synthetic.hpp"
#include "afckf/filters/builtin.hpp"
#include "failing_estimator.hpp"

using namespace afckf;
using Catch::Matchers::Contains;
using Catch::Matchers::StartsWith;

namespace {

Trial demo_trial() {
  SyntheticOptions o;
  o.duration_s = 6.0;
  o.rate_hz = 100.0;
  o.body_rate_rad_s = [](double t) { return Vec3(0.5 * std::sin(0.9 * t), 0.4 * std::cos(0.6 * t), 0.7); };
  o.gyro_bias_rad_s = Vec3(0.003, -0.002, 0.001);
  o.gyro_noise_rad_s = 0.003;
  o.acc_noise_m_s2 = 0.03;
  o.mag_noise_uT = 0.3;
  o.seed = 11;
  Trial t = make_synthetic_trial(o);
  // The first second is not scored, so the mask is exercised.
  t.eval.assign(t.size(), 1);
  for (std::size_t i = 0; i < 100; ++i) t.eval[i] = 0;
  return t;
}

bool same_bits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }

void require_same_metrics(const ErrorMetrics& a, const ErrorMetrics& b) {
  REQUIRE(a.samples == b.samples);
  REQUIRE(a.failed_samples == b.failed_samples);
  for (auto [x, y] : {std::pair{a.euler_rms_deg.roll, b.euler_rms_deg.roll},
                      {a.euler_rms_deg.pitch, b.euler_rms_deg.pitch},
                      {a.euler_rms_deg.yaw, b.euler_rms_deg.yaw},
                      {a.euler_var_deg2.roll, b.euler_var_deg2.roll},
                      {a.euler_var_deg2.pitch, b.euler_var_deg2.pitch},
                      {a.euler_var_deg2.yaw, b.euler_var_deg2.yaw},
                      {a.total_rmse_deg, b.total_rmse_deg},
                      {a.heading_rmse_deg, b.heading_rmse_deg},
                      {a.inclination_rmse_deg, b.inclination_rmse_deg}})
    REQUIRE(same_bits(x, y));
}

}  // namespace

TEST_CASE("evaluate: bitwise what run_filter and compute_metrics give, for every filter and both starts",
          "[evaluation]") {
  // The commands and the tuner used to compose the two steps themselves; the one step must
  // give the same numbers to the bit, streamed or keeping its estimates, with or without a
  // trace, or their outputs would move.
  const Trial trial = demo_trial();
  for (const FilterInfo& info : builtin_registry().all()) {
    for (const InitMode init : {InitMode::kFirstSample, InitMode::kTruth}) {
      CAPTURE(info.name, init == InitMode::kTruth);
      const ParamSet params = info.defaults();
      const std::vector<Quat> reference_estimates = run_filter(info, params, trial, init);
      const ErrorMetrics reference = compute_metrics(trial, reference_estimates);
      REQUIRE(reference.samples == trial.size() - 100);

      const EvalResult streamed = evaluate({.filter = info, .params = params, .trial = trial, .init = init});
      REQUIRE_FALSE(streamed.failed());
      REQUIRE(streamed.failure().empty());
      REQUIRE(streamed.estimates.empty());
      require_same_metrics(streamed.metrics, reference);

      DiagnosticTrace trace;
      const EvalResult kept = evaluate(
          {.filter = info, .params = params, .trial = trial, .init = init, .keep_estimates = true, .trace = &trace});
      require_same_metrics(kept.metrics, reference);
      REQUIRE(kept.estimates.size() == reference_estimates.size());
      for (std::size_t i = 0; i < reference_estimates.size(); ++i)
        REQUIRE(std::memcmp(kept.estimates[i].coeffs().data(), reference_estimates[i].coeffs().data(),
                            4 * sizeof(double)) == 0);
      // The trace is run_estimator's (runner.hpp), a second recorder of the same signals.
      DiagnosticTrace reference_trace;
      const auto estimator = info.make(params, trial.sensor);
      run_estimator(*estimator, trial, initial_attitude(trial, init), start_of(init), reference_trace);
      REQUIRE(trace.signals.size() == reference_trace.signals.size());
      REQUIRE(trace.values == reference_trace.values);
    }
  }
}

TEST_CASE("evaluate: a metric selection computes its group to the bit and leaves the others 0", "[evaluation]") {
  const Trial trial = demo_trial();
  const FilterInfo& info = builtin_registry().get("madgwick");
  const ErrorMetrics all = evaluate({.filter = info, .params = info.defaults(), .trial = trial}).metrics;
  const ErrorMetrics broad =
      evaluate({.filter = info,
                .params = info.defaults(),
                .trial = trial,
                .metrics = {.euler_rms = false, .euler_variance = false, .broad = true}})
          .metrics;
  REQUIRE(same_bits(broad.total_rmse_deg, all.total_rmse_deg));
  REQUIRE(same_bits(broad.heading_rmse_deg, all.heading_rmse_deg));
  REQUIRE(same_bits(broad.inclination_rmse_deg, all.inclination_rmse_deg));
  REQUIRE(broad.euler_rms_deg.roll == 0.0);
  REQUIRE(broad.euler_var_deg2.yaw == 0.0);
  REQUIRE(all.total_rmse_deg > 0.0);
}

TEST_CASE("evaluate: a filter that refuses the trial's sensor values is a failed run with the reason, not an error",
          "[evaluation]") {
  // mekf takes its gyro sigma from the sensor description (bounds [1e-5, 0.5] rad/s): a
  // recording that claims 2 rad/s of noise resolves a value the schema refuses.
  Trial trial = demo_trial();
  trial.sensor.gyro_noise_rad_s = 2.0;
  const Registry& registry = builtin_registry();
  const EvalResult refused =
      evaluate({.filter = registry.get("mekf"), .params = registry.get("mekf").defaults(), .trial = trial});
  REQUIRE(refused.failed());
  REQUIRE_THAT(refused.failure(), Contains("gyro_sigma_rad_s") && Contains("outside"));
  REQUIRE(refused.metrics.refused == refused.failure());
  REQUIRE(refused.metrics.samples == 0);
  REQUIRE(refused.metrics.failed_samples == 0);
  REQUIRE(std::isnan(refused.metrics.total_rmse_deg));
  REQUIRE(std::isnan(refused.metrics.euler_rms_deg.roll));
  REQUIRE(metrics_status(refused.metrics) == "filter_failed");
  REQUIRE_THAT(failure_text(refused.metrics), StartsWith("failed: ") && Contains("gyro_sigma_rad_s"));
  // The same trial is fine for a filter that does not take that input.
  const EvalResult madgwick =
      evaluate({.filter = registry.get("madgwick"), .params = registry.get("madgwick").defaults(), .trial = trial});
  REQUIRE_FALSE(madgwick.failed());
  REQUIRE(madgwick.metrics.total_rmse_deg > 0.0);
}

TEST_CASE("evaluate: estimates that fail give a failed run whose reason counts them", "[evaluation]") {
  const Trial trial = demo_trial();
  // 601 samples (6 s at 100 Hz and the one at 0 s), 100..600 evaluated; NaN from estimate
  // 250 on: 351 of the 501 evaluated fail.
  REQUIRE(trial.size() == 601);
  const FilterInfo info = test::failing_filter_info("fails", 2.0, 250);
  const EvalResult run = evaluate({.filter = info, .params = info.defaults(), .trial = trial});
  REQUIRE(run.failed());
  REQUIRE(run.metrics.samples == 501);
  REQUIRE(run.metrics.failed_samples == 351);
  REQUIRE(run.failure() == "run failed (351 of 501 estimates non-finite or not unit)");
  REQUIRE(std::isnan(run.metrics.heading_rmse_deg));
}

TEST_CASE("evaluate: what is wrong with the job is an error naming the trial", "[evaluation]") {
  const FilterInfo& info = builtin_registry().get("madgwick");
  Trial no_truth = demo_trial();
  no_truth.truth.clear();
  REQUIRE_THROWS_WITH(evaluate({.filter = info, .params = info.defaults(), .trial = no_truth}),
                      Contains(no_truth.name) && Contains("no ground truth"));
  Trial short_truth = demo_trial();
  short_truth.truth.pop_back();
  REQUIRE_THROWS_WITH(evaluate({.filter = info, .params = info.defaults(), .trial = short_truth}),
                      Contains("truth attitudes for"));
  Trial none_marked = demo_trial();
  none_marked.eval.assign(none_marked.size(), 0);
  REQUIRE_THROWS_WITH(evaluate({.filter = info, .params = info.defaults(), .trial = none_marked}),
                      Contains("no samples marked for evaluation"));
  REQUIRE_THROWS_AS(evaluate({.filter = info, .params = info.defaults(), .trial = none_marked}), Error);
}

TEST_CASE("score_estimates: compute_metrics over arrays, the truth read only where marked", "[evaluation]") {
  const Trial trial = demo_trial();
  const FilterInfo& info = builtin_registry().get("vqf");
  const std::vector<Quat> estimates = run_filter(info, info.defaults(), trial, InitMode::kFirstSample);
  std::vector<Quat> truth = trial.truth;
  // Unmarked references are never read: NaN there changes nothing.
  for (std::size_t i = 0; i < 100; ++i) truth[i] = Quat(NAN, NAN, NAN, NAN);
  require_same_metrics(score_estimates(estimates, truth, trial.eval), compute_metrics(trial, estimates));
  REQUIRE_THROWS_WITH(score_estimates(estimates, std::vector<Quat>(3, Quat::Identity())),
                      Contains("reference attitudes"));
  REQUIRE_THROWS_WITH(score_estimates(estimates, trial.truth, std::vector<std::uint8_t>(5, 1)),
                      Contains("evaluation flags"));
}

TEST_CASE("evaluate: require_truth false runs a trial without truth unscored, with the estimates of the scored run",
          "[evaluation]") {
  const FilterInfo& info = builtin_registry().get("madgwick");
  const Trial scored_trial = demo_trial();
  Trial no_truth = scored_trial;
  no_truth.truth.clear();
  const EvalResult scored = evaluate({.filter = info,
                                      .params = info.defaults(),
                                      .trial = scored_trial,
                                      .keep_estimates = true,
                                      .require_truth = false});
  const EvalResult unscored = evaluate(
      {.filter = info, .params = info.defaults(), .trial = no_truth, .keep_estimates = true, .require_truth = false});
  // With truth, require_truth changes nothing: a score as before.
  REQUIRE(scored.scored);
  REQUIRE(scored.metrics.total_rmse_deg > 0.0);
  REQUIRE_FALSE(unscored.scored);
  REQUIRE_FALSE(unscored.failed());
  // The truth only scores: the filter's estimates are bitwise the same.
  REQUIRE(unscored.estimates.size() == scored_trial.size());
  for (std::size_t i = 0; i < scored_trial.size(); ++i)
    REQUIRE(std::memcmp(&unscored.estimates[i], &scored.estimates[i], sizeof(Quat)) == 0);
  // The evaluated samples are counted (100..600, as in the failing case above); no metric.
  REQUIRE(unscored.metrics.samples == 501);
  REQUIRE(unscored.metrics.failed_samples == 0);
  REQUIRE(std::isnan(unscored.metrics.total_rmse_deg));
  REQUIRE(std::isnan(unscored.metrics.euler_rms_deg.yaw));

  // Broken estimates still fail an unscored run, counted as a scored run counts them.
  const FilterInfo fails = test::failing_filter_info("fails", 2.0, 250);
  const EvalResult failed =
      evaluate({.filter = fails, .params = fails.defaults(), .trial = no_truth, .require_truth = false});
  REQUIRE(failed.failed());
  REQUIRE(failed.metrics.failed_samples == 351);
  REQUIRE(failed.failure() == "run failed (351 of 501 estimates non-finite or not unit)");
}
