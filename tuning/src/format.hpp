#pragma once
// Number formatting shared by the tuner's reports and progress line (private to tuning/).

#include <string>
#include <vector>

namespace afckf::tuning::detail {

/// `v` with `digits` decimals (printf %.*f).
std::string fixed(double v, int digits);
/// 100·fraction with two decimals and " %"; "n/a" when not finite (a failed start point).
std::string percent(double fraction);
/// fixed(v, digits), or "failed" when `valid` is false (v is the penalty, not an error).
std::string objective_text(double v, bool valid, int digits);
/// "[lo, hi]" in format_exact form.
std::string range_text(double lo, double hi);
/// The values in format_exact form, comma-separated.
std::string join_numbers(const std::vector<double>& values);

}  // namespace afckf::tuning::detail
