// Leave-one-group-out cross-validation and the robust objectives: the grouping of trials
// (BROAD names, trials.json, simulated scenarios, CSV group keys), aggregate_errors on
// hand-computed numbers, cross_validate_groups on a constructed case where the parameter
// fitted to one group is wrong for the other, the per-group view of `afckf broad`/`ablate`,
// and `afckf tune --folds group` end to end.
#include <catch2/catch.hpp>

#include <cmath>
#include <filesystem>
#include <sstream>

#include "afckf/core/error.hpp"
#include "afckf/core/io.hpp"
#include "afckf/core/output.hpp"
#include "afckf/core/synthetic.hpp"
#include "afckf/core/text.hpp"
#include "afckf/filters/builtin.hpp"
#include "afckf/tuning/tuner.hpp"
#include "broad/broad.hpp"
#include "common/report.hpp"
#include "common/trial_groups.hpp"
#include "failing_estimator.hpp"
#include "test_support.hpp"

using namespace afckf;
using namespace afckf::tuning;

namespace {

/// Group "drift": a large gyro bias and no linear acceleration, so the accelerometer is
/// right and a large madgwick beta (trust it) is best. Group "shaky": a good gyro and
/// strong linear accelerations, so the accelerometer misleads and a small beta is best.
Trial constructed_trial(const std::string& group, std::uint64_t seed) {
  SyntheticOptions o;
  o.name = group + "_" + std::to_string(seed);
  o.duration_s = 6.0;
  o.rate_hz = 100.0;
  o.seed = seed;
  const double phase = 0.7 * static_cast<double>(seed);
  o.body_rate_rad_s = [phase](double t) {
    return Vec3(0.6 * std::sin(1.3 * t + phase), 0.5 * std::sin(0.8 * t + 0.4), 0.3 * std::cos(0.5 * t + phase));
  };
  if (group == "drift") {
    o.gyro_bias_rad_s = Vec3(0.06, -0.05, 0.04);
    o.gyro_noise_rad_s = 0.01;
    o.acc_noise_m_s2 = 0.02;
  } else {
    o.linear_acc_enu_m_s2 = [phase](double t) {
      return Vec3(4.0 * std::sin(2.1 * t + phase), 3.5 * std::cos(1.6 * t), 2.0 * std::sin(2.7 * t));
    };
    o.acc_noise_m_s2 = 0.05;
    // A small bias, so that some accelerometer feedback helps (an interior optimum).
    o.gyro_bias_rad_s = Vec3(0.006, -0.005, 0.004);
    o.gyro_noise_rad_s = 0.003;
  }
  o.mag_noise_uT = 0.2;
  Trial t = make_synthetic_trial(o);
  t.metadata.emplace_back("group", group);  // what a CSV's "# group = drift" header line gives
  return t;
}

std::vector<const Trial*> pointers(const std::vector<Trial>& trials) {
  std::vector<const Trial*> out;
  for (const auto& t : trials) out.push_back(&t);
  return out;
}

/// madgwick with only beta free, inclination error, from the true attitude: cheap and
/// one-dimensional, so the best value per group is unambiguous.
TunerOptions beta_options(unsigned threads) {
  TunerOptions o;
  o.objective.metric = Metric::kInclination;
  o.objective.init = InitMode::kTruth;
  o.objective.threads = threads;
  o.free_names = {"beta"};
  o.max_evals = 40;
  return o;
}

}  // namespace

