// Metrics on hand-computed cases.
#include <catch2/catch.hpp>

#include <cmath>
#include <limits>

#include "afckf/core/metrics.hpp"
#include "afckf/core/synthetic.hpp"

using namespace afckf;

namespace {
Trial trial_with_truth(const std::vector<Quat>& truth) {
  Trial t;
  t.name = "hand";
  t.truth = truth;
  t.samples.resize(truth.size());
  for (std::size_t i = 0; i < truth.size(); ++i) t.samples[i].t = 0.01 * static_cast<double>(i);
  return t;
}
}  // namespace

TEST_CASE("BROAD errors of a 10 degree rotation about earth z and earth x", "[metrics]") {
  const Quat ref = quat_from_euler(0.2, -0.3, 1.0);
  const Quat about_z = quat_multiply(quat_exp(Vec3(0, 0, 10 * kRadPerDeg)), ref);  // earth-frame error
  const BroadErrors ez = broad_errors(about_z, ref);
  CHECK(ez.heading * kDegPerRad == Approx(10.0).margin(1e-9));
  CHECK(ez.inclination * kDegPerRad == Approx(0.0).margin(1e-6));
  CHECK(ez.total * kDegPerRad == Approx(10.0).margin(1e-9));
  const Quat about_x = quat_multiply(quat_exp(Vec3(10 * kRadPerDeg, 0, 0)), ref);
  const BroadErrors ex = broad_errors(about_x, ref);
  CHECK(ex.heading * kDegPerRad == Approx(0.0).margin(1e-9));
  CHECK(ex.inclination * kDegPerRad == Approx(10.0).margin(1e-9));
  // q and −q are the same attitude.
  const Quat neg(-about_z.w(), -about_z.x(), -about_z.y(), -about_z.z());
  CHECK(broad_errors(neg, ref).total == Approx(ez.total));
}

TEST_CASE("Euler RMS and variance on hand-computed errors, yaw wrapped", "[metrics]") {
  // Yaw errors +2°, −2°, +2°, −2°: RMS 2, variance 4; roll error constant 3°: RMS 3, variance 0.
  std::vector<Quat> truth, est;
  for (int i = 0; i < 4; ++i) {
    const double yaw_ref = (i % 2 == 0 ? 179.0 : -179.0) * kRadPerDeg;  // across the seam
    const double yaw_err = (i % 2 == 0 ? 2.0 : -2.0) * kRadPerDeg;
    truth.push_back(quat_from_euler(0.0, 0.0, yaw_ref));
    est.push_back(quat_from_euler(3.0 * kRadPerDeg, 0.0, yaw_ref + yaw_err));
  }
  const ErrorMetrics m = compute_metrics(trial_with_truth(truth), est);
  CHECK(m.samples == 4);
  CHECK(m.euler_rms_deg.yaw == Approx(2.0).epsilon(1e-9));
  CHECK(m.euler_var_deg2.yaw == Approx(4.0).epsilon(1e-9));
  CHECK(m.euler_rms_deg.roll == Approx(3.0).epsilon(1e-9));
  CHECK(m.euler_var_deg2.roll == Approx(0.0).margin(1e-9));
  CHECK(m.euler_rms_deg.pitch == Approx(0.0).margin(1e-9));
}

TEST_CASE("only samples marked for evaluation count", "[metrics]") {
  std::vector<Quat> truth(4, Quat::Identity()), est(4, Quat::Identity());
  est[0] = quat_from_euler(0, 0, 90 * kRadPerDeg);  // excluded below
  est[3] = quat_from_euler(0, 0, 4 * kRadPerDeg);
  Trial t = trial_with_truth(truth);
  t.eval = {0, 1, 1, 1};
  const ErrorMetrics m = compute_metrics(t, est);
  CHECK(m.samples == 3);
  CHECK(m.heading_rmse_deg == Approx(std::sqrt(16.0 / 3.0)).epsilon(1e-9));
  CHECK(m.euler_rms_deg.yaw == Approx(std::sqrt(16.0 / 3.0)).epsilon(1e-9));
  t.eval = {0, 0, 0, 0};
  CHECK_THROWS_WITH(compute_metrics(t, est), Catch::Contains("no samples"));
  CHECK_THROWS_WITH(compute_metrics(t, {}), Catch::Contains("estimates"));
  Trial no_truth;
  no_truth.samples.resize(1);
  CHECK_THROWS_WITH(compute_metrics(no_truth, {Quat::Identity()}), Catch::Contains("no ground truth"));
}

