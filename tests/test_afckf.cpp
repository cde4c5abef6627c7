// The assembled AFCKF (filters/afckf.hpp) on real and simulated data: this project's
// defaults (`afckf`) and the paper as printed (`afckf_paper`, presets/afckf_paper.ini). Its
// five parts have their own files (test_afckf_accel_correction, _gradient_step, _ekf,
// _bias, _yaw).
#include <catch2/catch.hpp>
#include <filesystem>

#include "afckf/core/io.hpp"
#include "afckf/io/trial.hpp"
#include "afckf/core/metrics.hpp"
#include "afckf/core/runner.hpp"
#include "afckf/filters/afckf.hpp"
#include "afckf/filters/builtin.hpp"
#include "afckf/sim/simulator.hpp"
#include "broad_regression.hpp"
#include "regression_numbers.hpp"
#include "test_support.hpp"

using namespace afckf;

namespace {

struct MeanRmse {
  double a = 0.0, b = 0.0, c = 0.0;  ///< total/heading/inclination or roll/pitch/yaw, deg
  double worst_total = 0.0;          ///< largest total RMSE of a trial (BROAD), deg
};

/// Mean BROAD RMSE of `filter` (defaults, --init first) over every trial of the shared folder.
MeanRmse broad_means(const std::string& filter) {
  const auto& info = builtin_registry().get(filter);
  MeanRmse m;
  int n = 0;
  for (const auto& e : std::filesystem::directory_iterator(test::shared_data_dir())) {
    if (e.path().extension() != ".hdf5") continue;
    const Trial t = read_trial(e.path().string());
    const ErrorMetrics r = compute_metrics(t, run_filter(info, info.defaults(), t, InitMode::kFirstSample));
    m.a += r.total_rmse_deg;
    m.b += r.heading_rmse_deg;
    m.c += r.inclination_rmse_deg;
    m.worst_total = std::max(m.worst_total, r.total_rmse_deg);
    ++n;
  }
  m.a /= n, m.b /= n, m.c /= n;
  return m;
}

/// The filter's defaults with its noise sigmas held at the schema's values instead of the
/// trial's sensor description (as if a parameter file gave them).
ParamSet defaults_with_own_sigmas(const FilterInfo& info) {
  ParamSet p = info.defaults();
  for (const FilterInput& input : info.inputs)
    if (input.quantity != SensorQuantity::kGyroRange && !from_calibration(input.quantity))
      p.set(input.param, p.get(input.param), {ParamSource::kProgram, "test"});
  return p;
}

/// Mean roll/pitch/yaw RMS of `filter` (defaults, --init truth) over seeds 1..5 of a scenario;
/// with `own_sigmas` the filter's noise sigmas are its schema defaults, not the sensor's.
MeanRmse sim_means(const std::string& filter, const std::string& scenario, bool own_sigmas = false) {
  const auto& info = builtin_registry().get(filter);
  const ParamSet values = own_sigmas ? defaults_with_own_sigmas(info) : info.defaults();
  MeanRmse m;
  for (std::uint64_t seed = 1; seed <= 5; ++seed) {
    const Trial t = sim::simulate(scenario, seed).trial;
    const ErrorMetrics r = compute_metrics(t, run_filter(info, values, t, InitMode::kTruth));
    m.a += r.euler_rms_deg.roll / 5.0;
    m.b += r.euler_rms_deg.pitch / 5.0;
    m.c += r.euler_rms_deg.yaw / 5.0;
  }
  return m;
}

}  // namespace

TEST_CASE("afckf: BROAD regression with default parameters", "[afckf][broad]") {
  // Measured with the defaults of docs/afckf.md when they were set (2026-12-22: the gate on
  // the 3 s low-pass and the start-up): a slow rotation, a fast rotation (the tilt-only
  // update), a fast translation (the low-passed accelerometer), a stationary magnet under
  // vigorous motion (the gate on the low-pass: 5.87 / 4.37 / 3.92 with the raw gate) and a
  // magnet attached 2 cm from the sensor.
  test::check_broad_regression("afckf", {{"02_undisturbed_slow_rotation_B", 1.40, 1.35, 0.37},
                                         {"07_undisturbed_fast_rotation_B", 2.60, 2.34, 1.13},
                                         {"15_undisturbed_fast_translation_A", 2.64, 2.56, 0.64},
                                         {"30_disturbed_stationary_magnet_C", 2.94, 2.14, 2.01},
                                         {"33_disturbed_attached_magnet_2cm", 6.81, 6.74, 0.99}});
}