TEST_CASE("group cv: BROAD motion classes from trial names and trials.json groups", "[group_cv]") {
  // Every BROAD trial name, 01..39, and its class by the benchmark's description.
  const std::vector<std::pair<std::string, std::string>> expected = {
      {"01_undisturbed_slow_rotation_A", "slow_rotation"},
      {"04_undisturbed_slow_rotation_with_breaks_A", "slow_rotation"},
      {"05_undisturbed_slow_rotation_with_breaks_B", "slow_rotation"},
      {"07_undisturbed_fast_rotation_B", "fast_rotation"},
      {"09_undisturbed_fast_rotation_with_breaks_B", "fast_rotation"},
      {"12_undisturbed_slow_translation_C", "slow_translation"},
      {"14_undisturbed_slow_translation_with_breaks_B", "slow_translation"},
      {"16_undisturbed_fast_translation_B", "fast_translation"},
      {"18_undisturbed_fast_translation_with_breaks_B", "fast_translation"},
      {"19_undisturbed_slow_combined_240s", "combined"},
      {"21_undisturbed_fast_combined", "combined"},
      {"24_disturbed_tapping_A", "tapping"},
      {"27_disturbed_phone_vibration_B", "vibration"},
      {"30_disturbed_stationary_magnet_C", "stationary_magnet"},
      {"34_disturbed_attached_magnet_3cm", "attached_magnet"},
      {"37_disturbed_office_A", "office_environment"},
      {"39_disturbed_mixed", "mixed"}};
  for (const auto& [name, cls] : expected) {
    INFO(name);
    CHECK(cli::broad_class_from_name(name) == cls);
  }
  // Names that do not follow BROAD's naming have no class (they fall back to other rules).
  for (const std::string name : {"lively_3", "undisturbed_slow_rotation", "02_undisturbed_medium_rotation_B",
                                 "02_disturbed_wind", "02", "_undisturbed_slow_rotation_B"}) {
    INFO(name);
    CHECK(cli::broad_class_from_name(name).empty());
  }
  // trials.json lists groups per trial; speed x motion for the undisturbed ones.
  CHECK(cli::broad_class_from_groups({"all_trials", "undisturbed", "rotation", "slow", "with_breaks"}) ==
        "slow_rotation");
  CHECK(cli::broad_class_from_groups({"all_trials", "undisturbed", "translation", "fast", "no_breaks"}) ==
        "fast_translation");
  CHECK(cli::broad_class_from_groups({"all_trials", "undisturbed", "combined", "slow", "no_breaks"}) == "combined");
  CHECK(cli::broad_class_from_groups({"all_trials", "disturbed", "attached_magnet"}) == "attached_magnet");
  CHECK(cli::broad_class_from_groups({"all_trials", "disturbed", "office_environment"}) == "office_environment");
  CHECK(cli::broad_class_from_groups({"all_trials", "undisturbed", "slow"}).empty());
  CHECK(cli::broad_class_from_groups({}).empty());
}

TEST_CASE("group cv: trial_groups applies its rules in order", "[group_cv]") {
  const auto dir = test::scratch_dir("group_cv_groups");
  // A trials.json that puts a trial into another class than its name says: the file wins;
  // a trial it does not list falls back to its name.
  write_file_atomic((dir / "trials.json").string(),
                    R"({"groups": [{"name": "all_trials"}, {"name": "disturbed"}, {"name": "tapping"}],
                       "trials": {"02_undisturbed_slow_rotation_B": {"groups": ["all_trials", "disturbed", "tapping"]}}})");
  auto trial = [&](const std::string& name, const std::string& source) {
    Trial t;
    t.name = name;
    t.source = source;
    return t;
  };
  std::vector<Trial> trials = {
      trial("02_undisturbed_slow_rotation_B", (dir / "02_undisturbed_slow_rotation_B.hdf5").string()),
      trial("11_undisturbed_slow_translation_B", (dir / "11_undisturbed_slow_translation_B.hdf5").string()),
      trial("healthy_seed3", "sim:healthy"), trial("flight", (dir / "flight.csv").string()),
      trial("other", (dir / "other.csv").string())};
  trials[4].metadata = {{"scenario", "x"}, {"group", "windy"}};
  std::ostringstream log;
  CHECK(cli::trial_groups(pointers(trials), log) ==
        std::vector<std::string>{"tapping", "slow_translation", "healthy", "flight", "windy"});
  CHECK_THAT(log.str(), Catch::Contains("11_undisturbed_slow_translation_B is not listed in"));

  // A group name goes into CSV cells: a comma is refused, naming the trial's file.
  trials[4].metadata = {{"group", "a,b"}};
  CHECK_THROWS_AS(cli::trial_groups(pointers(trials), log), InputError);
  CHECK_THROWS_WITH(cli::trial_groups(pointers(trials), log),
                    Catch::Contains("other.csv: group name 'a,b' holds a comma"));
  // A broken trials.json is an input error naming it, not a silent fallback to the names.
  write_file_atomic((dir / "trials.json").string(), "{\"groups\": [");
  trials[4].metadata.clear();
  CHECK_THROWS_WITH(cli::trial_groups(pointers(trials), log), Catch::Contains("trials.json"));
}

