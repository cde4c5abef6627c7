#pragma once
// Running an estimator over a trial, with the initialisation every filter shares.

#include <string>
#include <vector>

#include "afckf/core/estimator.hpp"
#include "afckf/core/registry.hpp"
#include "afckf/core/types.hpp"

namespace afckf {

enum class InitMode {
  kFirstSample,  ///< from the first accelerometer/magnetometer sample (no truth used)
  kTruth,        ///< the true attitude of the first sample (the paper's set-up)
};
InitMode parse_init_mode(const std::string& text);  ///< "first" | "truth"
/// How a filter starts from the attitude of `mode`: the truth is given (Start::kGiven), the
/// first sample's attitude is an estimate (Start::kEstimated).
inline Start start_of(InitMode mode) { return mode == InitMode::kTruth ? Start::kGiven : Start::kEstimated; }

/// Attitude from one accelerometer (and magnetometer, when usable) sample: z_body·up from
/// gravity, heading from the horizontal field (TRIAD, gravity exact). Without a usable
/// magnetometer the heading is 0. Returns identity for unusable accelerometer input.
Quat attitude_from_acc_mag(const Vec3& acc, const Vec3& mag, bool use_mag);

Quat initial_attitude(const Trial& trial, InitMode mode);

/// Runs a fresh estimator from `info` with `params` over the trial; returns one attitude
/// per sample (after its update).
std::vector<Quat> run_filter(const FilterInfo& info, const ParamSet& params, const Trial& trial, InitMode mode);
/// Resets `estimator` to the initial attitude of `mode` (started as start_of(mode)) and runs
/// it over the trial; one attitude per sample.
std::vector<Quat> run_estimator(Estimator& estimator, const Trial& trial, InitMode mode);
/// The same from an explicit start attitude `q0`, given unless `start` says otherwise.
std::vector<Quat> run_estimator(Estimator& estimator, const Trial& trial, const Quat& q0,
                                Start start = Start::kGiven);

/// The same recording as a 6D (IMU-only) trial, as the readers produce one: no fresh
/// magnetometer sample anywhere, magnetometer readings zero, and a sensor description
/// without magnetometer (has_mag false, no rate, noise or field). The name gains "_nomag".
Trial without_magnetometer(const Trial& trial);

/// The diagnostic signals an estimator published over a trial (Estimator::read_diagnostics
/// after each update): `values` is row-major, one row of `signals.size()` values per sample.
struct DiagnosticTrace {
  std::vector<DiagnosticSignal> signals;
  std::vector<double> values;

  std::size_t rows() const { return signals.empty() ? 0 : values.size() / signals.size(); }
  double at(std::size_t row, std::size_t signal) const { return values[row * signals.size() + signal]; }
  /// Index of the signal called `name`; throws afckf::Error listing the names.
  std::size_t index(const std::string& name) const;
};

/// run_estimator from `q0` (started as `start`) that also records the estimator's diagnostics
/// into `trace` (cleared first). The estimates are the same as without a trace.
std::vector<Quat> run_estimator(Estimator& estimator, const Trial& trial, const Quat& q0, Start start,
                                DiagnosticTrace& trace);

}  // namespace afckf
