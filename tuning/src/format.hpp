#pragma once
// Number formatting shared by the tuner's reports and progress line (private to tuning/).

#include <string>
#include <vector>

namespace afckf::tuning::detail {

/// `v` with `digits` decimals (printf %.*f).
std::string fixed(double v, int digits);
/// 100·fraction with two decimals and " %".
std::string percent(double fraction);
/// "[lo, hi]" in format_exact form.
std::string range_text(double lo, double hi);
/// The values in format_exact form, comma-separated.
std::string join_numbers(const std::vector<double>& values);

}  // namespace afckf::tuning::detail