TEST_CASE("group cv: the 22 BROAD trials at hand form 8 classes", "[group_cv][broad]") {
  if (!test::require_broad_file("trials.json")) return;
  const std::filesystem::path dir = test::shared_data_dir();
  const std::vector<std::string> stems = {"02_undisturbed_slow_rotation_B",
                                          "03_undisturbed_slow_rotation_C",
                                          "05_undisturbed_slow_rotation_with_breaks_B",
                                          "07_undisturbed_fast_rotation_B",
                                          "09_undisturbed_fast_rotation_with_breaks_B",
                                          "10_undisturbed_slow_translation_A",
                                          "11_undisturbed_slow_translation_B",
                                          "12_undisturbed_slow_translation_C",
                                          "14_undisturbed_slow_translation_with_breaks_B",
                                          "15_undisturbed_fast_translation_A",
                                          "16_undisturbed_fast_translation_B",
                                          "18_undisturbed_fast_translation_with_breaks_B",
                                          "24_disturbed_tapping_A",
                                          "25_disturbed_tapping_B",
                                          "27_disturbed_phone_vibration_B",
                                          "30_disturbed_stationary_magnet_C",
                                          "31_disturbed_stationary_magnet_D",
                                          "32_disturbed_attached_magnet_1cm",
                                          "33_disturbed_attached_magnet_2cm",
                                          "34_disturbed_attached_magnet_3cm",
                                          "35_disturbed_attached_magnet_4cm",
                                          "36_disturbed_attached_magnet_5cm"};
  // Names and sources only: the grouping reads trials.json, not the recordings.
  std::vector<Trial> trials;
  for (const auto& stem : stems) {
    Trial t;
    t.name = stem;
    t.source = (dir / (stem + ".hdf5")).string();
    trials.push_back(t);
  }
  std::ostringstream log;
  const auto groups = cli::trial_groups(pointers(trials), log);
  CHECK(log.str().empty());
  const std::vector<std::string> expected = {
      "slow_rotation",     "slow_rotation",     "slow_rotation",    "fast_rotation",    "fast_rotation",
      "slow_translation",  "slow_translation",  "slow_translation", "slow_translation", "fast_translation",
      "fast_translation",  "fast_translation",  "tapping",          "tapping",          "vibration",
      "stationary_magnet", "stationary_magnet", "attached_magnet",  "attached_magnet",  "attached_magnet",
      "attached_magnet",   "attached_magnet"};
  CHECK(groups == expected);
  // The file and the names agree on every trial at hand.
  for (std::size_t i = 0; i < stems.size(); ++i) CHECK(cli::broad_class_from_name(stems[i]) == groups[i]);
}

TEST_CASE("group cv: aggregate_errors on hand-computed numbers", "[group_cv][tuning]") {
  // Trials 1, 2 in group 0, 3 in group 1, 10 in group 2.
  const std::vector<double> errors = {1.0, 2.0, 3.0, 10.0};
  const std::vector<std::size_t> group_of = {0, 0, 1, 2};
  CHECK(aggregate_errors(errors, group_of, 3, Aggregate::kTrials) == 4.0);               // 16 / 4
  CHECK(aggregate_errors(errors, group_of, 3, Aggregate::kGroups) == Approx(14.5 / 3));  // (1.5 + 3 + 10) / 3
  CHECK(aggregate_errors(errors, group_of, 3, Aggregate::kWorstGroup) == 10.0);
  // The large group no longer dominates: with three trials of 1 in group 0 the mean over
  // trials falls, the mean over groups does not move.
  CHECK(aggregate_errors({1, 1, 1, 3}, {0, 0, 0, 1}, 2, Aggregate::kTrials) == 1.5);
  CHECK(aggregate_errors({1, 1, 1, 3}, {0, 0, 0, 1}, 2, Aggregate::kGroups) == 2.0);
  CHECK_THROWS_WITH(aggregate_errors(errors, {0, 0, 1}, 3, Aggregate::kGroups), Catch::Contains("4 values but 3"));
  CHECK_THROWS_WITH(aggregate_errors(errors, group_of, 4, Aggregate::kGroups), Catch::Contains("group 3 has no value"));
  CHECK_THROWS_WITH(aggregate_errors(errors, {0, 0, 1, 5}, 3, Aggregate::kGroups), Catch::Contains("out of range"));

  CHECK(parse_aggregate("worst-group") == Aggregate::kWorstGroup);
  CHECK(aggregate_name(parse_aggregate("groups")) == "groups");
  CHECK_THROWS_WITH(parse_aggregate("median"), Catch::Contains("--aggregate 'median'"));
  ObjectiveOptions o;
  CHECK(o.aggregate == Aggregate::kTrials);  // existing scripts keep their objective
  o.aggregate = Aggregate::kGroups;
  CHECK_THAT(o.validate(), Catch::Contains("needs the trials' groups"));
}

