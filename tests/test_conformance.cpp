// The conformance suite: every registered filter, whatever its kind, must satisfy the
// estimator contract (core/estimator.hpp) on random and adversarial input.
#include <algorithm>
#include <catch2/catch.hpp>
#include <cmath>
#include <cstring>
#include <set>
#include <string>

#include "afckf/core/metrics.hpp"
#include "afckf/core/runner.hpp"
#include "afckf/core/synthetic.hpp"
#include "afckf/filters/builtin.hpp"

using namespace afckf;

namespace {

constexpr std::size_t kSamples = 100000;

/// Random motion interleaved with adversarial samples: zeros, huge values, NaN/Inf in one
/// sensor, repeated and backward time stamps, stale magnetometer.
std::vector<MargSample> adversarial_samples(std::uint64_t seed, bool with_mag) {
  NormalSource n(seed);
  std::vector<MargSample> out(kSamples);
  double t = 0.0;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i < kSamples; ++i) {
    MargSample& s = out[i];
    t += 0.005;
    s.t = t;
    s.gyr = n.vec3(n.uniform01() < 0.1 ? 20.0 : 1.0);
    s.acc = Vec3(0, 0, 9.81) + n.vec3(n.uniform01() < 0.1 ? 30.0 : 1.0);
    s.mag = with_mag ? Vec3(Vec3(0, 19, -45) + n.vec3(5.0)) : Vec3::Zero();
    s.mag_fresh = with_mag && n.uniform01() < 0.5;
    switch (i % 97) {
      case 3:
        s.gyr.setZero();
        s.acc.setZero();
        s.mag.setZero();
        break;
      case 7: s.acc *= 1e12; break;
      case 11: s.gyr *= 1e12; break;
      case 13: s.mag *= 1e12; break;
      case 17: s.gyr.y() = nan; break;
      case 19: s.acc.z() = nan; break;
      case 23: s.mag.x() = nan; break;
      case 29: s.acc.x() = inf; break;
      case 31: s.gyr.z() = -inf; break;
      case 37: s.t = out[i - 1].t; break;  // repeated time stamp
      case 41:
        s.t = out[i - 1].t - 1.0;
        t = s.t;
        break;                    // time going backwards
      case 43: s.t = nan; break;  // missing time
      case 47:
        s.t += 100.0;
        t = s.t;
        break;                                     // a long gap
      case 53: s.acc = Vec3(1e-300, 0, 0); break;  // denormal-sized vector
      case 59:
        s.mag = Vec3(1e-300, 0, 0);
        s.mag_fresh = with_mag;
        break;
      default: break;
    }
  }
  return out;
}

/// A smooth realistic trial with truth, for the reset and determinism checks.
Trial smooth_trial() {
  SyntheticOptions o;
  o.duration_s = 20;
  o.rate_hz = 200;
  o.mag_every = 2;
  o.body_rate_rad_s = [](double t) { return Vec3(0.5 * std::sin(t), 0.4 * std::cos(0.7 * t), 1.0); };
  o.gyro_noise_rad_s = 0.003;
  o.acc_noise_m_s2 = 0.05;
  o.mag_noise_uT = 0.3;
  o.gyro_bias_rad_s = Vec3(0.01, -0.01, 0.005);
  return make_synthetic_trial(o);
}

bool bitwise_equal(const std::vector<Quat>& a, const std::vector<Quat>& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(Quat)) == 0;
}

SensorDescription sensor_for(bool with_mag) {
  SensorDescription s;
  s.imu_rate_hz = 200;
  s.has_mag = with_mag;
  s.mag_rate_hz = with_mag ? 100 : 0;
  s.field_norm = with_mag ? Vec3(0, 19, -45).norm() : 0.0;
  s.earth_field_enu = with_mag ? Vec3(0, 19, -45) : Vec3::Zero();
  s.gyro_noise_rad_s = 0.003;
  s.acc_noise_m_s2 = 0.05;
  s.mag_noise = with_mag ? 0.3 : 0.0;
  s.gyro_range_rad_s = 34.9;
  return s;
}

}  // namespace

