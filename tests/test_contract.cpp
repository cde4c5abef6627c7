// What a filter is given, the same for every registered filter: the start (a given attitude
// is held, an estimated one may be revised), the magnetometer (a reading given is used), and
// the magnetometer's own time step (one policy, in FilterBase).
#include <catch2/catch.hpp>

#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "afckf/core/estimator.hpp"
#include "afckf/core/metrics.hpp"
#include "afckf/core/runner.hpp"
#include "afckf/core/synthetic.hpp"
#include "afckf/filters/afckf.hpp"
#include "afckf/filters/builtin.hpp"

using namespace afckf;

namespace {

/// The smallest FilterBase: it records what the base hands each step (the time step, the
/// magnetometer's step and the start kind), so the policy is tested where it is written.
struct ProbeParams {};
struct ProbeState {};
class Probe final : public FilterBase<Probe, ProbeParams, ProbeState> {
 public:
  explicit Probe(const SensorDescription& sensor) : FilterBase(ProbeParams{}, sensor) {
    reset(Quat::Identity(), Start::kEstimated);
  }
  Quat attitude() const override { return Quat::Identity(); }
  void start(const Quat&) { started_as = start_kind(); }
  void step(const MargSample& s, double dt) {
    steps.push_back(dt);
    if (s.mag_fresh && usable_vector(s.mag)) mag_gaps.push_back(magnetometer_gap_seconds());
  }
  std::vector<double> steps, mag_gaps;
  Start started_as = Start::kGiven;
};

MargSample sample_at(double t, bool fresh, Vec3 mag = Vec3(0, 20, -44)) {
  MargSample s;
  s.t = t;
  s.acc = Vec3(0, 0, kStandardGravity);
  s.mag = mag;
  s.mag_fresh = fresh;
  return s;
}

/// BROAD's heading error (broad_errors().heading, 2 atan(|z|/|w|) of the earth-frame error
/// rotation) with its sign: positive when `estimate` is turned anticlockwise about up.
double heading_difference_rad(const Quat& estimate, const Quat& truth) {
  const Quat d = estimate * truth.conjugate();
  return 2.0 * std::atan(d.z() / d.w());
}

/// A static, tilted and headed body with low sensor noise: what every filter started at the
/// truth must hold.
Trial static_trial(double duration_s, std::uint64_t seed) {
  SyntheticOptions o;
  o.duration_s = duration_s;
  o.rate_hz = 200.0;
  o.initial_attitude = quat_from_euler(0.3, -0.2, 0.7);
  o.body_rate_rad_s = [](double) { return Vec3::Zero(); };
  // A quiet sensor at rest: 0.05 °/s, 0.5 mg, 0.05 µT per sample. One sample's measurement
  // is then 0.06° off (the accelerometer alone), which is what a filter that re-starts from
  // its first samples shows.
  o.gyro_noise_rad_s = 0.05 * kRadPerDeg;
  o.acc_noise_m_s2 = 0.005;
  o.mag_noise_uT = 0.05;
  o.seed = seed;
  return make_synthetic_trial(o);
}

}  // namespace

TEST_CASE("FilterBase: the magnetometer's step is the time since the previous usable fresh sample", "[contract]") {
  SensorDescription sensor;
  sensor.imu_rate_hz = 64.0;
  Probe p(sensor);
  CHECK(p.started_as == Start::kEstimated);  // a fresh filter knows nothing
  p.reset(Quat::Identity());
  CHECK(p.started_as == Start::kGiven);  // reset(q0) is a given attitude
  // An 8 Hz magnetometer on a 64 Hz IMU (stamps i/64 are exact in binary): the first fresh
  // sample has no interval, each later one 1/8 s, the sum of the 8 IMU steps between them.
  for (int i = 0; i < 64; ++i) p.update(sample_at(i / 64.0, i % 8 == 0));
  REQUIRE(p.mag_gaps.size() == 8);
  CHECK(p.mag_gaps[0] == 0.0);
  for (std::size_t k = 1; k < p.mag_gaps.size(); ++k) CHECK(p.mag_gaps[k] == 0.125);

  // An unusable fresh reading (NaN) is not a sample: the next usable one spans both
  // intervals. A missing IMU stamp takes the nominal step, here 1/64 s as well.
  p.reset(Quat::Identity());
  p.mag_gaps.clear();
  const double nan = std::numeric_limits<double>::quiet_NaN();
  p.update(sample_at(0.0, true));
  for (int i = 1; i <= 16; ++i)
    p.update(sample_at(i == 5 ? nan : i / 64.0, i % 8 == 0, i == 8 ? Vec3(nan, 0, 0) : Vec3(0, 20, -44)));
  REQUIRE(p.mag_gaps.size() == 2);
  CHECK(p.mag_gaps[1] == 0.25);

  // A dropout longer than kLongestMagnetometerGapSeconds counts as that.
  p.reset(Quat::Identity());
  p.mag_gaps.clear();
  for (int i = 0; i <= 64 * 3; ++i) p.update(sample_at(i / 64.0, i == 0 || i == 64 * 3));
  REQUIRE(p.mag_gaps.size() == 2);
  CHECK(p.mag_gaps[1] == kLongestMagnetometerGapSeconds);
}

