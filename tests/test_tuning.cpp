// Tuning with NLopt: objective, search space, optimiser runs, reports, CLI.
#include <catch2/catch.hpp>

#include <cmath>
#include <stdexcept>
#include <cstdio>
#include <filesystem>
#include <limits>

#include "afckf/core/error.hpp"
#include "afckf/core/io.hpp"
#include "afckf/core/output.hpp"
#include "afckf/core/metrics.hpp"
#include "afckf/core/runner.hpp"
#include "afckf/core/synthetic.hpp"
#include "afckf/filters/builtin.hpp"
#include "afckf/tuning/tuner.hpp"
#include "failing_estimator.hpp"
#include "test_support.hpp"

using namespace afckf;
using namespace afckf::tuning;

namespace {

/// A short, lively synthetic flight: rotation on every axis, linear accelerations that
/// disturb the accelerometer, gyro bias and white noise on every sensor.
Trial lively_trial(std::uint64_t seed, double duration_s = 20.0) {
  SyntheticOptions o;
  o.name = "lively_" + std::to_string(seed);
  o.duration_s = duration_s;
  o.rate_hz = 100.0;
  const double phase = 0.3 * static_cast<double>(seed);
  o.body_rate_rad_s = [phase](double t) {
    return Vec3(0.8 * std::sin(1.1 * t + phase), 0.7 * std::sin(0.9 * t + 1.0), 0.5 * std::cos(0.4 * t + phase));
  };
  o.linear_acc_enu_m_s2 = [](double t) {
    return Vec3(1.5 * std::sin(2.0 * t), 1.0 * std::cos(1.7 * t), 0.5 * std::sin(3.0 * t));
  };
  o.gyro_bias_rad_s = Vec3(0.01, -0.008, 0.005);
  o.gyro_noise_rad_s = 0.005;
  o.acc_noise_m_s2 = 0.05;
  o.mag_noise_uT = 0.5;
  o.seed = seed;
  return make_synthetic_trial(o);
}

std::vector<const Trial*> pointers(const std::vector<Trial>& trials) {
  std::vector<const Trial*> out;
  for (const auto& t : trials) out.push_back(&t);
  return out;
}

/// A copy of a registered filter whose default for `name` is `value` (the tuner's start).
FilterInfo with_default(const FilterInfo& info, const std::string& name, double value) {
  FilterInfo copy = info;
  for (auto& spec : copy.schema)
    if (spec.name == name) spec.default_value = value;
  return copy;
}

using Run = test::CliRun;
Run cli(const std::string& args) { return test::run_cli(args); }

}  // namespace

TEST_CASE("tuning: metric names, weights and per-trial error", "[tuning]") {
  CHECK(parse_metric("paper") == Metric::kPaper);
  CHECK(parse_metric("broad-total") == Metric::kBroadTotal);
  CHECK(parse_metric("broad-heading-inclination") == Metric::kBroadHeadingInclination);
  CHECK(parse_metric("inclination") == Metric::kInclination);
  CHECK_THROWS_WITH(parse_metric("rmse"), Catch::Contains("unknown metric 'rmse'") && Catch::Contains("broad-total"));
  CHECK(parse_weights("1,2.5,0") == std::vector<double>{1.0, 2.5, 0.0});
  CHECK_THROWS_WITH(parse_weights("1,x"), Catch::Contains("'x' is not a finite number"));

  ErrorMetrics m;
  m.euler_rms_deg = {1.0, 2.0, 4.0};
  m.total_rmse_deg = 5.0;
  m.heading_rmse_deg = 3.0;
  m.inclination_rmse_deg = 0.5;
  CHECK(trial_error(m, Metric::kPaper, {1, 1, 1}) == 7.0);
  CHECK(trial_error(m, Metric::kPaper, {2, 0, 0.5}) == 4.0);
  CHECK(trial_error(m, Metric::kBroadTotal, {2}) == 10.0);
  CHECK(trial_error(m, Metric::kBroadHeadingInclination, {1, 4}) == 5.0);
  CHECK(trial_error(m, Metric::kInclination, {1}) == 0.5);

  ObjectiveOptions o;
  CHECK(o.validate().empty());
  CHECK(o.effective_weights() == std::vector<double>{1, 1, 1});
  o.weights = {1, 1};
  CHECK_THAT(o.validate(), Catch::Contains("takes 3 weight(s)"));
  o.weights = {0, 0, 0};
  CHECK_THAT(o.validate(), Catch::Contains("weight"));
  o.weights = {1, -1, 1};
  CHECK_THAT(o.validate(), Catch::Contains("weights must be finite and >= 0"));
  o.metric = Metric::kBroadHeadingInclination;
  o.weights = {1, 3};
  CHECK(o.validate().empty());
  CHECK_THROWS_AS(parse_metric("rmse"), afckf::Error);
  CHECK_THROWS_AS(parse_weights("1,x"), afckf::Error);
}