TEST_CASE("conformance: unit-norm finite output on random and adversarial input", "[conformance]") {
  const Registry& registry = builtin_registry();
  const std::string name = GENERATE_COPY(from_range(registry.names()));
  const bool with_mag = GENERATE(true, false);
  INFO("filter " << name << (with_mag ? " (MARG input)" : " (6D input)"));
  const auto& info = registry.get(name);
  auto est = info.make(info.defaults(), sensor_for(with_mag));
  est->reset(quat_from_euler(0.1, 0.2, 0.3));
  const auto samples = adversarial_samples(with_mag ? 11 : 12, with_mag);
  std::size_t bad = 0, first_bad = kSamples;
  for (std::size_t i = 0; i < samples.size(); ++i) {
    est->update(samples[i]);
    const Quat q = est->attitude();
    if (!q.coeffs().allFinite() || std::abs(q.norm() - 1.0) > 1e-6) {
      if (bad++ == 0) first_bad = i;
    }
  }
  INFO("first bad output at sample " << first_bad << " (case " << first_bad % 97 << ")");
  CHECK(bad == 0);
}

TEST_CASE("conformance: reset gives bitwise the same run as a fresh instance", "[conformance]") {
  const Registry& registry = builtin_registry();
  const std::string name = GENERATE_COPY(from_range(registry.names()));
  INFO("filter " << name);
  const auto& info = registry.get(name);
  const Trial trial = smooth_trial();
  const auto fresh = run_filter(info, info.defaults(), trial, InitMode::kFirstSample);
  auto reused = info.make(info.defaults(), trial.sensor);
  // Dirty it first with other input, then reset through the shared runner.
  reused->reset(quat_from_euler(1.0, -0.5, 2.0));
  for (const auto& s : adversarial_samples(5, true)) reused->update(s);
  const auto again = run_estimator(*reused, trial, InitMode::kFirstSample);
  CHECK(bitwise_equal(fresh, again));
}

TEST_CASE("conformance: two runs are bitwise identical", "[conformance]") {
  const Registry& registry = builtin_registry();
  const std::string name = GENERATE_COPY(from_range(registry.names()));
  INFO("filter " << name);
  const auto& info = registry.get(name);
  const Trial trial = smooth_trial();
  const auto a = run_filter(info, info.defaults(), trial, InitMode::kTruth);
  const auto b = run_filter(info, info.defaults(), trial, InitMode::kTruth);
  CHECK(bitwise_equal(a, b));
}

TEST_CASE("conformance: reasonable accuracy on a clean smooth trial from the true start", "[conformance]") {
  // Not a ranking: one bound for all that catches sign and frame errors in any filter that
  // fuses gravity. On this noise-free trial the worst inclination error was 0.23 deg
  // (afckf_paper; madgwick 0.22, mahony 0.20, afckf 0.18, the others below 1e-4).
  const Registry& registry = builtin_registry();
  const std::string name = GENERATE_COPY(from_range(registry.names()));
  INFO("filter " << name);
  const auto& info = registry.get(name);
  SyntheticOptions o;
  o.duration_s = 20;
  o.body_rate_rad_s = [](double t) { return Vec3(0.3 * std::sin(t), 0.3 * std::cos(0.7 * t), 0.5); };
  const Trial trial = make_synthetic_trial(o);
  const auto est = run_filter(info, info.defaults(), trial, InitMode::kTruth);
  double worst_incl = 0.0, worst_heading = 0.0;
  for (std::size_t i = 0; i < trial.size(); ++i) {
    const BroadErrors e = broad_errors(est[i], trial.truth[i]);
    worst_incl = std::max(worst_incl, e.inclination);
    worst_heading = std::max(worst_heading, e.heading);
  }
  INFO("worst inclination " << worst_incl * kDegPerRad << " deg, worst heading " << worst_heading * kDegPerRad << " deg");
  CHECK(worst_incl * kDegPerRad < 0.35);
  // The heading too: a filter can keep the tilt and slip its heading frame (a field read in
  // NED or NWU as if ENU, a declination with the wrong sign, a swapped magnetometer axis),
  // which moves the heading by tens of degrees and leaves the inclination alone. The trial
  // is 9D and noise-free with a constant field: the gyro (exact integration from the true
  // start) and the filters whose corrections vanish at the truth stay within 1e-4 deg; those
  // that lag a turning measurement (a low-pass or a gradient step) worst 0.46 deg (measured
  // 2026-12-22: afckf_paper; afckf 0.27, mahony 0.19, madgwick 0.14). The bound is 1.5 times
  // the worst, as for the inclination: 0.7 deg.
  CHECK(worst_heading * kDegPerRad < 0.7);
}