TEST_CASE("the streaming accumulator on hand-computed errors", "[metrics]") {
  // Yaw errors 1° and 3° about identity truth: RMS sqrt((1 + 9)/2) = sqrt(5), mean 2,
  // variance ((1−2)² + (3−2)²)/2 = 1; a yaw-only error is all heading (BROAD), no inclination.
  MetricsAccumulator all;
  all.add(quat_from_euler(0, 0, 1 * kRadPerDeg), Quat::Identity());
  all.add(quat_from_euler(0, 0, 3 * kRadPerDeg), Quat::Identity());
  const ErrorMetrics m = all.result();
  CHECK(m.samples == 2);
  CHECK(m.euler_rms_deg.yaw == Approx(std::sqrt(5.0)).epsilon(1e-12));
  CHECK(m.euler_var_deg2.yaw == Approx(1.0).epsilon(1e-9));
  CHECK(m.euler_rms_deg.roll == 0.0);
  CHECK(m.heading_rmse_deg == Approx(std::sqrt(5.0)).epsilon(1e-9));
  CHECK(m.total_rmse_deg == Approx(std::sqrt(5.0)).epsilon(1e-9));
  CHECK(m.inclination_rmse_deg == Approx(0.0).margin(1e-6));

  // The trial form honours the evaluation mask: sample 0 (a 90° error) is skipped.
  Trial t = trial_with_truth(std::vector<Quat>(3, Quat::Identity()));
  t.eval = {0, 1, 1};
  const std::vector<Quat> est{quat_from_euler(0, 0, 90 * kRadPerDeg), quat_from_euler(2 * kRadPerDeg, 0, 0),
                              quat_from_euler(-2 * kRadPerDeg, 0, 0)};
  MetricsAccumulator masked;
  for (std::size_t i = 0; i < t.size(); ++i) masked.add(t, i, est[i]);
  const ErrorMetrics r = masked.result();
  CHECK(r.samples == 2);
  CHECK(r.euler_rms_deg.roll == Approx(2.0).epsilon(1e-9));  // ±2°: RMS 2, mean 0, variance 4
  CHECK(r.euler_var_deg2.roll == Approx(4.0).epsilon(1e-9));
  CHECK(r.euler_rms_deg.yaw == Approx(0.0).margin(1e-9));
  CHECK(r.inclination_rmse_deg == Approx(2.0).epsilon(1e-9));
  // compute_metrics is the accumulator over the trial, to the bit.
  const ErrorMetrics c = compute_metrics(t, est);
  CHECK(c.euler_rms_deg.roll == r.euler_rms_deg.roll);
  CHECK(c.euler_var_deg2.roll == r.euler_var_deg2.roll);
  CHECK(c.inclination_rmse_deg == r.inclination_rmse_deg);

  // A selection computes only its group; the others stay 0.
  MetricSelection broad_only;
  broad_only.euler_rms = broad_only.euler_variance = false;
  MetricsAccumulator some(broad_only);
  for (std::size_t i = 0; i < t.size(); ++i) some.add(t, i, est[i]);
  const ErrorMetrics s = some.result();
  CHECK(s.euler_rms_deg.roll == 0.0);
  CHECK(s.euler_var_deg2.roll == 0.0);
  CHECK(s.inclination_rmse_deg == r.inclination_rmse_deg);

  CHECK_THROWS_WITH(MetricsAccumulator().result(), Catch::Contains("no samples"));
}

namespace {
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

/// Every metric of `m` is NaN: a failed run carries no number a caller could take for an error.
void check_all_nan(const ErrorMetrics& m) {
  for (double v : {m.euler_rms_deg.roll, m.euler_rms_deg.pitch, m.euler_rms_deg.yaw, m.euler_var_deg2.roll,
                   m.euler_var_deg2.pitch, m.euler_var_deg2.yaw, m.total_rmse_deg, m.heading_rmse_deg,
                   m.inclination_rmse_deg})
    CHECK(std::isnan(v));
}
}  // namespace

TEST_CASE("an all-NaN estimate is a failed run, not a 0 degree error", "[metrics][nonfinite]") {
  // acos(min(1, NaN)) is acos(1) = 0: without the check every BROAD error of NaN was 0°.
  const Trial t = trial_with_truth(std::vector<Quat>(5, quat_from_euler(0.1, 0.2, 0.3)));
  const ErrorMetrics m = compute_metrics(t, std::vector<Quat>(5, Quat(kNaN, kNaN, kNaN, kNaN)));
  CHECK(m.samples == 5);
  CHECK(m.failed_samples == 5);
  CHECK(m.failed());
  check_all_nan(m);
  CHECK(failure_text(m) == "failed (5 of 5 estimates non-finite or not unit)");
}