TEST_CASE("tuning: search space maps normalised coordinates through the schema scale", "[tuning]") {
  const FilterInfo& madgwick = builtin_registry().get("madgwick");
  const SearchSpace space(madgwick.defaults(), {"beta"}, {}, {"beta=0.01:1"});
  REQUIRE(space.size() == 1);
  CHECK(space.dimensions()[0].scale == ParamScale::kLog);
  CHECK(space.value_at(0, 0.0) == 0.01);
  CHECK(space.value_at(0, 1.0) == 1.0);
  CHECK(space.value_at(0, 0.5) == Approx(0.1).epsilon(1e-12));  // geometric mean on a log scale
  CHECK(space.value_at(0, -3.0) == 0.01);                       // clamped into the box
  CHECK(space.unit_of(0, 0.1) == Approx(0.5).epsilon(1e-12));
  CHECK(SearchSpace::distance_outside({-0.5, 0.5, 1.25}) == Approx(0.75));
  CHECK(SearchSpace::distance_outside({0.0, 1.0}) == 0.0);

  // Integer parameters are rounded (roetenberg's field_learning_samples is integer, log).
  const FilterInfo& roetenberg = builtin_registry().get("roetenberg");
  const SearchSpace integer_space(roetenberg.defaults(), {"field_learning_samples"}, {}, {});
  REQUIRE(integer_space.size() == 1);
  REQUIRE(integer_space.dimensions()[0].discrete);
  for (double u : {0.0, 0.13, 0.5, 0.77, 1.0}) {
    const double v = integer_space.value_at(0, u);
    CHECK(v == std::round(v));
  }

  // By default exactly the tunable parameters are free, in schema order.
  const FilterInfo& afckf_info = builtin_registry().get("afckf");
  const SearchSpace all(afckf_info.defaults(), {}, {}, {});
  std::vector<std::string> tunable;
  for (const auto& s : afckf_info.schema)
    if (s.tunable) tunable.push_back(s.name);
  std::vector<std::string> free;
  for (const auto& d : all.dimensions()) free.push_back(d.name);
  CHECK(free == tunable);
  // --fix removes a parameter from the free set and sets its value.
  const SearchSpace fixed(afckf_info.defaults(), {}, {"beta=3"}, {});
  CHECK(fixed.size() == tunable.size() - 1);
  CHECK(fixed.base().get("beta") == 3.0);
}