TEST_CASE("conformance: every parameter outside its bounds is rejected", "[conformance]") {
  const Registry& registry = builtin_registry();
  for (const auto& info : registry.all()) {
    for (const auto& spec : info.schema) {
      INFO(info.name << "." << spec.name);
      ParamSet p = info.defaults();
      const std::string qualified = info.name + "." + spec.name + " = ";
      CHECK_THROWS_WITH(p.set(spec.name, spec.upper + (std::abs(spec.upper) + 1.0)), Catch::Contains(qualified));
      CHECK_THROWS_WITH(p.set(spec.name, spec.lower - (std::abs(spec.lower) + 1.0)), Catch::Contains(qualified));
      CHECK_THROWS_WITH(p.set(spec.name, std::numeric_limits<double>::quiet_NaN()), Catch::Contains("not finite"));
      if (spec.discrete()) CHECK_THROWS_WITH(p.set(spec.name, spec.lower + 0.5), Catch::Contains(qualified));
      CHECK(p.values() == info.defaults().values());  // nothing rejected was stored
      CHECK_NOTHROW(info.make(p, sensor_for(true)));
    }
  }
}

TEST_CASE("conformance: diagnostics are named once, in snake_case, and finite on adversarial input", "[conformance]") {
  const Registry& registry = builtin_registry();
  const std::string name = GENERATE_COPY(from_range(registry.names()));
  const bool with_mag = GENERATE(true, false);
  INFO("filter " << name << (with_mag ? " (MARG input)" : " (6D input)"));
  const auto& info = registry.get(name);
  auto est = info.make(info.defaults(), sensor_for(with_mag));
  const auto signals = est->diagnostic_signals();
  std::set<std::string> names;
  for (const DiagnosticSignal& s : signals) {
    const std::string n = s.name;
    INFO("signal '" << n << "'");
    CHECK(!n.empty());
    CHECK(std::all_of(n.begin(), n.end(),
                      [](char c) { return (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '_'; }));
    CHECK(names.insert(n).second);
    CHECK(std::string(s.unit).size() > 0);
    CHECK(std::string(s.meaning).size() > 0);
  }
  // The same list whatever the sensor (a trace's columns depend on the filter only).
  CHECK(info.make(info.defaults(), sensor_for(!with_mag))->diagnostic_signals().size() == signals.size());
  est->reset(quat_from_euler(0.1, 0.2, 0.3));
  std::vector<double> values(signals.size(), 0.0);
  std::size_t bad = 0, first_bad = kSamples;
  std::string first_signal;
  const auto samples = adversarial_samples(with_mag ? 21 : 22, with_mag);
  for (std::size_t i = 0; i < samples.size(); ++i) {
    est->update(samples[i]);
    est->read_diagnostics(values);
    for (std::size_t k = 0; k < values.size(); ++k)
      if (!std::isfinite(values[k]) && bad++ == 0) {
        first_bad = i;
        first_signal = signals[k].name;
      }
  }
  INFO("first non-finite diagnostic: " << first_signal << " at sample " << first_bad << " (case " << first_bad % 97
                                       << ")");
  CHECK(bad == 0);
}

TEST_CASE("conformance: tracing changes no estimate", "[conformance]") {
  const Registry& registry = builtin_registry();
  const std::string name = GENERATE_COPY(from_range(registry.names()));
  INFO("filter " << name);
  const auto& info = registry.get(name);
  const Trial trial = smooth_trial();
  const auto plain = run_filter(info, info.defaults(), trial, InitMode::kTruth);
  auto est = info.make(info.defaults(), trial.sensor);
  DiagnosticTrace trace;
  const auto traced = run_estimator(*est, trial, trial.truth.front(), Start::kGiven, trace);
  CHECK(bitwise_equal(plain, traced));
  CHECK(trace.values.size() == trace.signals.size() * trial.size());
}

namespace {

/// The parameter sets of the bounds sweep: the defaults, each parameter at its lower and
/// at its upper bound with the others at their defaults, and all at their lower, all at
/// their upper bounds, each with a label.
std::vector<std::pair<std::string, ParamSet>> bound_parameter_sets(const FilterInfo& info) {
  std::vector<std::pair<std::string, ParamSet>> sets{{"defaults", info.defaults()}};
  ParamSet all_lower = info.defaults(), all_upper = info.defaults();
  for (const ParamSpec& spec : info.schema) {
    for (const auto& [label, value] : {std::pair{"lower", spec.lower}, {"upper", spec.upper}}) {
      ParamSet p = info.defaults();
      p.set(spec.name, value);
      sets.emplace_back(spec.name + " at its " + label + " bound", std::move(p));
    }
    all_lower.set(spec.name, spec.lower);
    all_upper.set(spec.name, spec.upper);
  }
  sets.emplace_back("all at their lower bounds", std::move(all_lower));
  sets.emplace_back("all at their upper bounds", std::move(all_upper));
  return sets;
}

/// `n` samples at `rate_hz` of a smooth tumble (gravity and field consistent with it), the
/// magnetometer fresh at `mag_rate_hz` (none when 0), with extreme samples spliced in: huge
/// and infinite gyro, NaN and infinite components, zero and huge accelerometer and
/// magnetometer.
std::vector<MargSample> extreme_samples(double rate_hz, double mag_rate_hz, std::size_t n) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  const Vec3 gravity_up(0.0, 0.0, kStandardGravity), field(0.0, 19.0, -45.0);
  std::vector<MargSample> out(n);
  Quat q = quat_from_euler(0.3, -0.2, 1.0);
  long last_mag_slot = -1;
  for (std::size_t i = 0; i < n; ++i) {
    MargSample& s = out[i];
    s.t = static_cast<double>(i) / rate_hz;
    s.gyr = Vec3(0.7 * std::sin(0.9 * s.t), 0.5 * std::cos(0.6 * s.t), 0.8);
    s.acc = rotate_earth_to_body(q, gravity_up);
    s.mag = mag_rate_hz > 0.0 ? rotate_earth_to_body(q, field) : Vec3::Zero();
    const long mag_slot = static_cast<long>(std::floor(s.t * mag_rate_hz));
    s.mag_fresh = mag_rate_hz > 0.0 && mag_slot != last_mag_slot;
    if (s.mag_fresh) last_mag_slot = mag_slot;
    q = quat_multiply(q, quat_exp(s.gyr / rate_hz));
    switch (i % 40) {
      case 5: s.gyr = Vec3(1e300, 0.0, 0.0); break;
      case 7: s.gyr = Vec3(1e150, -1e150, 1e150); break;  // huge, but its squared norm finite
      case 9: s.gyr.x() = inf; break;
      case 11: s.gyr.y() = nan; break;
      case 13: s.acc.setZero(); break;
      case 15:
        s.mag.setZero();
        s.mag_fresh = mag_rate_hz > 0.0;
        break;
      case 17: s.acc = Vec3(0.0, 1e300, 0.0); break;
      case 19:
        s.mag = Vec3(1e300, 0.0, 0.0);
        s.mag_fresh = mag_rate_hz > 0.0;
        break;
      case 21: s.acc.z() = nan; break;
      case 23: s.acc.x() = -inf; break;
      case 25:
        s.mag.y() = inf;
        s.mag_fresh = mag_rate_hz > 0.0;
        break;
      case 27:
        s.gyr.setZero();
        s.acc.setZero();
        s.mag.setZero();
        break;
      default: break;
    }
  }
  return out;
}

}  // namespace