TEST_CASE("a partly NaN estimate counts exactly its evaluated NaN samples", "[metrics][nonfinite]") {
  std::vector<Quat> truth(10, Quat::Identity()), est(10, quat_from_euler(0, 0, 1 * kRadPerDeg));
  Trial t = trial_with_truth(truth);
  t.eval = {0, 1, 1, 1, 1, 1, 1, 1, 1, 1};
  est[0] = Quat(kNaN, 0, 0, 0);                   // not evaluated: does not count
  est[3] = Quat(1, kNaN, 0, 0);                   // one NaN component is enough
  est[7] = Quat(std::numeric_limits<double>::infinity(), 0, 0, 0);
  est[9] = Quat(kNaN, kNaN, kNaN, kNaN);
  const ErrorMetrics m = compute_metrics(t, est);
  CHECK(m.samples == 9);
  CHECK(m.failed_samples == 3);
  check_all_nan(m);
  // The streaming form agrees, with any selection (the tuner's objective uses one).
  MetricSelection broad_only;
  broad_only.euler_rms = broad_only.euler_variance = false;
  MetricsAccumulator some(broad_only);
  for (std::size_t i = 0; i < t.size(); ++i) some.add(t, i, est[i]);
  CHECK(some.failed_samples() == 3);
  CHECK(std::isnan(some.result().total_rmse_deg));
  CHECK(std::isnan(some.result().inclination_rmse_deg));
}

TEST_CASE("a zero or non-unit estimate fails, round-off within the tolerance is scored", "[metrics][nonfinite]") {
  const std::vector<Quat> truth(4, Quat::Identity());
  // Zero (normalized() of it is NaN or identity, depending on Eigen), twice unit, half unit.
  for (const Quat& bad : {Quat(0, 0, 0, 0), Quat(2, 0, 0, 0), Quat(0.5, 0, 0, 0),
                          Quat(1 + 2 * kEstimateNormTolerance, 0, 0, 0)}) {
    INFO("norm " << bad.norm());
    std::vector<Quat> est(4, Quat::Identity());
    est[2] = bad;
    const ErrorMetrics m = compute_metrics(trial_with_truth(truth), est);
    CHECK(m.failed_samples == 1);
    check_all_nan(m);
  }
  // 1 + tolerance/2 is round-off a filter may carry: scored, and as the normalised attitude.
  std::vector<Quat> est(4, Quat::Identity());
  est[2] = Quat(1 + 0.5 * kEstimateNormTolerance, 0, 0, 0);
  const ErrorMetrics m = compute_metrics(trial_with_truth(truth), est);
  CHECK_FALSE(m.failed());
  CHECK(m.total_rmse_deg == Approx(0.0).margin(1e-9));
}

TEST_CASE("compute_metrics refuses a trial whose truth or eval flags do not match its samples", "[metrics]") {
  // A hand-built trial: before the check, compute_metrics read truth[i] and eval[i] past the
  // end of the shorter array (undefined behaviour, found by review); now it names both sizes.
  SyntheticOptions o;
  o.duration_s = 1.0;
  o.rate_hz = 100.0;
  const Trial good = make_synthetic_trial(o);
  const std::vector<Quat> estimates(good.truth.begin(), good.truth.end());
  CHECK(compute_metrics(good, estimates).total_rmse_deg == Approx(0.0).margin(1e-9));
  Trial short_truth = good;
  short_truth.truth.resize(good.size() / 2);
  CHECK_THROWS_WITH(compute_metrics(short_truth, estimates),
                    Catch::Contains(std::to_string(good.size() / 2) + " truth attitudes for " +
                                    std::to_string(good.size()) + " samples"));
  Trial short_eval = good;
  short_eval.eval.assign(good.size() - 1, 1);
  CHECK_THROWS_WITH(compute_metrics(short_eval, estimates),
                    Catch::Contains(std::to_string(good.size() - 1) + " eval flags for " +
                                    std::to_string(good.size()) + " samples"));
  Trial full_eval = good;
  full_eval.eval.assign(good.size(), 1);
  CHECK_NOTHROW(compute_metrics(full_eval, estimates));
}

TEST_CASE("metric_fields: each name reads its own member, in the CSV's order", "[metrics]") {
  // Distinct values per member, so a field that reads another member (or a swapped pair of
  // names) fails; the names are the CSV columns, written out as outputs have them.
  ErrorMetrics m;
  m.euler_rms_deg = {1, 2, 3};
  m.euler_var_deg2 = {4, 5, 6};
  m.total_rmse_deg = 7;
  m.heading_rmse_deg = 8;
  m.inclination_rmse_deg = 9;
  const std::vector<std::string> names = {"roll_rms_deg",   "pitch_rms_deg",    "yaw_rms_deg",
                                          "roll_var_deg2",  "pitch_var_deg2",   "yaw_var_deg2",
                                          "total_rmse_deg", "heading_rmse_deg", "inclination_rmse_deg"};
  REQUIRE(metric_fields().size() == names.size());
  for (std::size_t i = 0; i < names.size(); ++i) {
    const MetricField& f = metric_fields()[i];
    CHECK(std::string(f.name) == names[i]);
    CHECK(f.value(m) == static_cast<double>(i + 1));
    // The unit is the name's last word.
    const std::string name = f.name;
    CHECK(name.substr(name.rfind('_') + 1) == f.unit);
    CHECK(std::string(f.meaning).size() > 10);
    CHECK(find_metric_field(names[i]) == &f);
  }
  CHECK(find_metric_field("total") == nullptr);
  CHECK(find_metric_field("") == nullptr);
}