TEST_CASE("tuning: unknown names and invalid bounds are clear errors", "[tuning]") {
  const FilterInfo& madgwick = builtin_registry().get("madgwick");
  const ParamSet base = madgwick.defaults();
  CHECK_THROWS_WITH(SearchSpace(base, {"gamma"}, {}, {}),
                    Catch::Contains("--free: unknown parameter 'gamma'") && Catch::Contains("beta"));
  CHECK_THROWS_WITH(SearchSpace(base, {}, {"gamma=1"}, {}), Catch::Contains("--fix: unknown parameter 'gamma'"));
  CHECK_THROWS_WITH(SearchSpace(base, {}, {"beta"}, {}), Catch::Contains("expected name=value"));
  CHECK_THROWS_WITH(SearchSpace(base, {}, {"beta=abc"}, {}), Catch::Contains("is not a number"));
  CHECK_THROWS_WITH(SearchSpace(base, {}, {"beta=100"}, {}),
                    Catch::Contains("madgwick.beta = 100 is outside [1e-04, 2] 1/s"));
  CHECK_THROWS_WITH(SearchSpace(base, {"beta"}, {"beta=0.1"}, {}), Catch::Contains("both in --fix and --free"));
  CHECK_THROWS_WITH(SearchSpace(base, {"beta"}, {}, {"beta=0.5:0.1"}),
                    Catch::Contains("invalid bounds") && Catch::Contains("lower must be below upper"));
  CHECK_THROWS_WITH(SearchSpace(base, {"beta"}, {}, {"beta=0.5:50"}), Catch::Contains("outside the schema bounds"));
  CHECK_THROWS_WITH(SearchSpace(base, {"beta"}, {}, {"beta=0.1"}), Catch::Contains("expected name=LO:HI"));
  CHECK_THROWS_WITH(SearchSpace(base, {"beta"}, {}, {"zeta=0:0.1"}), Catch::Contains("'zeta' is not free"));

  // Invalid bounds in a schema (a log-scale parameter whose range reaches 0) are refused, now
  // where every schema passes (the ParamSet the tuner is given cannot be built), as the bug
  // in a registration it is (std::logic_error).
  FilterInfo broken = madgwick;
  for (auto& s : broken.schema)
    if (s.name == "beta") s.lower = 0.0;
  CHECK_THROWS_AS(broken.defaults(), std::logic_error);
  CHECK_THROWS_WITH(broken.defaults(), Catch::Contains("parameter 'beta'") &&
                                           Catch::Contains("a log scale needs a positive lower bound"));

  // The same errors through tune() (so the command line reports them).
  const std::vector<Trial> trials{lively_trial(1, 2.0)};
  TunerOptions options;
  options.max_evals = 5;
  options.free_names = {"nonexistent"};
  CHECK_THROWS_WITH(tune(madgwick, pointers(trials), {}, options), Catch::Contains("unknown parameter 'nonexistent'"));
  options.free_names = {};
  options.algorithm = "simplex";
  CHECK_THROWS_WITH(tune(madgwick, pointers(trials), {}, options), Catch::Contains("unknown algorithm 'simplex'"));
  options.algorithm = "direct+bobyqa";
  options.max_evals = 1;
  CHECK_THROWS_WITH(tune(madgwick, pointers(trials), {}, options), Catch::Contains("max_evals must be >= 2"));
}

