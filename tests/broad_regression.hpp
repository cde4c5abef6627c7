#pragma once
// The BROAD regression every filter's test file runs: its default parameters on a few real
// trials, against the RMSE measured when the case was written, two-sided: a change of the
// filter's equations or defaults moves these errors (either way), and a regression test
// that let an unexplained improvement pass would not notice a filter that started reading
// something it should not.
#include <catch2/catch.hpp>
#include <cmath>
#include <initializer_list>
#include <string>
#include <vector>

#include "afckf/core/io.hpp"
#include "afckf/io/trial.hpp"
#include "afckf/core/metrics.hpp"
#include "afckf/core/runner.hpp"
#include "afckf/filters/builtin.hpp"
#include "regression_numbers.hpp"
#include "test_support.hpp"

namespace afckf::test {

/// One trial and the RMSE (deg) the filter's defaults gave on it when the case was written.
struct BroadRegressionCase {
  std::string stem;
  double total_deg;
  double heading_deg;
  double inclination_deg;
};

/// Runs registered filter `filter` with its defaults (`--init first`) on each trial and
/// checks that each error is within `margin_deg` of its measured value, on both sides.
/// Without the BROAD data it is skipped (or fails) as require_broad_data says.
inline void check_broad_regression(const std::string& filter, const std::vector<BroadRegressionCase>& cases,
                                   double margin_deg) {
  for (const BroadRegressionCase& c : cases)
    if (!require_broad_data({c.stem.c_str()})) return;
  const auto& info = builtin_registry().get(filter);
  for (const BroadRegressionCase& c : cases) {
    INFO(filter << " on " << c.stem << " (recorded " << c.total_deg << " / " << c.heading_deg << " / "
                << c.inclination_deg << " deg, band +-" << margin_deg << ")");
    const Trial t = read_trial(broad_trial(c.stem));
    const ErrorMetrics m = compute_metrics(t, run_filter(info, info.defaults(), t, InitMode::kFirstSample));
    INFO("now " << m.total_rmse_deg << " / " << m.heading_rmse_deg << " / " << m.inclination_rmse_deg);
    CHECK(std::abs(m.total_rmse_deg - c.total_deg) <= margin_deg);
    CHECK(std::abs(m.heading_rmse_deg - c.heading_deg) <= margin_deg);
    CHECK(std::abs(m.inclination_rmse_deg - c.inclination_deg) <= margin_deg);
  }
}

/// The same with the cases given in the test (values to 2 decimals): within `margin_deg`
/// (default 0.3 deg) either way.
inline void check_broad_regression(const std::string& filter, std::initializer_list<BroadRegressionCase> cases,
                                   double margin_deg = 0.3) {
  check_broad_regression(filter, std::vector<BroadRegressionCase>(cases), margin_deg);
}

/// The same with the cases and the tolerance of `filter` in tests/data/regression_numbers.json
/// ("broad_regression": measured to 4 decimals, with the command that measured them and why
/// the tolerance is what it is).
inline void check_broad_regression(const std::string& filter) {
  const nlohmann::json& block = regression_numbers().at("broad_regression");
  REQUIRE(block.at("filters").contains(filter));
  std::vector<BroadRegressionCase> cases;
  for (const auto& [stem, rmse] : block.at("filters").at(filter).items())
    cases.push_back({stem, rmse.at(0).get<double>(), rmse.at(1).get<double>(), rmse.at(2).get<double>()});
  REQUIRE(!cases.empty());
  check_broad_regression(filter, cases, block.at("tolerance_deg").get<double>());
}

}  // namespace afckf::test
