// Adding an estimator (docs/estimator-contract.md): the worked example of
// docs/examples/tilt_complementary.{hpp,cpp} is registered with one line, in a local copy of
// the builtin registry, and then runs the generic scenario suite with no other edit (it has
// no row in the threshold table, so the default row applies).
#include <catch2/catch.hpp>

#include <cmath>

#include "afckf/core/runner.hpp"
#include "afckf/core/synthetic.hpp"
#include "afckf/filters/builtin.hpp"
#include "filter_scenarios.hpp"
#include "tilt_complementary.hpp"

using namespace afckf;

namespace {

/// The builtin filters plus the example: what filters/src/builtin.cpp would hold with the
/// example's line added there.
Registry registry_with_example() {
  Registry local;
  register_builtin_filters(local);
  local.add(tilt_complementary_info());  // the one line
  return local;
}

}  // namespace

TEST_CASE("adding an estimator: one line registers the example beside the builtin filters", "[example]") {
  const Registry local = registry_with_example();
  CHECK(local.all().size() == builtin_registry().all().size() + 1);
  REQUIRE(local.contains("tilt_complementary"));
  CHECK_FALSE(builtin_registry().contains("tilt_complementary"));  // only the tests know it
  const FilterInfo& info = local.get("tilt_complementary");
  // The schema comes from the param(...) declarations, defaults from the Params struct.
  const ParamSet defaults = info.defaults();
  CHECK(defaults.get("k_acc") == 1.0);
  CHECK(defaults.get("k_mag") == 1.0);
  CHECK(defaults.get_bool("use_magnetometer"));
  CHECK(defaults.spec("use_magnetometer").kind == ParamKind::kBoolean);
  CHECK_FALSE(defaults.spec("use_magnetometer").tunable);
  CHECK(info.uses_magnetometer());
  // Bounds are enforced by every ParamSet, with the filter's name in the message.
  ParamSet p = info.defaults();
  CHECK_THROWS_WITH(p.set("k_acc", 50.0), Catch::Contains("tilt_complementary.k_acc = "));
}

TEST_CASE("adding an estimator: the example passes the generic scenario suite with the default row",
          "[example][scenarios]") {
  const Registry local = registry_with_example();
  const FilterInfo& info = local.get("tilt_complementary");
  REQUIRE_FALSE(test::has_threshold_row(info.name));
  test::run_filter_scenarios(info);
}

TEST_CASE("adding an estimator: a tilt error decays as exp(-k_acc t)", "[example]") {
  // Eq. (2) at rest with exact sensors: the tilt error is φ(0) exp(−k_acc t) at every sample.
  SyntheticOptions o;
  o.duration_s = 3.0;
  o.rate_hz = 100.0;
  const Trial trial = make_synthetic_trial(o);
  const FilterInfo info = tilt_complementary_info();
  ParamSet values = info.defaults();
  values.set("k_acc", 2.0);
  values.set("use_magnetometer", 0.0);
  const double phi0 = 20 * kRadPerDeg;
  const Quat q0 = quat_multiply(quat_exp(Vec3(phi0, 0, 0)), trial.truth.front());  // tilted about east
  auto estimator = info.make(values, trial.sensor);
  const auto est = run_estimator(*estimator, trial, q0);
  for (std::size_t i : {std::size_t{50}, std::size_t{100}, std::size_t{299}}) {
    const double t = trial.samples[i].t - trial.samples.front().t;
    INFO("sample " << i << ", t = " << t << " s");
    CHECK(rotation_angle(quat_multiply(est[i], quat_conjugate(trial.truth[i]))) ==
          Approx(phi0 * std::exp(-2.0 * t)).epsilon(1e-6));
  }
}

TEST_CASE("adding an estimator: print the example's scenario values", "[.][measure]") {
  test::print_scenario_values(tilt_complementary_info());
}