TEST_CASE("group cv: the robust objectives through Objective, for any thread count", "[group_cv][tuning]") {
  const std::vector<Trial> trials = {constructed_trial("drift", 1), constructed_trial("drift", 2),
                                     constructed_trial("drift", 3), constructed_trial("shaky", 4)};
  const FilterInfo& madgwick = builtin_registry().get("madgwick");
  ParamSet p = madgwick.defaults();
  p.set("beta", 0.05);
  ObjectiveOptions o = beta_options(1).objective;
  o.trial_groups = {{"drift_1", "drift"}, {"drift_2", "drift"}, {"drift_3", "drift"}, {"shaky_4", "shaky"}};
  const Evaluation plain = Objective(madgwick, pointers(trials), o).evaluate(p);
  REQUIRE(plain.valid);
  const auto& e = plain.per_trial;
  const double drift = (e[0] + e[1] + e[2]) / 3.0;
  for (unsigned threads : {1u, 3u}) {
    o.threads = threads;
    o.aggregate = Aggregate::kTrials;
    CHECK(Objective(madgwick, pointers(trials), o).evaluate(p).value == plain.value);
    o.aggregate = Aggregate::kGroups;
    const Evaluation groups = Objective(madgwick, pointers(trials), o).evaluate(p);
    CHECK(groups.per_trial == e);
    CHECK(groups.value == Approx((drift + e[3]) / 2.0).epsilon(1e-14));
    o.aggregate = Aggregate::kWorstGroup;
    CHECK(Objective(madgwick, pointers(trials), o).evaluate(p).value == Approx(std::max(drift, e[3])).epsilon(1e-14));
  }
  // Bitwise the same over thread counts (the reduction is in trial and group order).
  o.aggregate = Aggregate::kGroups;
  o.threads = 1;
  const double one = Objective(madgwick, pointers(trials), o).evaluate(p).value;
  o.threads = 4;
  CHECK(Objective(madgwick, pointers(trials), o).evaluate(p).value == one);
  // A trial without a group is refused, naming it.
  o.trial_groups.erase("shaky_4");
  CHECK_THROWS_WITH(Objective(madgwick, pointers(trials), o), Catch::Contains("trial shaky_4 has no group"));
}