TEST_CASE("conformance: finite unit attitude at every parameter bound, sample rate and extreme sample",
          "[conformance][bounds]") {
  // From 1 Hz to 10 kHz; 14.3, 28.6 and 40.8 Hz put the fastest low-pass filters' cut-offs
  // near and above the Nyquist frequency. The magnetometer at the IMU rate, at 6 Hz, at 1 Hz
  // or absent. 120 samples: enough for the filters' start phases at the slow rates and for a
  // diverging recursion to overflow, short enough for CI.
  const double rates_hz[] = {1.0, 10.0, 14.3, 28.6, 40.8, 100.0, 512.0, 10000.0};
  constexpr std::size_t kSteps = 120;
  const Registry& registry = builtin_registry();
  const std::string name = GENERATE_COPY(from_range(registry.names()));
  const FilterInfo& info = registry.get(name);
  std::size_t runs = 0, refused = 0;
  for (const double rate_hz : rates_hz) {
    for (const double mag_rate_wanted : {rate_hz, 6.0, 1.0, 0.0}) {
      const double mag_rate_hz = std::min(mag_rate_wanted, rate_hz);
      SensorDescription sensor = sensor_for(mag_rate_hz > 0.0);
      sensor.imu_rate_hz = rate_hz;
      sensor.mag_rate_hz = mag_rate_hz;
      const auto samples = extreme_samples(rate_hz, mag_rate_hz, kSteps);
      for (const auto& [label, values] : bound_parameter_sets(info)) {
        // A combination the filter's relations refuse is refused with a message (checked
        // elsewhere); every per-parameter bound must be accepted.
        if (info.check_relations && !info.check_relations(values).empty()) {
          ++refused;
          continue;
        }
        auto est = info.make(values, sensor);
        est->reset(quat_from_euler(0.1, 0.2, 0.3));
        std::size_t first_bad = kSteps;
        for (std::size_t i = 0; i < samples.size() && first_bad == kSteps; ++i) {
          est->update(samples[i]);
          const Quat q = est->attitude();
          if (!q.coeffs().allFinite() || std::abs(q.norm() - 1.0) > 1e-6) first_bad = i;
        }
        ++runs;
        if (first_bad != kSteps) {
          FAIL_CHECK(name << ", " << label << ", " << rate_hz << " Hz, magnetometer " << mag_rate_hz
                          << " Hz: bad attitude at sample " << first_bad << " (case " << first_bad % 40 << ")");
        }
      }
    }
  }
  INFO(name << ": " << runs << " runs, " << refused << " combinations refused by the relations check");
  CHECK(runs > 0);
}