TEST_CASE("tuning: an invalid parameter combination gets the finite penalty", "[tuning]") {
  // valenti requires gain_threshold_high > gain_threshold_low; both ranges overlap, so the
  // box contains invalid combinations.
  const FilterInfo& valenti = builtin_registry().get("valenti");
  const std::vector<Trial> trials{lively_trial(2, 3.0)};
  ObjectiveOptions oo;
  oo.threads = 1;
  const Objective objective(valenti, pointers(trials), oo);
  ParamSet bad = valenti.defaults();
  bad.set("gain_threshold_low", 0.5);
  bad.set("gain_threshold_high", 0.2);
  // (each value is within its bounds, or set() would have thrown)
  const Evaluation e = objective.evaluate(bad, 0.25);
  CHECK_FALSE(e.valid);
  CHECK(std::isfinite(e.value));
  CHECK(e.value == Approx(1e6 + 0.25));
  CHECK_THAT(e.invalid_reason, Catch::Contains("gain_threshold_high"));
  // A valid set's value is its error, computed a second way: the estimates kept
  // (run_filter) and scored by compute_metrics, then weighted by trial_error; the objective
  // streams them through the same accumulator, so the two agree to rounding. The penalty
  // (1e6) or a value from another metric or init would not.
  const Evaluation good = objective.evaluate(valenti.defaults());
  CHECK(good.valid);
  const double direct = trial_error(compute_metrics(trials[0], run_filter(valenti, valenti.defaults(), trials[0], oo.init)),
                                    oo.metric, oo.effective_weights());
  CHECK(good.value == Approx(direct).epsilon(1e-12));

  // A non-finite metric is penalised too: an estimator that outputs NaN.
  struct NanEstimator final : Estimator {
    void reset(const Quat&, Start) override {}
    void update(const MargSample&) override {}
    Quat attitude() const override { return Quat(std::nan(""), 0, 0, 0); }
  };
  FilterInfo nan_filter;
  nan_filter.name = "nan";
  nan_filter.schema = {
      ParamSpec{.name = "x", .default_value = 0.5, .lower = 0.0, .upper = 1.0, .unit = "1", .meaning = "unused"}};
  nan_filter.build = [](const ParamSet&, const SensorDescription&) -> std::unique_ptr<Estimator> {
    return std::make_unique<NanEstimator>();
  };
  const Objective nan_objective(nan_filter, pointers(trials), oo);
  const Evaluation n = nan_objective.evaluate(nan_filter.defaults());
  CHECK_FALSE(n.valid);
  CHECK(n.value == 1e6);
  CHECK_THAT(n.invalid_reason, Catch::Contains("non-finite"));

  // tune() over valenti's whole box meets invalid points, survives, and returns a valid set.
  TunerOptions options;
  options.objective.threads = 1;
  options.max_evals = 60;
  options.free_names = {"gain_threshold_low", "gain_threshold_high"};
  const Summary s = tune(valenti, pointers(trials), {}, options);
  CHECK(s.invalid_evaluations > 0);
  CHECK(valenti.validate(s.best).empty());
  // Against an independent scan of the same box: a 41 x 41 grid over gain_threshold_low in
  // [0, 1] and gain_threshold_high in [0.01, 2] (steps 0.025 and 0.05), its best valid point
  // and the largest change of the objective from that point to a valid grid neighbour (how
  // much lower it can go within one grid step, if it varies no faster than between grid
  // points). The tuner's result is never worse than its start (the defaults, `good`), must
  // be within 2 % of the grid's best or better, and no lower than the best minus that
  // neighbour change. (Measured 2026-12-22: defaults 10.36, grid best 8.58 at 0, 0.06, its
  // neighbour change 1.91, tuned 8.48 at 0.022, 0.049; a tuner that stopped at its start
  // or at a point of a 9 x 9 grid (9.86 to 10.49) fails.)
  constexpr int kGrid = 41;
  std::vector<double> value(kGrid * kGrid, std::numeric_limits<double>::quiet_NaN());
  auto low_at = [](int i) { return i / double(kGrid - 1); };
  auto high_at = [](int j) { return 0.01 + j * (2.0 - 0.01) / (kGrid - 1); };
  int best_i = -1, best_j = -1;
  for (int i = 0; i < kGrid; ++i)
    for (int j = 0; j < kGrid; ++j) {
      ParamSet p = valenti.defaults();
      p.set("gain_threshold_low", low_at(i));
      p.set("gain_threshold_high", high_at(j));
      const Evaluation g = objective.evaluate(p);
      if (!g.valid) continue;
      value[i * kGrid + j] = g.value;
      if (best_i < 0 || g.value < value[best_i * kGrid + best_j]) best_i = i, best_j = j;
    }
  REQUIRE(best_i >= 0);
  const double grid_best = value[best_i * kGrid + best_j];
  double neighbour_change = 0.0;
  for (int di = -1; di <= 1; ++di)
    for (int dj = -1; dj <= 1; ++dj) {
      const int i = best_i + di, j = best_j + dj;
      if (i < 0 || j < 0 || i >= kGrid || j >= kGrid || std::isnan(value[i * kGrid + j])) continue;
      neighbour_change = std::max(neighbour_change, value[i * kGrid + j] - grid_best);
    }
  INFO("tuned " << s.best_train << " at " << s.best.get("gain_threshold_low") << ", " << s.best.get("gain_threshold_high")
                << "; defaults " << good.value << "; grid best " << grid_best << " at " << low_at(best_i) << ", "
                << high_at(best_j) << ", neighbour change " << neighbour_change);
  CHECK(s.best_train <= good.value);
  CHECK(s.best_train <= 1.02 * grid_best);
  CHECK(s.best_train >= grid_best - neighbour_change);
  // The reported best is what the objective gives for the returned parameters.
  CHECK(objective.evaluate(s.best).value == s.best_train);
}

