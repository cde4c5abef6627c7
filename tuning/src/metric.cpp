#include "afckf/tuning/metric.hpp"

#include <limits>
#include <sstream>

#include "afckf/core/error.hpp"
#include "afckf/core/text.hpp"

namespace afckf::tuning {

Metric parse_metric(const std::string& text) {
  if (text == "paper") return Metric::kPaper;
  if (text == "broad-total") return Metric::kBroadTotal;
  if (text == "broad-heading-inclination") return Metric::kBroadHeadingInclination;
  if (text == "inclination") return Metric::kInclination;
  throw Error("unknown metric '" + text + "'; valid: paper, broad-total, broad-heading-inclination, inclination");
}

std::string metric_name(Metric metric) {
  switch (metric) {
    case Metric::kPaper: return "paper";
    case Metric::kBroadTotal: return "broad-total";
    case Metric::kBroadHeadingInclination: return "broad-heading-inclination";
    case Metric::kInclination: return "inclination";
  }
  return "?";
}

std::vector<std::string> metric_components(Metric metric) {
  switch (metric) {
    case Metric::kPaper: return {"roll RMS", "pitch RMS", "yaw RMS"};
    case Metric::kBroadTotal: return {"total RMSE"};
    case Metric::kBroadHeadingInclination: return {"heading RMSE", "inclination RMSE"};
    case Metric::kInclination: return {"inclination RMSE"};
  }
  return {};
}

std::vector<double> default_weights(Metric metric) {
  return std::vector<double>(metric_components(metric).size(), 1.0);
}

std::vector<double> parse_weights(const std::string& text) {
  std::vector<double> out;
  std::stringstream ss(text);
  for (std::string part; std::getline(ss, part, ',');) {
    const auto v = parse_real(part);
    if (!v) throw Error("--weights '" + text + "': '" + part + "' is not a finite number");
    out.push_back(*v);
  }
  if (out.empty()) throw Error("--weights: no weights given");
  return out;
}

MetricSelection metric_selection(Metric metric) {
  MetricSelection s;
  s.euler_variance = false;  // no metric weighs the variance
  s.euler_rms = metric == Metric::kPaper;
  s.broad = metric != Metric::kPaper;
  return s;
}

double trial_error(const ErrorMetrics& m, Metric metric, const std::vector<double>& w) {
  switch (metric) {
    case Metric::kPaper:
      return w.at(0) * m.euler_rms_deg.roll + w.at(1) * m.euler_rms_deg.pitch + w.at(2) * m.euler_rms_deg.yaw;
    case Metric::kBroadTotal: return w.at(0) * m.total_rmse_deg;
    case Metric::kBroadHeadingInclination: return w.at(0) * m.heading_rmse_deg + w.at(1) * m.inclination_rmse_deg;
    case Metric::kInclination: return w.at(0) * m.inclination_rmse_deg;
  }
  return std::numeric_limits<double>::quiet_NaN();
}

}  // namespace afckf::tuning