TEST_CASE("group cv: a parameter fitted to one group is worse on the other, and the report shows it",
          "[group_cv][tuning]") {
  const FilterInfo& madgwick = builtin_registry().get("madgwick");
  const std::vector<Trial> trials = {constructed_trial("drift", 1), constructed_trial("shaky", 2),
                                     constructed_trial("drift", 3), constructed_trial("shaky", 4)};
  const std::vector<std::string> groups = {"drift", "shaky", "drift", "shaky"};
  const TunerOptions options = beta_options(1);

  // The premise, from a scan of beta independent of the tuner: the best beta of "drift" is
  // far above the best beta of "shaky".
  auto scan_best = [&](const std::vector<const Trial*>& set) {
    const Objective objective(madgwick, set, options.objective);
    double best = 0.0, best_value = 1e300;
    for (int i = 0; i <= 80; ++i) {
      ParamSet p = madgwick.defaults();
      p.set("beta", 1e-4 * std::pow(1e4, i / 80.0));  // 1e-4 .. 1, log-spaced
      const double v = objective.evaluate(p).value;
      if (v < best_value) best_value = v, best = p.get("beta");
    }
    return best;
  };
  const double beta_drift = scan_best({&trials[0], &trials[2]});
  const double beta_shaky = scan_best({&trials[1], &trials[3]});
  INFO("best beta: drift " << beta_drift << ", shaky " << beta_shaky);
  REQUIRE(beta_drift > 5.0 * beta_shaky);

  const Summary in_sample = tune(madgwick, pointers(trials), {}, options);
  const GroupCrossValidation cv = cross_validate_groups(madgwick, pointers(trials), groups, options, in_sample);
  REQUIRE(cv.groups == std::vector<std::string>{"drift", "shaky"});
  REQUIRE(cv.runs.size() == 2);
  CHECK_FALSE(cv.evaluate_only);
  // Held out "drift": tuned on the shaky trials only, scored on the drift ones.
  CHECK(cv.runs[0].train_trials == std::vector<std::string>{"shaky_2", "shaky_4"});
  CHECK(cv.runs[0].test_trials == std::vector<std::string>{"drift_1", "drift_3"});
  CHECK(cv.runs[1].train_trials == std::vector<std::string>{"drift_1", "drift_3"});
  // Each fold lands near its group's scanned optimum (within a factor 3 on the log scale).
  const double fold_beta_shaky = cv.runs[0].best.get("beta"), fold_beta_drift = cv.runs[1].best.get("beta");
  INFO("fold beta: without drift " << fold_beta_shaky << ", without shaky " << fold_beta_drift);
  CHECK(fold_beta_shaky < 3.0 * beta_shaky);
  CHECK(fold_beta_shaky > beta_shaky / 3.0);
  CHECK(fold_beta_drift < 3.0 * beta_drift);
  CHECK(fold_beta_drift > beta_drift / 3.0);

  // Out-of-group scores recomputed by a second path: evaluate_trial with the fold's set.
  for (std::size_t i = 0; i < trials.size(); ++i) {
    const ParamSet& p = cv.runs[groups[i] == "drift" ? 0 : 1].best;
    CHECK(cv.out_of_group[i] == evaluate_trial(madgwick, p, trials[i], InitMode::kTruth, Metric::kInclination, {1.0}));
    CHECK(cv.in_sample[i] == in_sample.best_train_per_trial[i]);
    CHECK(cv.defaults[i] == in_sample.initial_train_per_trial[i]);
  }
  // Every group is worse with a beta chosen without it than with the in-sample one: by
  // construction by much more than tuning noise (at least 1.3x); a ratio above 50 would
  // mean a broken run rather than a wrong beta.
  for (std::size_t g = 0; g < 2; ++g) {
    INFO(cv.groups[g]);
    CHECK(cv.group_mean(cv.out_of_group, g) > 1.3 * cv.group_mean(cv.in_sample, g));
  }
  CHECK(cv.ratio() > 1.3);
  CHECK(cv.ratio() < 50.0);
  CHECK(cv.out_of_group_means.trials ==
        Approx((cv.out_of_group[0] + cv.out_of_group[1] + cv.out_of_group[2] + cv.out_of_group[3]) / 4.0));
  CHECK(cv.out_of_group_means.groups ==
        Approx(0.5 * (cv.group_mean(cv.out_of_group, 0) + cv.group_mean(cv.out_of_group, 1))));
  const double worst = std::max(cv.group_mean(cv.out_of_group, 0), cv.group_mean(cv.out_of_group, 1));
  CHECK(cv.out_of_group_means.worst == worst);
  CHECK(cv.out_of_group_means.worst_group == cv.groups[worst == cv.group_mean(cv.out_of_group, 0) ? 0 : 1]);

  const std::string report = cv.report();
  CHECK_THAT(report, Catch::Contains("## Leave-one-group-out cross-validation (2 groups)") &&
                         Catch::Contains("| group | trials | defaults | in-sample tuned | out-of-group tuned |") &&
                         Catch::Contains("| drift | 2 | ") && Catch::Contains("| shaky | 2 | ") &&
                         Catch::Contains("Out-of-group / in-sample: ") && Catch::Contains("| held out | beta |") &&
                         Catch::Contains("| drift | " + format_exact(fold_beta_shaky) + " |") &&
                         Catch::Contains("| (in-sample) | " + format_exact(in_sample.best.get("beta")) + " |"));
  const std::string csv = cv.csv();
  CHECK(csv.rfind("group,trials,defaults,in_sample,out_of_group\ndrift,2,", 0) == 0);
  CHECK_THAT(csv, Catch::Contains("\nmean over trials,4,") && Catch::Contains("\nworst group,4,"));

  // Determinism: the same result for another thread count, bitwise.
  const TunerOptions two = beta_options(2);
  const Summary in_sample_2 = tune(madgwick, pointers(trials), {}, two);
  const GroupCrossValidation cv2 = cross_validate_groups(madgwick, pointers(trials), groups, two, in_sample_2);
  CHECK(cv2.out_of_group == cv.out_of_group);
  CHECK(cv2.in_sample == cv.in_sample);
  CHECK(cv2.csv() == cv.csv());

  // The robust objective on the same trials: --aggregate worst-group picks a beta whose
  // worse group is no worse than that of the mean-over-trials choice (it minimises it).
  TunerOptions robust = options;
  robust.objective.aggregate = Aggregate::kWorstGroup;
  for (std::size_t i = 0; i < trials.size(); ++i) robust.objective.trial_groups[trials[i].name] = groups[i];
  const Summary minimax = tune(madgwick, pointers(trials), {}, robust);
  const auto worst_of = [&](const std::vector<double>& e) {
    return std::max((e[0] + e[2]) / 2.0, (e[1] + e[3]) / 2.0);
  };
  CHECK(minimax.best_train == Approx(worst_of(minimax.best_train_per_trial)));
  CHECK(worst_of(minimax.best_train_per_trial) <= worst_of(in_sample.best_train_per_trial) + 1e-9);
}