TEST_CASE("afckf: the defaults meet their targets on all BROAD trials and the simulated flights",
          "[afckf][broad][sim]") {
  // The bounds the defaults were developed against (docs/afckf.md): BROAD mean total RMSE
  // <= 4.5 deg with no trial above 10 deg and mean inclination <= 2.5 deg; seeds 1-5 from the
  // true attitude: damaged rotor roll, pitch <= 0.45 and yaw <= 2 deg, healthy roll, pitch
  // <= 1 and yaw <= 6 deg.
  if (test::require_broad_data()) {
    const MeanRmse b = broad_means("afckf");
    INFO("BROAD mean " << b.a << " / " << b.b << " / " << b.c << ", worst " << b.worst_total);
    CHECK(b.a <= 4.5);
    CHECK(b.worst_total <= 10.0);
    CHECK(b.c <= 2.5);
  }
  const MeanRmse d = sim_means("afckf", "damaged-rotor");
  INFO("damaged rotor " << d.a << " / " << d.b << " / " << d.c);
  CHECK(d.a <= 0.45);
  CHECK(d.b <= 0.45);
  CHECK(d.c <= 2.0);
  const MeanRmse h = sim_means("afckf", "healthy");
  INFO("healthy " << h.a << " / " << h.b << " / " << h.c);
  CHECK(h.a <= 1.0);
  CHECK(h.b <= 1.0);
  CHECK(h.c <= 6.0);
}

TEST_CASE("afckf_paper: the paper preset reproduces the paper-faithful numbers", "[afckf][broad][sim]") {
  // Pinned when the extensions were introduced (2026-12): the filter before them with
  // mu_min = gate_hold_s = 0 gave, on seeds 1-5 from the true attitude, the simulated
  // numbers of tests/data/regression_numbers.json, "afckf_paper_sim" (with the preset's own
  // noise sigmas; the source and the band, the figures' rounding, are there), and on the 22
  // BROAD trials 10.30 / 8.85 / 5.05 mean total / heading / inclination. The preset gives the
  // same except where our reading changed for every configuration: on BROAD the yaw-rate
  // membership of eq. 48 now saturates at the trial's gyro range (2000 deg/s) instead of the
  // Bebop's 1000 deg/s: 10.09 / 8.60 / 5.05. The registered filter takes the simulated
  // sensor's sigmas from the trial (checked below, docs/estimator-contract.md).
  const nlohmann::json& pinned = test::regression_numbers().at("afckf_paper_sim");
  const double band = pinned.at("tolerance_deg").get<double>();
  auto check_pinned = [&](const MeanRmse& m, const char* scenario) {
    INFO(scenario << ": " << m.a << " / " << m.b << " / " << m.c);
    const nlohmann::json& r = pinned.at(scenario);
    CHECK(std::abs(m.a - r.at(0).get<double>()) <= band);
    CHECK(std::abs(m.b - r.at(1).get<double>()) <= band);
    CHECK(std::abs(m.c - r.at(2).get<double>()) <= band);
  };
  const MeanRmse d = sim_means("afckf_paper", "damaged-rotor", true);
  check_pinned(d, "damaged-rotor");
  const MeanRmse h = sim_means("afckf_paper", "healthy", true);
  check_pinned(h, "healthy");
  // With the simulated sensor's sigmas (the registered filter, as `afckf paper` runs it) the
  // numbers are not pinned: they move with every change of the simulator. What has a reason
  // is checked instead. First, the filter reads the trial's sigmas: if it ignored them the
  // two runs would be bitwise the same; with them the roll moves by several times 0.01 deg
  // (measured 2026-12-22: 0.258 vs 0.32 damaged rotor, 1.227 vs 1.26 healthy).
  const MeanRmse ds = sim_means("afckf_paper", "damaged-rotor");
  const MeanRmse hs = sim_means("afckf_paper", "healthy");
  INFO("sensor sigmas: damaged rotor " << ds.a << " / " << ds.b << " / " << ds.c << ", healthy " << hs.a << " / "
                                       << hs.b << " / " << hs.c);
  CHECK(std::abs(ds.a - d.a) > 0.01);
  CHECK(std::abs(hs.a - h.a) > 0.01);
  // The paper's claims for the damaged rotor (its Section IV, Table I): roll and pitch RMS
  // below 1.7 deg, and the only filter that tracks the yaw (Madgwick 143.5 deg, AFCKF 9.9:
  // a ratio of 0.07). On the simulated flight the mainstream filter (madgwick) and the
  // gyro-only integration lose the yaw (measured 38.8 and 52.4 deg): the AFCKF's yaw must
  // be under a tenth of either. (Not "the only filter": mahony keeps the simulated yaw,
  // 1.57 deg, but loses roll and pitch, 9.7 and 5.7.) Its roll and pitch must also beat the gyro-only
  // integration's drift (0.68 deg) by more than the 5 seeds' spread, so at most 0.6 of it
  // (measured 0.38): a gravity correction that does nothing fails this.
  const MeanRmse dg = sim_means("gyro", "damaged-rotor");
  const MeanRmse dm = sim_means("madgwick", "damaged-rotor");
  INFO("damaged rotor: gyro " << dg.a << " / " << dg.b << " / " << dg.c << ", madgwick " << dm.a << " / " << dm.b
                              << " / " << dm.c);
  CHECK(ds.a < 1.7);
  CHECK(ds.b < 1.7);
  CHECK(ds.a < 0.6 * dg.a);
  CHECK(ds.b < 0.6 * dg.b);
  CHECK(ds.c < 0.1 * dm.c);
  CHECK(ds.c < 0.1 * dg.c);
  // Without the damaged rotor the paper finds "roughly similar performances ... that do not
  // point to the dominance of any individual filter" (Table III: AFCKF / Madgwick 1.50,
  // 1.21, 1.38 on roll, pitch, yaw). Similar both ways: each axis within a factor 1.5 of
  // madgwick's on the healthy flight (measured 0.79, 0.74, 1.04), so a filter broken on
  // ordinary flights fails, and so does one that suddenly dominates (a sign the simulation
  // or the metric changed, not the filter).
  const MeanRmse hm = sim_means("madgwick", "healthy");
  INFO("healthy: madgwick " << hm.a << " / " << hm.b << " / " << hm.c);
  for (const auto& [ours, theirs] : {std::pair{hs.a, hm.a}, {hs.b, hm.b}, {hs.c, hm.c}}) {
    CHECK(ours < 1.5 * theirs);
    CHECK(ours > theirs / 1.5);
  }
  if (!test::require_broad_data()) return;
  const MeanRmse b = broad_means("afckf_paper");
  CHECK(b.a == Approx(10.09).margin(0.005));
  CHECK(b.b == Approx(8.60).margin(0.005));
  CHECK(b.c == Approx(5.05).margin(0.005));
}