TEST_CASE("conformance: one 1e300 rad/s gyro sample leaves every diagnostic finite and the estimate on track",
          "[conformance][hostile]") {
  // A rate whose squared norm overflows is no rate: mekf's transition matrix became NaN and
  // its covariance stayed NaN for good (every later update refused: gyro-only from there),
  // afckf's gradient step size became infinite, vqf's attitude NaN.
  const Registry& registry = builtin_registry();
  const std::string name = GENERATE_COPY(from_range(registry.names()));
  INFO("filter " << name);
  const FilterInfo& info = registry.get(name);
  const Trial clean = smooth_trial();
  Trial spiked = clean;
  spiked.samples[500].gyr = Vec3(1e300, 0.0, 0.0);
  auto est = info.make(info.defaults(), spiked.sensor);
  DiagnosticTrace trace;
  const auto estimates = run_estimator(*est, spiked, spiked.truth.front(), Start::kGiven, trace);
  const auto bad = std::find_if(trace.values.begin(), trace.values.end(), [](double v) { return !std::isfinite(v); });
  if (bad != trace.values.end()) {
    const auto at = static_cast<std::size_t>(bad - trace.values.begin());
    FAIL_CHECK("non-finite " << trace.signals[at % trace.signals.size()].name << " at sample "
                             << at / trace.signals.size());
  }
  // The one skipped sample (5 ms of a 1 rad/s turn held) costs little: the RMSE stays within
  // 0.5 deg of the clean run's (each filter's own accuracy is checked elsewhere).
  const double clean_rmse =
      compute_metrics(clean, run_filter(info, info.defaults(), clean, InitMode::kTruth)).total_rmse_deg;
  CHECK(std::abs(compute_metrics(spiked, estimates).total_rmse_deg - clean_rmse) < 0.5);
}