TEST_CASE("tuning: a run with NaN estimates is the worst objective, never an improvement", "[tuning][nonfinite]") {
  // BROAD's errors of a NaN estimate were acos(min(1, NaN)) = 0°: a filter that broke at
  // some setting scored a perfect 0 there, and tune reported "improvement 100 %".
  const FilterInfo failing = test::failing_filter_info("failing", 0.5);  // NaN for k_acc < 0.5
  const std::vector<Trial> trials{lively_trial(4, 3.0)};
  ObjectiveOptions oo;
  oo.metric = Metric::kBroadTotal;
  oo.threads = 1;
  ParamSet broken = failing.defaults();
  broken.set("k_acc", 0.1);
  std::size_t evaluated = 0;
  for (std::size_t i = 0; i < trials[0].size(); ++i) evaluated += trials[0].evaluated(i) ? 1 : 0;
  const std::string count = std::to_string(evaluated);
  CHECK_THROWS_WITH(evaluate_trial(failing, broken, trials[0], oo.init, oo.metric, {1.0}),
                    Catch::Contains("failed (" + count + " of " + count + " estimates non-finite"));
  const Objective objective(failing, pointers(trials), oo);
  const Evaluation e = objective.evaluate(broken);
  CHECK_FALSE(e.valid);
  CHECK(e.value == oo.invalid_penalty);
  CHECK_THAT(e.invalid_reason, Catch::Contains("lively_4") && Catch::Contains("non-finite"));
  const Evaluation good = objective.evaluate(failing.defaults());
  REQUIRE(good.valid);
  // The sound run's value is its BROAD total error computed a second way (the estimates
  // kept and scored by compute_metrics): a NaN read as 0 deg, or the penalty, would not be.
  const ErrorMetrics direct = compute_metrics(trials[0], run_filter(failing, failing.defaults(), trials[0], oo.init));
  CHECK(good.value == Approx(trial_error(direct, oo.metric, oo.effective_weights())).epsilon(1e-12));
  // And it is an error of some degrees, not 0: a tilt-only filter has no heading reference,
  // so from the first sample's heading it drifts with the gyro bias and noise.
  CHECK(direct.heading_rmse_deg > 0.1);

  // Every point of the box fails: the defaults (outside it, and sound) stay the result.
  TunerOptions options;
  options.objective = oo;
  options.max_evals = 20;
  options.free_names = {"k_acc"};
  options.bounds = {"k_acc=0.01:0.4"};
  const Summary s = tune(failing, pointers(trials), {}, options);
  CHECK(s.best.get("k_acc") == 1.0);
  CHECK(s.best_train == good.value);
  CHECK(s.train_improvement() == 0.0);
  CHECK(s.invalid_evaluations == s.evaluations - 1);
  CHECK_THAT(s.brief_report(), Catch::Contains("improvement 0.00 %"));

  // A start point that fails is no number to improve on; a sound point found is the result.
  const FilterInfo failing_at_default = test::failing_filter_info("failing_at_default", 2.0);
  options.bounds = {"k_acc=1:10"};
  const Summary from_failed = tune(failing_at_default, pointers(trials), {}, options);
  CHECK_FALSE(from_failed.initial_train_valid);
  CHECK(from_failed.best.get("k_acc") >= 2.0);
  CHECK(from_failed.best_train < 100.0);
  CHECK(std::isnan(from_failed.train_improvement()));
  CHECK_THAT(from_failed.brief_report(), Catch::Contains("train failed ->") && Catch::Contains("improvement n/a") &&
                                             Catch::Contains("the defaults failed: lively_4: run failed ("));

  // Cross-validation: a held-out mean over failed start points is no number either.
  const std::vector<Trial> two{lively_trial(4, 3.0), lively_trial(5, 3.0)};
  const CrossValidationSummary cv = cross_validate(failing_at_default, pointers(two), 2, options);
  CHECK_FALSE(cv.initial_heldout_valid);
  CHECK(cv.best_heldout_valid);
  CHECK_THAT(cv.report(), Catch::Contains("Mean held-out objective: defaults failed, tuned ") &&
                              Catch::Contains("(improvement n/a)"));

  // Nothing but failures: no parameter set is handed out as the tuned one.
  const FilterInfo always_failing = test::failing_filter_info("always_failing", 100.0);
  CHECK_THROWS_WITH(tune(always_failing, pointers(trials), {}, options),
                    Catch::Contains("tuning always_failing: none of the ") &&
                        Catch::Contains(" parameter sets tried gives a valid objective on the training trials (the "
                                        "defaults: lively_4: run failed (") &&
                        Catch::Contains("no parameters to write"));
}