TEST_CASE("afckf_paper: the registered filter is presets/afckf_paper.ini over the afckf defaults", "[afckf]") {
  const auto& ours = builtin_registry().get("afckf");
  const auto& paper = builtin_registry().get("afckf_paper");
  const std::string file = (std::filesystem::path(AFCKF_SOURCE_DIR) / "presets" / "afckf_paper.ini").string();
  ParamSet from_file = ours.defaults();
  from_file.apply_ini_file(file);
  CHECK(from_file.values() == paper.defaults().values());
  // It lists every parameter, so that a change of the afckf defaults cannot change it.
  const std::string text = read_file(file);
  for (const ParamSpec& spec : ours.schema) {
    INFO(spec.name);
    CHECK(text.find("\n" + spec.name + " = ") != std::string::npos);
  }
  // Every extension is off in it, and on (or at its documented value) in the defaults.
  const AfckfParams p = afckf_paper_params(), d{};
  CHECK(p.mu_min == 0.0);
  CHECK(p.gate_hold_s == 0.0);
  CHECK(p.acc_lowpass_tau_s == 0.0);
  CHECK(p.tilt_only_update == 0.0);
  CHECK(p.bias_windup_limit == 0.0);
  CHECK(p.heading_bias_gain == 0.0);
  CHECK(p.rest_bias_tau_s == 0.0);
  CHECK(p.kappa_reference_rate_hz == 0.0);
  CHECK(p.alignment_s == 0.0);
  CHECK(d.acc_lowpass_tau_s > 0.0);
  CHECK(d.alignment_s > 0.0);
  CHECK(d.tilt_only_update == 1.0);
  // The paper's own constants are mostly shared; alpha_mag (5) and omega_d (0.002) are ours
  // (docs/afckf.md).
  CHECK(p.beta == d.beta);
  CHECK(p.kappa_4 == d.kappa_4);
  CHECK(p.omega_d == 0.05);
  CHECK(d.omega_d == 0.002);
  CHECK(p.alpha_mag == 3.0);
}

TEST_CASE("afckf: the norm_error diagnostic is |a_cor| - 1 of the sample just filtered", "[afckf]") {
  // A closed-form case: at rest with ω₁ = ω₂ = 0, â_cor = a/|g|, so a specific force of
  // 1.05 g reads ξ = 0.05 (eq. 36). (A change of the gate once dropped the line that keeps
  // â_cor for the diagnostics, and the trace read 0 on every sample.)
  SensorDescription sensor;
  sensor.imu_rate_hz = 100.0;
  Afckf filter(AfckfParams{}, sensor);
  filter.reset(Quat::Identity());
  const auto signals = filter.diagnostic_signals();
  std::size_t index = signals.size();
  for (std::size_t i = 0; i < signals.size(); ++i)
    if (std::string(signals[i].name) == "norm_error") index = i;
  REQUIRE(index < signals.size());
  std::vector<double> values(signals.size());
  for (int k = 0; k < 3; ++k) {
    MargSample s;
    s.t = 0.01 * k;
    s.acc = Vec3(0.0, 0.0, 1.05 * sensor.gravity_m_s2);
    filter.update(s);
  }
  filter.read_diagnostics(values);
  CHECK(values[index] == Approx(0.05).epsilon(1e-9));
}