TEST_CASE("group cv: nothing free scores the set per group, one group is an error", "[group_cv][tuning]") {
  const FilterInfo& madgwick = builtin_registry().get("madgwick");
  const std::vector<Trial> trials = {constructed_trial("drift", 5), constructed_trial("shaky", 6),
                                     constructed_trial("shaky", 7)};
  TunerOptions options = beta_options(1);
  options.evaluate_only = true;
  const Summary in_sample = tune(madgwick, pointers(trials), {}, options);
  CHECK(in_sample.evaluations == 1);
  CHECK(in_sample.best.values() == in_sample.initial.values());
  const GroupCrossValidation cv =
      cross_validate_groups(madgwick, pointers(trials), {"drift", "shaky", "shaky"}, options, in_sample);
  CHECK(cv.evaluate_only);
  CHECK(cv.runs.empty());
  CHECK(cv.out_of_group == cv.defaults);
  CHECK(cv.in_sample == cv.defaults);
  // The defaults, by a second path.
  CHECK(cv.defaults[1] ==
        evaluate_trial(madgwick, madgwick.defaults(), trials[1], InitMode::kTruth, Metric::kInclination, {1.0}));
  CHECK(cv.defaults_means.groups == Approx(0.5 * (cv.defaults[0] + 0.5 * (cv.defaults[1] + cv.defaults[2]))));
  CHECK_THAT(cv.report(), Catch::Contains("Nothing is tuned (no free parameter)"));

  // With every trial in one group there is nothing to hold out.
  CHECK_THROWS_WITH(cross_validate_groups(madgwick, pointers(trials), {"a", "a", "a"}, options, in_sample),
                    Catch::Contains("--folds group: the 3 trials form 1 group (a)"));
  CHECK_THROWS_WITH(cross_validate_groups(madgwick, pointers(trials), {"a", "b"}, options, in_sample),
                    Catch::Contains("3 trials but 2 group labels"));
  const std::vector<Trial> others = {trials[0], trials[1]};
  CHECK_THROWS_WITH(cross_validate_groups(madgwick, pointers(others), {"a", "b"}, options, in_sample),
                    Catch::Contains("tuned on other trials"));
}

TEST_CASE("group cv: the per-group view of a fixed parameter set", "[group_cv]") {
  // Trials a1, a2, a3 in group a, b1 in group b; two columns.
  const cli::GroupView v = cli::group_view("cap", {"f", "g"}, {"a1", "b1", "a2", "a3"}, {"a", "b", "a", "a"},
                                           {{1.0, 6.0}, {9.0, 2.0}, {2.0, 6.0}, {3.0, 6.0}});
  REQUIRE(v.table.rows.size() == 5);
  CHECK(v.table.rows[0] == std::make_pair(std::string("a (3)"), std::vector<double>{2.0, 6.0}));
  CHECK(v.table.rows[1] == std::make_pair(std::string("b (1)"), std::vector<double>{9.0, 2.0}));
  CHECK(v.table.rows[2] == std::make_pair(std::string("mean over 2 groups"), std::vector<double>{5.5, 4.0}));
  CHECK(v.table.rows[3] == std::make_pair(std::string("worst group"), std::vector<double>{9.0, 6.0}));
  CHECK(v.table.rows[4] == std::make_pair(std::string("mean over 4 trials"), std::vector<double>{3.75, 5.0}));
  CHECK(v.worst_group == std::vector<std::string>{"b", "a"});
  CHECK_THAT(v.markdown, Catch::Contains("Worst group: f b, g a."));
  CHECK(v.json["groups"][0]["trials"] == nlohmann::json({"a1", "a2", "a3"}));
  CHECK(v.json["worst_group"]["f"]["name"] == "b");
  CHECK(v.json["mean_over_groups"]["g"] == 4.0);
  // A failed run (NaN) is never hidden behind a finite worst group.
  const double nan = std::nan("");
  const cli::GroupView failed = cli::group_view("cap", {"f"}, {"a1", "b1"}, {"a", "b"}, {{1.0}, {nan}});
  CHECK(failed.worst_group == std::vector<std::string>{"b"});
  CHECK(failed.json["worst_group"]["f"]["mean"].is_null());
  CHECK_THROWS_WITH(cli::group_view("cap", {"f"}, {"a1"}, {"a", "b"}, {{1.0}}), Catch::Contains("differ in number"));
  // The CSV writer keeps a label holding a comma in one field.
  const cli::NumberTable t{"c", {"variant", "x"}, {{"E: fixed gain, no fuzzy logic", {1.5}}}};
  CHECK(cli::number_table_csv(t) == "variant,x\n\"E: fixed gain, no fuzzy logic\",1.5\n");
}

