#pragma once
// The BROAD regression every filter's test file runs: its default parameters on a few real
// trials, against the RMSE measured when the case was written.
#include <catch2/catch.hpp>
#include <initializer_list>
#include <string>

#include "afckf/core/io.hpp"
#include "afckf/io/trial.hpp"
#include "afckf/core/metrics.hpp"
#include "afckf/core/runner.hpp"
#include "afckf/filters/builtin.hpp"
#include "test_support.hpp"

namespace afckf::test {

/// One trial and the RMSE (deg) the filter's defaults gave on it when the case was written.
struct BroadRegressionCase {
  const char* stem;
  double total_deg;
  double heading_deg;
  double inclination_deg;
};

/// Runs registered filter `filter` with its defaults (`--init first`) on each trial and
/// checks that no error exceeds its measured value by more than `margin_deg`, and that the
/// total is not implausibly small (a filter that read the reference would be). Without the
/// BROAD data it is skipped (or fails) as require_broad_data says.
inline void check_broad_regression(const std::string& filter, std::initializer_list<BroadRegressionCase> cases,
                                   double margin_deg = 0.3) {
  for (const BroadRegressionCase& c : cases)
    if (!require_broad_data({c.stem})) return;
  const auto& info = builtin_registry().get(filter);
  for (const BroadRegressionCase& c : cases) {
    INFO(filter << " on " << c.stem);
    const Trial t = read_trial(broad_trial(c.stem));
    const ErrorMetrics m = compute_metrics(t, run_filter(info, info.defaults(), t, InitMode::kFirstSample));
    CHECK(m.total_rmse_deg < c.total_deg + margin_deg);
    CHECK(m.heading_rmse_deg < c.heading_deg + margin_deg);
    CHECK(m.inclination_rmse_deg < c.inclination_deg + margin_deg);
    CHECK(m.total_rmse_deg > 0.1);
  }
}

}  // namespace afckf::test
