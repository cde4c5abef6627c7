// Initialisation shared by every filter.
#include <catch2/catch.hpp>

#include <cmath>
#include <limits>

#include "afckf/core/estimator.hpp"
#include "afckf/core/metrics.hpp"
#include "afckf/core/runner.hpp"
#include "afckf/core/synthetic.hpp"
#include "afckf/filters/builtin.hpp"

using namespace afckf;

TEST_CASE("initial attitude from the first acc/mag sample matches the truth", "[runner]") {
  for (const Quat& q0 : {quat_from_euler(0.3, -0.2, 2.5), quat_from_euler(-1.2, 0.6, -3.0), Quat::Identity()}) {
    SyntheticOptions o;
    o.duration_s = 0.1;
    o.initial_attitude = q0;
    const Trial t = make_synthetic_trial(o);
    const Quat init = initial_attitude(t, InitMode::kFirstSample);
    CHECK(broad_errors(init, q0).total < 1e-9);
    CHECK(initial_attitude(t, InitMode::kTruth).coeffs() == t.truth[0].coeffs());
  }
}

TEST_CASE("without a magnetometer the first-sample attitude has the true tilt and zero yaw", "[runner]") {
  SyntheticOptions o;
  o.duration_s = 0.1;
  o.with_mag = false;
  o.initial_attitude = quat_from_euler(0.4, 0.3, 1.0);
  const Trial t = make_synthetic_trial(o);
  const Quat init = initial_attitude(t, InitMode::kFirstSample);
  CHECK(broad_errors(init, o.initial_attitude).inclination < 1e-9);
  // Level and 6D: identity.
  CHECK(broad_errors(attitude_from_acc_mag(Vec3(0, 0, 9.81), Vec3::Zero(), false), Quat::Identity()).total < 1e-12);
  // Body x pointing straight up: still a valid, finite attitude with the right tilt.
  const Quat up = attitude_from_acc_mag(Vec3(9.81, 0, 0), Vec3::Zero(), false);
  CHECK(rotate_body_to_earth(up, Vec3::UnitX()).isApprox(Vec3::UnitZ(), 1e-12));
  // Unusable accelerometer.
  CHECK(attitude_from_acc_mag(Vec3::Zero(), Vec3(1, 0, 0), true).coeffs() == Quat::Identity().coeffs());
  CHECK(attitude_from_acc_mag(Vec3(std::nan(""), 0, 1), Vec3(1, 0, 0), true).coeffs() == Quat::Identity().coeffs());
}

TEST_CASE("init mode parsing and truth requirement", "[runner]") {
  CHECK(parse_init_mode("first") == InitMode::kFirstSample);
  CHECK(parse_init_mode("truth") == InitMode::kTruth);
  CHECK_THROWS_WITH(parse_init_mode("zero"), Catch::Contains("first") && Catch::Contains("truth"));
  Trial t;
  t.name = "x";
  t.samples.resize(1);
  CHECK_THROWS_WITH(initial_attitude(t, InitMode::kTruth), Catch::Contains("ground truth"));
}

TEST_CASE("a reading whose squared norm overflows is not a direction: init first and accmag skip it", "[runner]") {
  // (0, 0, 1e200) is finite, but normalised through its infinite squared norm it becomes zero,
  // which once started --init first and accmag 180 degrees off.
  CHECK_FALSE(usable_vector(Vec3(0.0, 0.0, 1e200)));
  CHECK(usable_vector(Vec3(0.0, 0.0, 1e150)));
  SyntheticOptions o;
  o.duration_s = 1.0;
  o.initial_attitude = quat_from_euler(0.2, -0.1, 0.5);
  Trial t = make_synthetic_trial(o);
  const Quat from_second = attitude_from_acc_mag(t.samples[1].acc, t.samples[0].mag, true);
  t.samples[0].acc = Vec3(0.0, 0.0, 1e200);
  CHECK(initial_attitude(t, InitMode::kFirstSample).angularDistance(from_second) < 1e-9);
  const FilterInfo& accmag = builtin_registry().get("accmag");
  auto filter = accmag.make(accmag.defaults(), t.sensor);
  filter->reset(t.truth[0]);
  filter->update(t.samples[0]);
  CHECK(filter->attitude().angularDistance(t.truth[0]) < 1e-6);
}

TEST_CASE("step_seconds: 0 first, the stamp difference when usable, else the nominal step", "[runner][time]") {
  const double nan = std::numeric_limits<double>::quiet_NaN(), nominal = 1.0 / 512.0;
  CHECK(step_seconds(3.0, nan, nominal) == 0.0);                         // first after reset
  CHECK(step_seconds(3.0, 2.99, nominal) == Approx(0.01).epsilon(1e-12));  // usable
  CHECK(step_seconds(3.0, 3.0, nominal) == nominal);                     // repeated
  CHECK(step_seconds(2.0, 3.0, nominal) == nominal);                     // backwards
  CHECK(step_seconds(nan, 3.0, nominal) == nominal);                     // missing
  CHECK(step_seconds(3.0 + 1.5 * kLongestStepSeconds, 3.0, nominal) == nominal);  // a gap
  CHECK(step_seconds(3.0 + kLongestStepSeconds, 3.0, nominal) == Approx(kLongestStepSeconds));
}

TEST_CASE("a missing time stamp costs no gyro step: the sample after it gets its own step", "[runner][time]") {
  // Gyro integration alone (the `gyro` filter) of a 15.5 rad/s spin at 512 Hz, the rate the
  // damaged Bebop turns at: with exact stamps it follows the truth to rounding. Before the fix,
  // a NaN stamp made the next sample the "first after reset" (dt = 0) and the estimate fell a
  // whole step behind for good: 15.5 rad/s / 512 Hz = 1.73°.
  SyntheticOptions o;
  o.duration_s = 2.0;
  o.rate_hz = 512.0;
  o.with_mag = false;
  o.body_rate_rad_s = [](double) { return Vec3(0.0, 0.0, 15.5); };
  Trial t = make_synthetic_trial(o);
  const FilterInfo& info = builtin_registry().get("gyro");
  for (const std::size_t missing : {std::size_t{0}, std::size_t{1}, std::size_t{300}}) {
    INFO("NaN stamp at sample " << missing);
    Trial holed = t;
    holed.samples[missing].t = std::numeric_limits<double>::quiet_NaN();
    const auto est = run_filter(info, info.defaults(), holed, InitMode::kTruth);
    // The last estimate: one step lost would be 1.73°; the nominal step equals the true one.
    const double err_deg = rotation_angle(quat_multiply(quat_conjugate(est.back()), t.truth.back())) * kDegPerRad;
    CHECK(err_deg < 1e-6);
    CHECK(std::isfinite(err_deg));
  }
}
