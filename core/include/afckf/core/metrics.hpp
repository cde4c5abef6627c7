#pragma once
// Error metrics (README, "Metrics"), over the samples a trial marks for evaluation.
//
// Paper (Tables I–IV): per-axis Z-Y-X Euler-angle errors e = wrap(est − ref) in degrees;
// RMS = sqrt(mean e²) and variance = mean (e − mean e)² (population variance).
// BROAD: q_err = q_est ⊗ q_ref* (earth frame); total 2·acos|w|, heading 2·atan(|z|/|w|),
// inclination 2·acos(sqrt(w² + z²)); RMSE of each, degrees.

#include <cstddef>
#include <vector>

#include "afckf/core/types.hpp"

namespace afckf {

struct AxisTriple {
  double roll = 0.0, pitch = 0.0, yaw = 0.0;
};

struct ErrorMetrics {
  std::size_t samples = 0;     ///< samples evaluated
  AxisTriple euler_rms_deg;    ///< paper: RMS of Euler-angle errors, deg
  AxisTriple euler_var_deg2;   ///< paper: variance of Euler-angle errors, deg²
  double total_rmse_deg = 0.0;        ///< BROAD
  double heading_rmse_deg = 0.0;      ///< BROAD
  double inclination_rmse_deg = 0.0;  ///< BROAD
};

/// BROAD error angles of one sample, radians.
struct BroadErrors {
  double total = 0.0, heading = 0.0, inclination = 0.0;
};
BroadErrors broad_errors(const Quat& estimate, const Quat& reference);

/// Euler errors of one sample (est − ref, wrapped), radians.
AxisTriple euler_errors(const Quat& estimate, const Quat& reference);

/// Metrics of `estimates` against the trial's truth over its evaluation mask. Throws
/// std::invalid_argument when the trial has no truth or the sizes differ.
ErrorMetrics compute_metrics(const Trial& trial, const std::vector<Quat>& estimates);

}  // namespace afckf