TEST_CASE("tuning: recovers the best value of one AFCKF parameter from a perturbed start", "[tuning]") {
  // The paper's AFCKF: on it the eq. 24 step scale beta has an interior optimum on this trial
  // (with the extensions the objective is nearly flat in beta).
  const FilterInfo& afckf_info = builtin_registry().get("afckf_paper");
  const std::vector<Trial> trials{lively_trial(3)};
  ObjectiveOptions oo;
  oo.metric = Metric::kInclination;
  oo.init = InitMode::kTruth;
  oo.threads = 1;
  const Objective objective(afckf_info, pointers(trials), oo);

  // Fine 1-D scan of beta (eq. 24 step scale) over its log range: 121 points.
  const auto& spec = *std::find_if(afckf_info.schema.begin(), afckf_info.schema.end(),
                                   [](const ParamSpec& s) { return s.name == "beta"; });
  double scan_best = 0.0, scan_best_value = 1e300;
  for (int i = 0; i <= 120; ++i) {
    const double beta = spec.lower * std::pow(spec.upper / spec.lower, i / 120.0);
    ParamSet p = afckf_info.defaults();
    p.set("beta", beta);
    const double v = objective.evaluate(p).value;
    if (v < scan_best_value) {
      scan_best_value = v;
      scan_best = beta;
    }
  }
  // The optimum is interior (not at a bound), so the test says something about search.
  REQUIRE(scan_best > 1.5 * spec.lower);
  REQUIRE(scan_best < spec.upper / 1.5);

  // Start a factor 4 away from it, free only beta.
  const double start = std::max(spec.lower, scan_best / 4.0);
  const FilterInfo perturbed = with_default(afckf_info, "beta", start);
  ParamSet start_set = perturbed.defaults();
  const double start_value = objective.evaluate(start_set).value;
  REQUIRE(start_value > 1.05 * scan_best_value);  // the perturbation clearly matters

  for (const std::string algorithm : {"direct+bobyqa", "bobyqa", "crs2+sbplx"}) {
    INFO(algorithm);
    TunerOptions options;
    options.objective = oo;
    options.algorithm = algorithm;
    options.max_evals = 80;
    options.free_names = {"beta"};
    const Summary s = tune(perturbed, pointers(trials), {}, options);
    const double tuned = s.best.get("beta");
    // Within the scan's grid step (factor 20^(1/120) ≈ 1.025) of the scan's best, and at
    // least as good as the scan up to its resolution.
    CHECK(std::abs(std::log(tuned / scan_best)) < 0.05);
    CHECK(s.best_train <= scan_best_value + 1e-3);
    CHECK(s.best_train < start_value);
    // Every other parameter kept its value.
    for (const auto& p : afckf_info.schema)
      if (p.name != "beta") CHECK(s.best.get(p.name) == perturbed.defaults().get(p.name));
  }
}

TEST_CASE("tuning: tuned parameters improve held-out trials where the defaults are poor", "[tuning]") {
  // Madgwick started at the bottom of its beta range barely corrects the gyro (bias
  // 0.01 rad/s on these flights): the tilt drifts. Tuning on two flights must bring a third,
  // never seen, flight's error down by a wide margin, not merely "not up".
  const std::vector<Trial> train{lively_trial(4, 8.0), lively_trial(5, 8.0)};
  const std::vector<Trial> test{lively_trial(6, 8.0)};
  const FilterInfo& madgwick = builtin_registry().get("madgwick");
  const auto& beta = *std::find_if(madgwick.schema.begin(), madgwick.schema.end(),
                                   [](const ParamSpec& p) { return p.name == "beta"; });
  const FilterInfo poor = with_default(madgwick, "beta", beta.lower);
  TunerOptions options;
  options.objective.threads = 2;
  options.max_evals = 60;
  const Summary s = tune(poor, pointers(train), pointers(test), options);
  REQUIRE(s.best_test.has_value());
  CHECK(*s.best_test < 0.5 * *s.initial_test);
  CHECK(s.best.get("beta") > 10.0 * beta.lower);
  // The bookkeeping: budget, trace and phases agree, and the reported values are what the
  // objective gives for the returned parameters.
  CHECK(s.evaluations <= 60);
  CHECK(static_cast<int>(s.trace.size()) == s.evaluations);
  CHECK(s.global_evaluations + s.local_evaluations + 1 == s.evaluations);
  CHECK(s.trace.front().phase == "defaults");
  for (std::size_t i = 1; i < s.trace.size(); ++i) CHECK(s.trace[i].best <= s.trace[i - 1].best);
  CHECK(s.trace.back().best == s.best_train);
  ObjectiveOptions oo;
  CHECK(Objective(poor, pointers(train), oo).evaluate(s.best).value == s.best_train);
  CHECK(Objective(poor, pointers(train), oo).evaluate(poor.defaults()).value == s.initial_train);
  CHECK(Objective(poor, pointers(test), oo).evaluate(s.best).value == *s.best_test);
}

