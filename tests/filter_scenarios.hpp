#pragma once
// The generic scenario suite (tests/test_filter_scenarios.cpp), callable over any filter or
// registry: the builtin filters run it from test_filter_scenarios.cpp, and a filter that is
// not in the builtin registry (tests/test_adding_an_estimator.cpp) runs the same checks.
//
// Every function records its results with Catch2's CHECK/WARN, so it is called from inside
// a TEST_CASE. A filter with a row in the threshold table is held to that row; one without a
// row is held to the generic default row (limits any working MARG attitude filter meets on
// these synthetic scenarios) and each check WARNs that a row should be added. Whatever the
// row, every estimate of every scenario must be finite and of unit norm.

#include <string>

#include "afckf/core/registry.hpp"

namespace afckf::test {

/// Whether `filter` has its own row in the threshold table (else the default row applies).
bool has_threshold_row(const std::string& filter);

// One function per scenario (each documented in test_filter_scenarios.cpp).
void check_wrong_start(const FilterInfo& info);
void check_gyro_bias(const FilterInfo& info);
void check_turn(const FilterInfo& info);
void check_magnetic_disturbance(const FilterInfo& info);
void check_no_magnetometer_tilt(const FilterInfo& info);
/// Held (not fresh) magnetometer values change nothing.
void check_held_magnetometer_ignored(const FilterInfo& info);
/// A fresh but non-finite magnetometer reading counts as no reading.
void check_unusable_magnetometer_ignored(const FilterInfo& info);
/// use_magnetometer = false on a MARG trial is the 6D filter, and true corrects the
/// heading. Returns false (and checks nothing) for a filter without that switch.
bool check_magnetometer_switch(const FilterInfo& info);

/// Every scenario above over one filter.
void run_filter_scenarios(const FilterInfo& info);
/// Every scenario above over every filter of `registry`.
void run_filter_scenarios(const Registry& registry);

/// Prints the value of every threshold column for `info` (what a new row records as
/// `measured`), one line on stdout.
void print_scenario_values(const FilterInfo& info);

}  // namespace afckf::test