TEST_CASE("group cv: afckf tune --folds group end to end", "[group_cv][cli]") {
  const auto dir = test::scratch_dir("cli_tune_group");
  std::string train;
  for (const auto& [group, seed] :
       std::vector<std::pair<std::string, int>>{{"drift", 1}, {"shaky", 2}, {"drift", 3}, {"shaky", 4}}) {
    const std::string path = (dir / (group + std::to_string(seed) + ".csv")).string();
    write_csv_trial(constructed_trial(group, static_cast<std::uint64_t>(seed)), path);  // "# group = ..." header
    train += " " + path;
  }
  const std::string out = (dir / "out").string();
  const auto r = test::run_cli(
      "tune --filter madgwick --free beta --metric inclination --init truth --max-evals 30 "
      "--threads 1 --folds group --train" +
      train + " --out " + out);
  INFO(r.out);
  REQUIRE(r.code == 0);
  CHECK_THAT(r.out, Catch::Contains("2 groups among the training trials: drift, shaky") &&
                        Catch::Contains("madgwick: group 1/2 (drift) held out") &&
                        Catch::Contains("madgwick: in-sample "));
  const std::string csv = test::file_text(dir / "out" / "cross_validation.csv");
  CHECK(csv.rfind("filter,group,trials,defaults,in_sample,out_of_group\nmadgwick,drift,2,", 0) == 0);
  const auto json = nlohmann::json::parse(test::file_text(dir / "out" / "cross_validation.json"));
  REQUIRE(json["filters"].size() == 1);
  // The metadata (metadata.hpp): the start point's parameters (beta is free, at its default).
  CHECK(json["schema_version"] == 1);
  CHECK(json["metadata"]["command"] == "tune");
  CHECK(json["metadata"]["settings"]["folds"] == "group");
  CHECK(json["metadata"]["parameters"]["madgwick"]["beta"] ==
        builtin_registry().get("madgwick").defaults().get("beta"));
  CHECK(json["filters"][0]["groups"][1]["trials"] == nlohmann::json({"shaky2", "shaky4"}));
  CHECK(json["filters"][0]["ratio_over_trials"].get<double>() > 1.3);
  CHECK_THAT(test::file_text(dir / "out" / "madgwick.report.md"),
             Catch::Contains("## Leave-one-group-out cross-validation (2 groups)"));

  // Bad input: one group, an unknown aggregate, a --folds that is no number.
  const auto one =
      test::run_cli("tune --filter madgwick --folds group --threads 1 --max-evals 5 --train sim:healthy:1-2:2 --out " +
                    (dir / "one").string());
  CHECK(one.code == 1);  // the trials' groups, not the options, are at fault
  CHECK_THAT(one.out, Catch::Contains("--folds group: the 2 training trials are all in group healthy"));
  CHECK_FALSE(std::filesystem::exists(dir / "one"));
  const auto bad =
      test::run_cli("tune --filter madgwick --aggregate median --train" + train + " --out " + (dir / "bad").string());
  CHECK(bad.code == 2);  // a usage error
  CHECK_THAT(bad.out, Catch::Contains("--aggregate 'median': expected trials, groups or worst-group"));
  const auto folds =
      test::run_cli("tune --filter madgwick --folds groups --train" + train + " --out " + (dir / "bad").string());
  CHECK(folds.code == 2);
  CHECK_THAT(folds.out, Catch::Contains("--folds 'groups': expected 0 (off), a number K >= 2 or 'group'"));

  // --aggregate groups: the report and the INI say what was minimised.
  const auto robust = test::run_cli(
      "tune --filter madgwick --free beta --metric inclination --init truth --threads 1 "
      "--max-evals 10 --aggregate groups --train" +
      train + " --out " + (dir / "robust").string());
  INFO(robust.out);
  REQUIRE(robust.code == 0);
  CHECK_THAT(test::file_text(dir / "robust" / "madgwick.report.md"),
             Catch::Contains("(weights 1; mean over groups of the group means, degrees)"));
  CHECK_THAT(test::file_text(dir / "robust" / "madgwick.ini"),
             Catch::Contains("(weights 1), aggregate groups, init truth"));

  // --evaluate-only: every column is the defaults.
  const auto eval = test::run_cli(
      "tune --filter madgwick --metric inclination --init truth --threads 1 --folds group "
      "--evaluate-only --train" +
      train + " --out " + (dir / "eval").string());
  REQUIRE(eval.code == 0);
  const auto e = nlohmann::json::parse(test::file_text(dir / "eval" / "cross_validation.json"))["filters"][0];
  CHECK(e["evaluate_only"] == true);
  CHECK(e["out_of_group"] == e["defaults"]);
  CHECK(e["in_sample"] == e["defaults"]);
}