TEST_CASE("tuning: discrete parameters stay fixed unless freed, and are then rounded", "[tuning]") {
  // A constructed filter whose error is |x − 0.3| + |n − 7| degrees (x real, n whole): the
  // optimum is known, so the search can be checked against it.
  struct Fixed final : Estimator {
    explicit Fixed(double angle) : q(quat_from_euler(angle, 0, 0)) {}
    void reset(const Quat&, Start) override {}
    void update(const MargSample&) override {}
    Quat attitude() const override { return q; }
    Quat q;
  };
  FilterInfo f;
  f.name = "constructed";
  f.schema = {ParamSpec{.name = "x", .default_value = 0.9, .lower = 0.0, .upper = 1.0, .unit = "1", .meaning = "real"},
              ParamSpec{.name = "n",
                        .kind = ParamKind::kInteger,
                        .default_value = 2.0,
                        .lower = 0.0,
                        .upper = 20.0,
                        .unit = "1",
                        .meaning = "whole"}};
  f.build = [](const ParamSet& p, const SensorDescription&) -> std::unique_ptr<Estimator> {
    return std::make_unique<Fixed>((std::abs(p.get("x") - 0.3) + std::abs(p.get("n") - 7.0)) * kRadPerDeg);
  };
  Trial trial = lively_trial(30, 0.5);
  for (auto& q : trial.truth) q = Quat::Identity();
  const std::vector<const Trial*> trials{&trial};
  TunerOptions options;
  options.objective.metric = Metric::kPaper;
  options.objective.threads = 1;
  options.objective.init = InitMode::kTruth;
  options.max_evals = 80;

  // Tunable but discrete: not in the default free set, so it keeps its value.
  REQUIRE(f.schema[1].discrete());
  const Summary only_x = tune(f, trials, {}, options);
  REQUIRE(only_x.free_parameters.size() == 1);
  CHECK(only_x.free_parameters[0].name == "x");
  CHECK(only_x.best.get("n") == 2.0);
  CHECK(only_x.best.get("x") == Approx(0.3).margin(0.01));

  // Freed: searched on whole numbers only, and the known optimum n = 7 is found.
  options.free_names = {"x", "n"};
  const Summary both = tune(f, trials, {}, options);
  CHECK(both.best.get("n") == 7.0);
  for (const auto& e : both.trace) CHECK(std::isfinite(e.objective));
  CHECK(both.best.get("x") == Approx(0.3).margin(0.02));
  CHECK(both.best_train == Approx(std::abs(both.best.get("x") - 0.3)).margin(1e-6));
}

TEST_CASE("tuning: a fixed seed gives identical results, whatever the thread count", "[tuning]") {
  const FilterInfo& mahony = builtin_registry().get("mahony");
  const std::vector<Trial> train{lively_trial(7, 4.0), lively_trial(8, 5.0), lively_trial(9, 3.0)};
  auto run = [&](unsigned threads, std::uint64_t seed) {
    TunerOptions options;
    options.objective.threads = threads;
    options.algorithm = "crs2+sbplx";  // randomised global phase: the seed matters
    options.max_evals = 50;
    options.seed = seed;
    return tune(mahony, pointers(train), {}, options);
  };
  const Summary a = run(1, 11), b = run(2, 11), c = run(2, 11), other = run(2, 12);
  auto objectives = [](const Summary& s) {
    std::vector<double> v;
    for (const auto& e : s.trace) v.push_back(e.objective);
    return v;
  };
  CHECK(objectives(a) == objectives(b));
  CHECK(objectives(b) == objectives(c));
  CHECK(a.best.values() == b.best.values());
  CHECK(a.best_train == b.best_train);
  CHECK(a.best_train_per_trial == b.best_train_per_trial);
  // The seed does steer the randomised search.
  CHECK(objectives(other) != objectives(b));
}

TEST_CASE("tuning: k-fold cross-validation holds out every trial once", "[tuning]") {
  const FilterInfo& madgwick = builtin_registry().get("madgwick");
  const std::vector<Trial> trials{lively_trial(10, 3.0), lively_trial(11, 3.0), lively_trial(12, 3.0),
                                  lively_trial(13, 3.0), lively_trial(14, 3.0)};
  TunerOptions options;
  options.max_evals = 20;
  const CrossValidationSummary cv = cross_validate(madgwick, pointers(trials), 2, options);
  REQUIRE(cv.runs.size() == 2);
  CHECK(cv.runs[0].test_trials == std::vector<std::string>{"lively_10", "lively_12", "lively_14"});
  CHECK(cv.runs[1].test_trials == std::vector<std::string>{"lively_11", "lively_13"});
  CHECK(cv.runs[0].train_trials == cv.runs[1].test_trials);
  CHECK(cv.mean_best_heldout == Approx((*cv.runs[0].best_test + *cv.runs[1].best_test) / 2));
  CHECK(cv.mean_initial_heldout == Approx((*cv.runs[0].initial_test + *cv.runs[1].initial_test) / 2));
  CHECK_THAT(cv.report(), Catch::Contains("Mean held-out objective"));
  CHECK_THROWS_WITH(cross_validate(madgwick, pointers(trials), 6, options), Catch::Contains("--folds 6"));
  CHECK_THROWS_WITH(cross_validate(madgwick, pointers(trials), 1, options), Catch::Contains("--folds 1"));
}