TEST_CASE("afckf: an 8 Hz magnetometer trains the heading bias per second as a 64 Hz one does", "[contract][afckf]") {
  // The heading-bias integral of the extension adds gain·(1 − y)·innovation·Δt per fresh
  // sample, Δt the magnetometer's interval: per second of recording it should not depend on
  // the magnetometer's rate. A 0.1 s cap on Δt gave an 8 Hz magnetometer (Δt 0.125 s) 0.8
  // of the integral; this separates 1 from 0.8.
  auto learned_bias_z = [](int mag_every) {
    SyntheticOptions o;
    // Turning about the vertical at 0.3 rad/s, so that the rest detector (which learns a bias
    // at rest, whatever the magnetometer) stays out; 10 s of a 0.01 1/s integral are early in
    // its transient, where a rate difference shows (by 30 s at rest both had converged).
    o.duration_s = 10.0;
    o.rate_hz = 64.0;
    o.mag_every = mag_every;
    o.body_rate_rad_s = [](double) { return Vec3(0.0, 0.0, 0.3); };
    o.gyro_bias_rad_s = Vec3(0.0, 0.0, 0.5 * kRadPerDeg);
    const Trial t = make_synthetic_trial(o);
    AfckfParams params;
    params.heading_bias_gain = 0.01;  // faster than the default 0.001, so 10 s show its rate
    Afckf filter(params, t.sensor);
    filter.reset(t.truth.front());
    for (const MargSample& s : t.samples) filter.update(s);
    return filter.state().gyro_bias_rad_s.z();
  };
  const double at_64_hz = learned_bias_z(1), at_8_hz = learned_bias_z(8);
  INFO("bias z learned: 64 Hz " << at_64_hz << " rad/s, 8 Hz " << at_8_hz << " rad/s");
  REQUIRE(at_64_hz > 0.1 * 0.5 * kRadPerDeg);  // the integral runs at all
  // The two differ only by the yaw channel's sampling (the innovation between 8 Hz samples
  // grows a little more): within 10 %. Measured 2026-12-22: 1.020; with the old 0.1 s cap
  // (the same code, the cap restored) 0.828.
  CHECK(at_8_hz / at_64_hz == Approx(1.0).margin(0.1));
}

TEST_CASE("contract: every filter started at a given attitude holds it from the first sample", "[contract]") {
  // `--init truth`: the attitude at the first sample is known. A filter that re-started from
  // its first measurement was that measurement's noise off at once: 0.06° (vqf, mekf: the
  // first sample's inclination) to 0.11° (roetenberg) here before the fix, while every
  // filter that holds q0 is within 0.001° at the first sample (the gyro's noise over no
  // time, or one gradient step of valenti's). Over the first 0.1 s (20 samples) the error
  // stays ≤ 0.1°, the limit asked of a given start, except madgwick's: its gradient step has
  // the fixed length 2βΔt (0.057° at 200 Hz) whatever the error, so at rest with any noise it
  // wanders by that much per sample from the second sample on (0.096° within this trial's
  // first second, 0.13° in the Python test's): its floor, not its start. accmag is left out:
  // it has no state, its estimate is each sample's measurement.
  for (std::uint64_t seed : {3, 4}) {
    const Trial t = static_trial(1.0, seed);
    for (const FilterInfo& info : builtin_registry().all()) {
      if (info.name == "accmag") continue;
      INFO(info.name << ", seed " << seed);
      const std::vector<Quat> est = run_filter(info, info.defaults(), t, InitMode::kTruth);
      CHECK(broad_errors(est[0], t.truth[0]).total * kDegPerRad <= 0.01);
      if (info.name == "madgwick") continue;  // its fixed step (below)
      double worst = 0.0;
      for (std::size_t i = 0; i < 20; ++i) worst = std::max(worst, broad_errors(est[i], t.truth[i]).total);
      CHECK(worst * kDegPerRad <= 0.1);
    }
  }
}