TEST_CASE("group cv: afckf broad writes the motion-class tables", "[group_cv]") {
  const auto dir = test::scratch_dir("broad_classes");
  // Three trials named as BROAD names them (no trials.json in the scratch folder): two of
  // slow_rotation, one of vibration; one filter.
  std::vector<Trial> trials(3);
  trials[0].name = "02_undisturbed_slow_rotation_B";
  trials[1].name = "05_undisturbed_slow_rotation_with_breaks_B";
  trials[2].name = "27_disturbed_phone_vibration_B";
  for (auto& t : trials) t.source = (dir / (t.name + ".hdf5")).string();
  cli::broad::Results results{{trials[0].name, trials[1].name, trials[2].name}, {"f"}, std::vector<cli::EvalRow>(3)};
  for (int i = 0; i < 3; ++i) {
    results.rows[i].metrics.total_rmse_deg = 1.0 + i;  // 1, 2, 3
    results.rows[i].metrics.heading_rmse_deg = 10.0 * (i + 1);
    results.rows[i].metrics.inclination_rmse_deg = 0.5;
  }
  std::ostringstream log;
  const std::string section =
      cli::broad::write_class_tables(dir.string(), results, trials, cli::RunMetadata{"broad"}, log);
  CHECK_THAT(section, Catch::Contains("## Motion classes: the leave-one-out view") &&
                          Catch::Contains("| slow_rotation (2) | 1.50 |") &&
                          Catch::Contains("| vibration (1) | 3.00 |"));
  // Mean over classes (1.5 + 3) / 2 = 2.25, over trials 6 / 3 = 2: the one vibration trial
  // weighs as much as the two slow-rotation ones.
  // The CSV for a program: the group and its trials in columns of their own, not "NAME (N)".
  CHECK(test::file_text(dir / "classes_total_rmse_deg.csv") ==
        "group,n_trials,f\nslow_rotation,2,1.5\nvibration,1,3\nmean_over_groups,3,2.25\nworst_group,,3\n"
        "mean_over_trials,3,2\n");
  const auto json = nlohmann::json::parse(test::file_text(dir / "classes.json"));
  // One member per metric, named as every output names it (metric_fields).
  CHECK(json["schema_version"] == 1);
  CHECK(json["heading_rmse_deg"]["worst_group"]["f"]["name"] == "vibration");
  CHECK(json["heading_rmse_deg"]["mean_over_groups"]["f"] == 22.5);
  CHECK(json["inclination_rmse_deg"]["mean_over_trials"]["f"] == 0.5);
}

TEST_CASE("group cv: a failed start point is 'failed' in every output, never a number", "[group_cv][tuning]") {
  // NaN estimates for k_acc < 2, the default 1: the defaults fail on every trial, the tuner
  // finds sets that run (k_acc >= 2) in-sample and in each fold.
  const FilterInfo failing = test::failing_filter_info("failing_at_default", 2.0);
  const std::vector<Trial> trials = {constructed_trial("drift", 8), constructed_trial("shaky", 9)};
  TunerOptions options = beta_options(1);
  options.free_names = {"k_acc"};
  options.bounds = {"k_acc=1:10"};
  options.max_evals = 15;
  const Summary in_sample = tune(failing, pointers(trials), {}, options);
  REQUIRE_FALSE(in_sample.initial_train_valid);
  const GroupCrossValidation cv =
      cross_validate_groups(failing, pointers(trials), {"drift", "shaky"}, options, in_sample);
  CHECK(std::isnan(cv.defaults[0]));
  CHECK(std::isnan(cv.defaults_means.trials));
  CHECK(std::isnan(cv.defaults_means.worst));
  CHECK(std::isfinite(cv.out_of_group_means.groups));
  CHECK(std::isfinite(cv.ratio()));
  CHECK_THAT(cv.report(), Catch::Contains("| over 2 trials | failed | ") && Catch::Contains("| drift | 1 | failed | "));
  CHECK_THAT(cv.csv(), Catch::Contains("\ndrift,1,,") && Catch::Contains("\nmean over trials,2,,"));
}
