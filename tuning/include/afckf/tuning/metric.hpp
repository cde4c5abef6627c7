#pragma once
// The tuning metrics: the weighted error of one trial, in degrees,
//
//   e = Σ_c w_c · RMS_c                    (the metric's components)
//
// with the metric one of
//   paper                      w_roll·RMS roll + w_pitch·RMS pitch + w_yaw·RMS yaw (Z-Y-X
//                              Euler errors, paper Tables I–IV), default weights 1,1,1;
//   broad-total                w·total RMSE (BROAD), default 1;
//   broad-heading-inclination  w_h·heading RMSE + w_i·inclination RMSE, default 1,1;
//   inclination                w·inclination RMSE, default 1.

#include <string>
#include <vector>

#include "afckf/core/metrics.hpp"

namespace afckf::tuning {

enum class Metric { kPaper, kBroadTotal, kBroadHeadingInclination, kInclination };

/// "paper" | "broad-total" | "broad-heading-inclination" | "inclination"; throws
/// afckf::Error listing the valid names.
Metric parse_metric(const std::string& text);
std::string metric_name(Metric metric);
/// Names of the metric's weighted components, in weight order (e.g. roll, pitch, yaw).
std::vector<std::string> metric_components(Metric metric);
/// Default weights (all 1), one per component.
std::vector<double> default_weights(Metric metric);
/// "1,1,0.5" → {1, 1, 0.5}; throws afckf::Error on a malformed number.
std::vector<double> parse_weights(const std::string& text);

/// The groups of ErrorMetrics that `metric` reads, so the objective computes no others.
MetricSelection metric_selection(Metric metric);

/// The weighted error of one trial, degrees (see the header comment).
double trial_error(const ErrorMetrics& metrics, Metric metric, const std::vector<double>& weights);

}  // namespace afckf::tuning
