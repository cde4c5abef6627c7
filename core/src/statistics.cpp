// Statistics for comparing filters (statistics.hpp, docs/statistics.md).
#include "afckf/core/statistics.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <random>
#include <string>
#include <utility>

#include "afckf/core/error.hpp"
#include "afckf/core/text.hpp"

namespace afckf {
namespace {

void require_finite(const char* function, const char* argument, const std::vector<double>& x) {
  for (std::size_t i = 0; i < x.size(); ++i) {
    if (!std::isfinite(x[i])) {
      throw Error(std::string(function) + ": " + argument + "[" + std::to_string(i) + "] is " + format_exact(x[i]) +
                  "; every value must be finite");
    }
  }
}

void require_nonempty(const char* function, const char* argument, const std::vector<double>& x) {
  if (x.empty()) throw Error(std::string(function) + ": " + argument + " has no values");
}

void require_pairs(const char* function, const std::vector<double>& a, const std::vector<double>& b) {
  if (a.size() != b.size()) {
    throw Error(std::string(function) + ": a has " + std::to_string(a.size()) + " values and b " +
                std::to_string(b.size()) + "; paired inputs need the same size");
  }
  require_nonempty(function, "a", a);
  require_finite(function, "a", a);
  require_finite(function, "b", b);
}

// d_i = a_i − b_i, which can overflow for finite inputs near the largest double.
std::vector<double> differences(const char* function, const std::vector<double>& a, const std::vector<double>& b) {
  std::vector<double> d(a.size());
  for (std::size_t i = 0; i < a.size(); ++i) {
    d[i] = a[i] - b[i];
    if (!std::isfinite(d[i])) {
      throw Error(std::string(function) + ": a[" + std::to_string(i) + "] - b[" + std::to_string(i) + "] overflows (" +
                  format_exact(a[i]) + " - " + format_exact(b[i]) + ")");
    }
  }
  return d;
}

void require_bootstrap_options(const char* function, double level, std::size_t resamples) {
  if (!(level > 0.0 && level < 1.0)) {
    throw Error(std::string(function) + ": level = " + format_exact(level) + "; it must be in (0, 1)");
  }
  if (resamples == 0) throw Error(std::string(function) + ": resamples = 0; at least 1 is needed");
}

// Uniform index on [0, n) from the raw 64-bit output: the values below 2^64 mod n are rejected,
// so that the 2^64 − (2^64 mod n) accepted ones, a multiple of n, map n-to-1 evenly by `% n`.
// (0 − n) % n is 2^64 mod n in unsigned arithmetic. Rejection happens with probability < n/2^64.
std::size_t uniform_index(std::mt19937_64& rng, std::uint64_t n) {
  const std::uint64_t threshold = (std::uint64_t{0} - n) % n;
  std::uint64_t r = rng();
  while (r < threshold) r = rng();
  return static_cast<std::size_t>(r % n);
}

// Type-7 quantile (Hyndman & Fan 1996) of sorted values at probability p in [0, 1].
double quantile_type7(const std::vector<double>& sorted, double p) {
  const double h = static_cast<double>(sorted.size() - 1) * p;
  const auto lo = static_cast<std::size_t>(std::floor(h));
  if (lo + 1 >= sorted.size()) return sorted.back();
  return sorted[lo] + (h - static_cast<double>(lo)) * (sorted[lo + 1] - sorted[lo]);
}

double mean_of(const std::vector<double>& x) {
  double sum = 0.0;
  for (const double v : x) sum += v;
  return sum / static_cast<double>(x.size());
}

// Sorts its argument.
double median_of(std::vector<double>& x) {
  std::sort(x.begin(), x.end());
  return quantile_type7(x, 0.5);
}

// The percentile bootstrap of `statistic` (called on a resample it may reorder) over x.
template <typename Statistic>
BootstrapInterval percentile_bootstrap(const std::vector<double>& x, double estimate, double level,
                                       std::size_t resamples, std::uint64_t seed, Statistic statistic) {
  BootstrapInterval result;
  result.estimate = estimate;
  result.n = x.size();
  result.resamples = resamples;
  result.level = level;
  if (x.size() == 1) {  // every resample is x itself
    result.lower = result.upper = x[0];
    return result;
  }
  std::mt19937_64 rng(seed);
  std::vector<double> resample(x.size());
  std::vector<double> statistics(resamples);
  for (std::size_t b = 0; b < resamples; ++b) {
    for (double& v : resample) v = x[uniform_index(rng, x.size())];
    statistics[b] = statistic(resample);
  }
  std::sort(statistics.begin(), statistics.end());
  result.lower = quantile_type7(statistics, (1.0 - level) / 2.0);
  result.upper = quantile_type7(statistics, (1.0 + level) / 2.0);
  return result;
}

}  // namespace

BootstrapInterval bootstrap_mean_ci(const std::vector<double>& x, double level, std::size_t resamples,
                                    std::uint64_t seed) {
  constexpr const char* function = "bootstrap_mean_ci";
  require_nonempty(function, "x", x);
  require_finite(function, "x", x);
  require_bootstrap_options(function, level, resamples);
  return percentile_bootstrap(x, mean_of(x), level, resamples, seed,
                              [](const std::vector<double>& r) { return mean_of(r); });
}

BootstrapInterval paired_bootstrap_median_ci(const std::vector<double>& a, const std::vector<double>& b, double level,
                                             std::size_t resamples, std::uint64_t seed) {
  constexpr const char* function = "paired_bootstrap_median_ci";
  require_pairs(function, a, b);
  require_bootstrap_options(function, level, resamples);
  // Resampling pairs (a_i, b_i) together is resampling their differences.
  const std::vector<double> d = differences(function, a, b);
  std::vector<double> sorted = d;
  const double estimate = median_of(sorted);
  return percentile_bootstrap(d, estimate, level, resamples, seed, [](std::vector<double>& r) { return median_of(r); });
}

WilcoxonResult wilcoxon_signed_rank(const std::vector<double>& a, const std::vector<double>& b) {
  require_pairs("wilcoxon_signed_rank", a, b);
  std::vector<double> d = differences("wilcoxon_signed_rank", a, b);
  std::erase(d, 0.0);  // zero differences dropped (Wilcoxon); a_i != b_i gives a nonzero a_i − b_i
  WilcoxonResult result;
  result.n = d.size();
  if (d.empty()) return result;  // p = 1: nothing to test
  const std::size_t n = d.size();

  // Doubled average ranks of |d|: a tie group at 1-based positions i..j has rank (i + j)/2,
  // doubled i + j, an integer.
  std::vector<std::size_t> order(n);
  std::iota(order.begin(), order.end(), std::size_t{0});
  std::sort(order.begin(), order.end(), [&](std::size_t l, std::size_t r) { return std::abs(d[l]) < std::abs(d[r]); });
  std::vector<std::uint64_t> rank2(n);
  double tie_term = 0.0;  // Σ (t³ − t) over tie groups
  for (std::size_t i = 0; i < n;) {
    std::size_t j = i;
    while (j + 1 < n && std::abs(d[order[j + 1]]) == std::abs(d[order[i]])) ++j;
    for (std::size_t k = i; k <= j; ++k) rank2[order[k]] = (i + 1) + (j + 1);
    const double t = static_cast<double>(j - i + 1);
    tie_term += t * t * t - t;
    i = j + 1;
  }
  std::uint64_t w2_plus = 0, w2_total = 0;
  for (std::size_t i = 0; i < n; ++i) {
    w2_total += rank2[i];
    if (d[i] > 0.0) w2_plus += rank2[i];
  }
  result.w_plus = static_cast<double>(w2_plus) / 2.0;
  result.w_minus = static_cast<double>(w2_total - w2_plus) / 2.0;

  if (n <= kWilcoxonExactMaxN) {
    // count[s]: sign patterns whose positive ranks sum (doubled) to s. At most 2^50 each.
    std::vector<std::uint64_t> count(w2_total + 1, 0);
    count[0] = 1;
    std::uint64_t reach = 0;
    for (const std::uint64_t r : rank2) {
      reach += r;
      for (std::uint64_t s = reach; s >= r; --s) count[s] += count[s - r];
    }
    std::uint64_t at_most = 0, at_least = 0;
    for (std::uint64_t s = 0; s <= w2_total; ++s) {
      if (s <= w2_plus) at_most += count[s];
      if (s >= w2_plus) at_least += count[s];
    }
    // Exact: counts ≤ 2^50 and the power of two are represented without rounding.
    const double patterns = std::ldexp(1.0, static_cast<int>(n));
    const double tail = static_cast<double>(std::min(at_most, at_least)) / patterns;
    result.p_value = std::min(1.0, 2.0 * tail);
    result.exact = true;
    return result;
  }
  const double nn = static_cast<double>(n);
  const double mean = nn * (nn + 1.0) / 4.0;
  const double variance = nn * (nn + 1.0) * (2.0 * nn + 1.0) / 24.0 - tie_term / 48.0;
  const double z = std::max(0.0, std::abs(result.w_plus - mean) - 0.5) / std::sqrt(variance);
  result.p_value = std::min(1.0, std::erfc(z / std::sqrt(2.0)));
  result.exact = false;
  return result;
}

std::vector<double> holm_adjust(const std::vector<double>& p) {
  for (std::size_t i = 0; i < p.size(); ++i) {
    if (!(p[i] >= 0.0 && p[i] <= 1.0)) {
      throw Error("holm_adjust: p[" + std::to_string(i) + "] = " + format_exact(p[i]) +
                  "; a p-value must be in [0, 1]");
    }
  }
  const std::size_t m = p.size();
  std::vector<std::size_t> order(m);
  std::iota(order.begin(), order.end(), std::size_t{0});
  std::stable_sort(order.begin(), order.end(), [&](std::size_t l, std::size_t r) { return p[l] < p[r]; });
  std::vector<double> adjusted(m);
  double running = 0.0;  // the step-down maximum keeps the adjusted values monotone
  for (std::size_t j = 0; j < m; ++j) {
    const double scaled = std::min(1.0, static_cast<double>(m - j) * p[order[j]]);
    running = std::max(running, scaled);
    adjusted[order[j]] = running;
  }
  return adjusted;
}

WinsLosses wins_losses(const std::vector<double>& a, const std::vector<double>& b) {
  require_pairs("wins_losses", a, b);
  WinsLosses result;
  for (std::size_t i = 0; i < a.size(); ++i) {
    if (a[i] < b[i]) {
      ++result.wins;
    } else if (a[i] > b[i]) {
      ++result.losses;
    } else {
      ++result.ties;
    }
  }
  return result;
}

}  // namespace afckf
