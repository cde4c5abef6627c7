#include "format.hpp"

#include <cmath>
#include <cstdio>

#include "afckf/core/text.hpp"

namespace afckf::tuning::detail {

std::string fixed(double v, int digits) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", digits, v);
  return buf;
}

std::string percent(double fraction) { return std::isfinite(fraction) ? fixed(100.0 * fraction, 2) + " %" : "n/a"; }

std::string objective_text(double v, bool valid, int digits) { return valid ? fixed(v, digits) : "failed"; }

std::string range_text(double lo, double hi) {
  // Appended piece by piece: "[" + std::string prepends, which GCC 12's -Wrestrict misreads.
  std::string out = "[";
  out += format_exact(lo);
  out += ", ";
  out += format_exact(hi);
  out += "]";
  return out;
}

std::string join_numbers(const std::vector<double>& values) {
  std::vector<std::string> s;
  for (double x : values) s.push_back(format_exact(x));
  return join(s, ",");
}

}  // namespace afckf::tuning::detail