TEST_CASE("tuning: reports, trace CSV and the INI that eval reads back", "[tuning]") {
  const FilterInfo& madgwick = builtin_registry().get("madgwick");
  const std::vector<Trial> train{lively_trial(15, 3.0)};
  TunerOptions options;
  options.max_evals = 15;
  options.seed = 5;
  const Summary s = tune(madgwick, pointers(train), pointers(train), options);
  CHECK_THAT(s.brief_report(), Catch::Contains("madgwick: train"));
  CHECK_THAT(s.full_report(), Catch::Contains("| beta | yes |") && Catch::Contains("## Parameters"));
  const std::string csv = s.trace_csv();
  CHECK(csv.rfind("evaluation,objective,best,elapsed_s,phase\n0,", 0) == 0);
  CHECK(std::count(csv.begin(), csv.end(), '\n') == 16);
  const std::string ini = s.best_ini();
  CHECK_THAT(ini, Catch::Contains("# afckf tune: filter madgwick") && Catch::Contains("seed 5"));
  ParamSet back = madgwick.defaults();
  back.apply_ini(ini, "tuned.ini");
  CHECK(back.values() == s.best.values());
}

TEST_CASE("tuning: afckf tune end to end through the command line", "[tuning]") {
  const auto dir = test::scratch_dir("cli_tune");
  const std::string a = (dir / "a.csv").string(), b = (dir / "b.csv").string();
  write_csv_trial(lively_trial(16, 3.0), a);
  write_csv_trial(lively_trial(17, 3.0), b);
  const std::string out = (dir / "tuned").string();
  const Run r = cli("tune --filter madgwick --train " + a + " --test " + b +
                    " --max-evals 25 --threads 1 --seed 3 --weights 1,1,0.5 --out " + out);
  REQUIRE(r.code == 0);
  CHECK_THAT(r.out, Catch::Contains("madgwick: train"));
  for (const std::string f : {"madgwick.ini", "madgwick.trace.csv", "madgwick.report.md"})
    CHECK(std::filesystem::exists(std::filesystem::path(out) / f));
  // eval reads what tune wrote (both ways).
  const Run e = cli("eval --data " + b + " --filter madgwick --params-dir " + out + " --format csv --threads 1");
  CHECK(e.code == 0);
  const Run e2 = cli("eval --data " + b + " --filter madgwick --params madgwick=" + out +
                     "/madgwick.ini --format csv --threads 1");
  CHECK(e2.code == 0);
  CHECK(e.out == e2.out);

  // Errors are named.
  const Run bad_fix = cli("tune --filter madgwick --train " + a + " --fix gamma=1 --out " + out);
  // Usage errors (exit 2), refused before any trial is read: options outside the schema.
  CHECK(bad_fix.code == 2);
  CHECK_THAT(bad_fix.out, Catch::Contains("unknown parameter 'gamma'"));
  const Run bad_bounds = cli("tune --filter madgwick --train " + a + " --free beta --bounds beta=1:0.1 --out " + out);
  CHECK(bad_bounds.code == 2);
  CHECK_THAT(bad_bounds.out, Catch::Contains("invalid bounds"));
  const Run bad_weights = cli("tune --filter madgwick --train " + a + " --weights 1,1 --out " + out);
  CHECK(bad_weights.code == 2);
  CHECK_THAT(bad_weights.out, Catch::Contains("takes 3 weight(s)"));
  const Run bad_spec = cli("tune --filter madgwick --train sim:damaged-rotor:x --out " + out);
  CHECK(bad_spec.code == 2);
  CHECK_THAT(bad_spec.out, Catch::Contains("sim:damaged-rotor:x"));
  std::filesystem::remove_all(dir);
}