TEST_CASE("contract: an estimated start is revised from the samples, a given one is kept", "[contract]") {
  // The two starts differ where they should: started 20° off the truth, an estimated start
  // (Start::kEstimated) of the filters whose paper starts from the measurements is corrected
  // within the first second, the given start is held (its error shrinks only with the
  // filter's normal, slow gain).
  const Trial t = static_trial(1.0, 4);
  const Quat wrong = t.truth.front() * quat_exp(Vec3(20.0 * kRadPerDeg, 0.0, 0.0));
  for (const char* name : {"roetenberg", "mekf", "vqf"}) {
    INFO(name);
    const FilterInfo& info = builtin_registry().get(name);
    auto estimator = info.make(info.defaults(), t.sensor);
    const double estimated = broad_errors(run_estimator(*estimator, t, wrong, Start::kEstimated).back(), t.truth.back()).total;
    const double given = broad_errors(run_estimator(*estimator, t, wrong, Start::kGiven).back(), t.truth.back()).total;
    CHECK(estimated * kDegPerRad < 2.0);
    CHECK(given * kDegPerRad > 10.0);
  }
}

TEST_CASE("contract: a magnetometer reading given is used by every 9D filter, whatever has_mag says",
          "[contract]") {
  // A heading-only disturbance: from 5 s on, the field turns by 30° about the vertical (its
  // norm and dip unchanged, so no disturbance test can see it). Every filter that reads the
  // magnetometer must turn its heading towards it; gyro-only filters and use_magnetometer =
  // false must not. The trial's sensor says has_mag = false, as a caller's default does.
  SyntheticOptions o;
  o.duration_s = 25.0;
  o.rate_hz = 100.0;
  o.initial_attitude = quat_from_euler(0.1, 0.05, 0.4);
  o.body_rate_rad_s = [](double) { return Vec3::Zero(); };
  const Vec3 field = o.earth_field_enu_uT;
  const Vec3 turned = Eigen::AngleAxisd(30.0 * kRadPerDeg, Vec3::UnitZ()) * field;
  o.mag_disturbance_enu = [field, turned](double t) { return t >= 5.0 ? Vec3(turned - field) : Vec3::Zero(); };
  Trial t = make_synthetic_trial(o);
  Trial described = t;
  t.sensor.has_mag = false;
  t.sensor.mag_rate_hz = 0.0;
  for (const FilterInfo& info : builtin_registry().all()) {
    INFO(info.name);
    const std::vector<Quat> est = run_filter(info, info.defaults(), t, InitMode::kTruth);
    // The field turned +30° about the vertical looks like the body turned −30°.
    const double moved_deg = heading_difference_rad(est.back(), t.truth.back()) * kDegPerRad;
    if (info.uses_magnetometer()) {
      // The trial is noise-free: without the magnetometer the heading would not move at all.
      // 20 s after the turn every filter has moved towards it, by 4.8° (roetenberg, whose
      // disturbance state takes the turn as a disturbance and lets it go slowly) to the whole
      // 30°; a filter that also learns a gyro bias from the heading may overshoot a little
      // (mekf: 32°). Outside (−45°, −2°) the magnetometer is not read, or read with the
      // wrong sign or scale.
      CHECK(moved_deg < -2.0);
      CHECK(moved_deg > -45.0);
      // has_mag describes the trial; it does not switch the magnetometer: the same estimates.
      described.sensor.mag_rate_hz = 0.0;
      const std::vector<Quat> with_has_mag = run_filter(info, info.defaults(), described, InitMode::kTruth);
      bool identical = true;
      for (std::size_t i = 0; i < est.size(); ++i) identical = identical && est[i].coeffs() == with_has_mag[i].coeffs();
      CHECK(identical);
      // use_magnetometer = false is the one switch: then the turn is not seen.
      // (accmag is left out: without the magnetometer it has no heading at all, 0.)
      ParamSet off = info.defaults();
      if (off.contains("use_magnetometer") && info.name != "accmag") {
        off.set("use_magnetometer", 0.0);
        const std::vector<Quat> six_d = run_filter(info, off, t, InitMode::kTruth);
        CHECK(std::abs(heading_difference_rad(six_d.back(), t.truth.back())) * kDegPerRad < 1.0);
      }
    } else {
      CHECK(std::abs(moved_deg) < 1.0);
    }
  }
}
