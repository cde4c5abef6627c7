#pragma once
// Running an estimator over a trial, with the initialisation every filter shares.

#include <string>
#include <vector>

#include "afckf/core/registry.hpp"
#include "afckf/core/types.hpp"

namespace afckf {

enum class InitMode {
  kFirstSample,  ///< from the first accelerometer/magnetometer sample (no truth used)
  kTruth,        ///< the true attitude of the first sample (the paper's set-up)
};
InitMode parse_init_mode(const std::string& text);  ///< "first" | "truth"

/// Attitude from one accelerometer (and magnetometer, when usable) sample: z_body·up from
/// gravity, heading from the horizontal field (TRIAD, gravity exact). Without a usable
/// magnetometer the heading is 0. Returns identity for unusable accelerometer input.
Quat attitude_from_acc_mag(const Vec3& acc, const Vec3& mag, bool use_mag);

Quat initial_attitude(const Trial& trial, InitMode mode);

/// Runs a fresh estimator from `info` with `params` over the trial; returns one attitude
/// per sample (after its update).
std::vector<Quat> run_filter(const FilterInfo& info, const ParamSet& params, const Trial& trial,
                             InitMode mode);
/// Resets `estimator` to the initial attitude of `mode` and runs it over the trial; one
/// attitude per sample.
std::vector<Quat> run_estimator(Estimator& estimator, const Trial& trial, InitMode mode);
/// The same from an explicit start attitude `q0`.
std::vector<Quat> run_estimator(Estimator& estimator, const Trial& trial, const Quat& q0);

}  // namespace afckf
