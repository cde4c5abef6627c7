#pragma once
// Statistics for comparing filters over a set of trials (docs/statistics.md): a bootstrap
// interval of a mean, a paired bootstrap interval of a median difference, the Wilcoxon
// signed-rank test, Holm's adjustment of a family of p-values, and win/loss counts.
//
// Everything here is deterministic and portable: the bootstrap draws its resamples from its
// own std::mt19937_64 (whose output sequence the C++ standard fixes) through a rejection
// draw on the raw 64-bit output, not through std::uniform_int_distribution (whose algorithm
// differs between standard libraries), so the same inputs and seed give bitwise the same
// interval with any compiler and library. Standard library only (core needs Eigen alone).
//
// Bad input (no values, sizes that differ, a NaN or infinity, a level outside (0, 1)) throws
// afckf::Error naming the function, the argument and the offending index.

#include <cstddef>
#include <cstdint>
#include <vector>

namespace afckf {

/// The bootstrap's default seed: fixed, so that a documented interval can be reproduced.
inline constexpr std::uint64_t kStatisticsSeed = 20261222;

/// A percentile bootstrap interval.
struct BootstrapInterval {
  /// The statistic on the sample itself: the mean (bootstrap_mean_ci) or the median of the
  /// paired differences (paired_bootstrap_median_ci).
  double estimate = 0.0;
  double lower = 0.0;  ///< type-7 quantile (1 − level)/2 of the bootstrap statistics
  double upper = 0.0;  ///< type-7 quantile (1 + level)/2 of the bootstrap statistics
  std::size_t n = 0;   ///< values (or pairs) in the sample
  std::size_t resamples = 0;
  double level = 0.0;  ///< nominal coverage, e.g. 0.95
};

/// Percentile bootstrap interval of the mean (Efron & Tibshirani 1993, "An Introduction to
/// the Bootstrap", ch. 13). `resamples` samples of size n are drawn from x with replacement
/// (index i uniform on [0, n), see docs/statistics.md for the draw); each one's mean is
/// computed, the means are sorted, and lower/upper are their type-7 quantiles (Hyndman &
/// Fan 1996: h = (B − 1)·p, linear interpolation between the order statistics floor(h) and
/// floor(h) + 1, 0-based) at p = (1 − level)/2 and (1 + level)/2.
/// n = 1: every resample is the value, so the interval collapses to [x0, x0].
/// Throws afckf::Error when x is empty, a value is not finite, level is not in (0, 1) or
/// resamples is 0.
BootstrapInterval bootstrap_mean_ci(const std::vector<double>& x, double level = 0.95, std::size_t resamples = 10000,
                                    std::uint64_t seed = kStatisticsSeed);

/// Median of the paired differences d_i = a_i − b_i (the mean of the two middle values when
/// n is even) and its percentile bootstrap interval, the pairs resampled together (the same
/// draw and quantile rule as bootstrap_mean_ci, the median in place of the mean). With a
/// and b the errors of two filters on the same trials, a negative median says a's error is
/// lower on the typical trial. Throws afckf::Error when the sizes differ, a difference
/// overflows (a_i − b_i not finite) or as bootstrap_mean_ci does.
BootstrapInterval paired_bootstrap_median_ci(const std::vector<double>& a, const std::vector<double>& b,
                                             double level = 0.95, std::size_t resamples = 10000,
                                             std::uint64_t seed = kStatisticsSeed);

/// Largest number of nonzero differences for which wilcoxon_signed_rank enumerates the exact
/// null distribution (above it, the normal approximation). R's wilcox.test uses the same
/// limit; 2^50 sign patterns still count exactly in 64 bits and in a double.
inline constexpr std::size_t kWilcoxonExactMaxN = 50;

struct WilcoxonResult {
  std::size_t n = 0;     ///< nonzero differences (the ones ranked)
  double w_plus = 0.0;   ///< sum of the ranks of the positive differences a_i − b_i > 0
  double w_minus = 0.0;  ///< sum of the ranks of the negative ones; w_plus + w_minus = n(n+1)/2
  double p_value = 1.0;  ///< two-sided
  bool exact = true;     ///< p from the exact null distribution (else the normal approximation)
};

/// Two-sided Wilcoxon signed-rank test (Wilcoxon 1945) of the paired differences
/// d_i = a_i − b_i: H0 says each d_i is symmetric about 0.
/// - Zero differences (a_i == b_i exactly) are dropped before ranking (Wilcoxon's own
///   convention, zero_method "wilcox" of SciPy, R's wilcox.test); n counts the rest.
/// - |d_i| that are equal (exactly, as computed) share the average of their ranks.
/// - n ≤ kWilcoxonExactMaxN: exact p = min(1, 2·min(P(W+ ≤ w+), P(W+ ≥ w+))) under the null
///   distribution of W+ over the 2^n equally likely sign patterns of the actual (average)
///   ranks, counted by dynamic programming over doubled ranks (integers even with ties).
/// - n > kWilcoxonExactMaxN: normal approximation, mean n(n+1)/4, variance
///   n(n+1)(2n+1)/24 − Σ(t³ − t)/48 over the tie groups of size t, continuity correction
///   |w+ − mean| − 1/2 (not below 0); p = erfc(|z|/√2), at most 1.
/// - Every difference zero: n = 0, p = 1.
/// Throws afckf::Error when the inputs are empty, differ in size, hold a non-finite value or
/// a difference overflows.
WilcoxonResult wilcoxon_signed_rank(const std::vector<double>& a, const std::vector<double>& b);

/// Holm–Bonferroni step-down adjusted p-values (Holm 1979, "A simple sequentially rejective
/// multiple test procedure"): with p sorted ascending, p_(1) ≤ … ≤ p_(m), the adjusted
/// value of p_(i) is max over j ≤ i of min(1, (m − j + 1)·p_(j)) (monotone, at most 1),
/// returned in the input order (equal p-values get equal adjusted values). Rejecting where the
/// adjusted value is ≤ α keeps the family-wise error rate at α. An empty family gives an
/// empty result. Throws afckf::Error when a p-value is not in [0, 1] (NaN included).
std::vector<double> holm_adjust(const std::vector<double>& p);

struct WinsLosses {
  std::size_t wins = 0;    ///< a_i < b_i: a has the lower error on item i
  std::size_t losses = 0;  ///< a_i > b_i
  std::size_t ties = 0;    ///< a_i == b_i exactly
};

/// Per-item win/loss/tie counts of errors a against b (lower error wins). Throws
/// afckf::Error when the inputs are empty, differ in size or hold a non-finite value.
WinsLosses wins_losses(const std::vector<double>& a, const std::vector<double>& b);

}  // namespace afckf
