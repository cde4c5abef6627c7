// Statistics for comparing filters (core/statistics.hpp) against independent references:
// published/hand-counted Wilcoxon values, a brute-force enumeration of sign patterns written
// here, exact rationals computed outside C++ (Python integers), Holm's worked example, and the
// bootstrap's coverage on a known distribution.
#include <catch2/catch.hpp>

#include <cmath>
#include <cstdint>
#include <functional>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include "afckf/core/error.hpp"
#include "afckf/core/statistics.hpp"

using namespace afckf;

namespace {

// The tests' own generators on the raw mt19937_64 output (whose sequence the standard fixes),
// so that the data are the same with any standard library.
double uniform01(std::mt19937_64& rng) { return static_cast<double>(rng() >> 11) * 0x1.0p-53; }

double standard_normal(std::mt19937_64& rng) {  // Box–Muller
  const double u1 = 1.0 - uniform01(rng);       // (0, 1]: log is finite
  const double u2 = uniform01(rng);
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * 3.14159265358979323846 * u2);
}

std::vector<double> normal_sample(std::mt19937_64& rng, std::size_t n) {
  std::vector<double> x(n);
  for (double& v : x) v = standard_normal(rng);
  return x;
}

struct BruteForce {
  std::size_t n = 0;
  double w_plus = 0.0;
  double p = 1.0;
};

// The second method: average ranks by counting (O(n²)), then every one of the 2^n sign
// patterns enumerated and its W+ compared with the observed one.
BruteForce brute_force_wilcoxon(const std::vector<double>& a, const std::vector<double>& b) {
  std::vector<double> d;
  for (std::size_t i = 0; i < a.size(); ++i) {
    if (a[i] - b[i] != 0.0) d.push_back(a[i] - b[i]);
  }
  BruteForce out;
  out.n = d.size();
  if (d.empty()) return out;
  std::vector<double> rank(d.size());
  for (std::size_t i = 0; i < d.size(); ++i) {
    double below = 0.0, equal = 0.0;
    for (const double e : d) {
      if (std::abs(e) < std::abs(d[i])) below += 1.0;
      if (std::abs(e) == std::abs(d[i])) equal += 1.0;
    }
    rank[i] = below + (equal + 1.0) / 2.0;
    if (d[i] > 0.0) out.w_plus += rank[i];
  }
  double at_most = 0.0, at_least = 0.0;
  const std::uint64_t patterns = std::uint64_t{1} << d.size();
  for (std::uint64_t pattern = 0; pattern < patterns; ++pattern) {
    double w = 0.0;
    for (std::size_t i = 0; i < d.size(); ++i) {
      if ((pattern >> i) & 1U) w += rank[i];
    }
    if (w <= out.w_plus) at_most += 1.0;
    if (w >= out.w_plus) at_least += 1.0;
  }
  out.p = std::min(1.0, 2.0 * std::min(at_most, at_least) / static_cast<double>(patterns));
  return out;
}

std::vector<double> zeros(std::size_t n) { return std::vector<double>(n, 0.0); }

// The message of the afckf::Error that `f` throws (another exception escapes and fails the test).
std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const Error& e) {
    return e.what();
  }
  return "(no afckf::Error thrown)";
}

}  // namespace

TEST_CASE("Wilcoxon exact p of all-positive differences is 2/2^n", "[statistics]") {
  // Only the all-positive pattern reaches W+ = n(n+1)/2: one tail is 1/2^n, two-sided 2/2^n.
  const WilcoxonResult five = wilcoxon_signed_rank({1, 2, 3, 4, 5}, zeros(5));
  CHECK(five.n == 5);
  CHECK(five.exact);
  CHECK(five.w_plus == 15.0);
  CHECK(five.w_minus == 0.0);
  CHECK(five.p_value == 0.0625);  // 2/32, exactly representable
  const WilcoxonResult six = wilcoxon_signed_rank({0.5, 1.5, 2.5, 3.5, 4.5, 5.5}, zeros(6));
  CHECK(six.p_value == 0.03125);  // 2/64
  // The sign of a − b does not matter to the two-sided test.
  const WilcoxonResult flipped = wilcoxon_signed_rank(zeros(5), {1, 2, 3, 4, 5});
  CHECK(flipped.w_plus == 0.0);
  CHECK(flipped.w_minus == 15.0);
  CHECK(flipped.p_value == 0.0625);
}

TEST_CASE("Wilcoxon exact p with one negative difference, counted by hand", "[statistics]") {
  // d = {−1, 2, 3, 4, 5}: W+ = 14, W− = 1. Patterns with W+ ≥ 14: none negative, or only
  // rank 1 negative: 2 of 32, two-sided 4/32 = 0.125.
  const WilcoxonResult r = wilcoxon_signed_rank({-1, 2, 3, 4, 5}, zeros(5));
  CHECK(r.w_plus == 14.0);
  CHECK(r.w_minus == 1.0);
  CHECK(r.p_value == 0.125);
  // d = {1, 2, 3, 4, −5}: W+ = 10. Null counts of W+ = 10..15 for n = 5 are 3, 2, 2, 1, 1, 1
  // (the textbook table): P(W+ ≥ 10) = 10/32, P(W+ ≤ 10) = 25/32, p = 20/32.
  CHECK(wilcoxon_signed_rank({1, 2, 3, 4, -5}, zeros(5)).p_value == 0.625);
  // W+ at the null mean caps at 1: d = {1, 2, −3}, W+ = 3 = 3·4/4; the null sums 0, 1, 2, 3,
  // 3, 4, 5, 6 give P(W+ ≤ 3) = P(W+ ≥ 3) = 5/8, and 2·5/8 > 1.
  CHECK(wilcoxon_signed_rank({1, 2, -3}, zeros(3)).p_value == 1.0);
}

TEST_CASE("Wilcoxon: zero differences dropped, ties averaged, all zero gives p = 1", "[statistics]") {
  // d = {0, 0, 2, 2, −1}: the zeros are dropped (n = 3); |d| = 2, 2 share rank 2.5, |−1| has 1.
  const WilcoxonResult r = wilcoxon_signed_rank({1, 5, 4, 7, 2}, {1, 5, 2, 5, 3});
  CHECK(r.n == 3);
  CHECK(r.w_plus == 5.0);
  CHECK(r.w_minus == 1.0);
  // Null over the ranks {1, 2.5, 2.5}: W+ ≥ 5 for {2.5, 2.5} and {1, 2.5, 2.5}: 2 of 8, p = 4/8.
  CHECK(r.p_value == 0.5);
  const WilcoxonResult none = wilcoxon_signed_rank({1, 2, 3}, {1, 2, 3});
  CHECK(none.n == 0);
  CHECK(none.p_value == 1.0);
  CHECK(none.w_plus == 0.0);
  CHECK(none.w_minus == 0.0);
}

TEST_CASE("Wilcoxon exact p equals a brute-force enumeration of sign patterns", "[statistics]") {
  std::mt19937_64 rng(7);
  for (int trial = 0; trial < 60; ++trial) {
    const std::size_t n = 1 + rng() % 12;
    std::vector<double> a(n), b(n);
    const bool with_ties = trial % 2 == 0;
    for (std::size_t i = 0; i < n; ++i) {
      // With ties: small integers, so |d| repeat and some d are 0. Without: continuous values.
      a[i] = with_ties ? static_cast<double>(rng() % 5) : standard_normal(rng);
      b[i] = with_ties ? static_cast<double>(rng() % 5) : standard_normal(rng);
    }
    INFO("trial " << trial << ", n = " << n);
    const BruteForce expected = brute_force_wilcoxon(a, b);
    const WilcoxonResult got = wilcoxon_signed_rank(a, b);
    CHECK(got.n == expected.n);
    CHECK(got.exact);
    CHECK(got.w_plus == Approx(expected.w_plus).margin(1e-12));
    CHECK(got.p_value == Approx(expected.p).margin(1e-12));
  }
}

TEST_CASE("Wilcoxon exact p at n = 50 against exact rationals", "[statistics]") {
  // Rationals from a dynamic program in Python integers (unbounded, so no rounding), run on
  // the same vectors when this test was written: they guard that the counts up to 2^50
  // neither overflow nor round.
  std::vector<double> d(50);
  for (int i = 1; i <= 50; ++i) d[i - 1] = (i <= 8 ? -1.0 : 1.0) * i;  // negatives: ranks 1..8
  const WilcoxonResult far = wilcoxon_signed_rank(d, zeros(50));
  CHECK(far.exact);
  CHECK(far.w_minus == 36.0);
  CHECK(far.p_value == Approx(2489.0 / 281474976710656.0).epsilon(1e-12));  // 2489/2^48
  // With ties: |d_i| = ceil(i/2) (25 pairs of equal |d|), d_i < 0 where i is a multiple of 3.
  for (int i = 1; i <= 50; ++i) d[i - 1] = (i % 3 == 0 ? -1.0 : 1.0) * std::ceil(i / 2.0);
  const WilcoxonResult tied = wilcoxon_signed_rank(d, zeros(50));
  CHECK(tied.exact);
  CHECK(tied.w_plus == 867.0);
  CHECK(tied.p_value == Approx(913699929193.0 / 35184372088832.0).epsilon(1e-12));  // /2^45
}

TEST_CASE("Wilcoxon normal approximation at n = 60: the formula, and near the exact p", "[statistics]") {
  // Above 50 nonzero differences the p-value is the continuity-corrected normal approximation.
  // References computed in Python: the formula by hand (math.erfc), the exact p by the
  // integer dynamic program of the test above. The approximation is not exact; at n = 60 its
  // measured gap to the exact p was 6.6e-4 (no ties) and 5.5e-4 (ties): 1e-3 bounds it with
  // room for neither more.
  std::vector<double> d(60);
  // No ties: d_i = ±i, negative for i ≤ 35: W+ = 1200, mean 915, variance 60·61·121/24.
  for (int i = 1; i <= 60; ++i) d[i - 1] = (i <= 35 ? -1.0 : 1.0) * i;
  const WilcoxonResult plain = wilcoxon_signed_rank(d, zeros(60));
  CHECK_FALSE(plain.exact);
  CHECK(plain.n == 60);
  CHECK(plain.w_plus == 1200.0);
  // z = (1200 − 915 − 0.5)/sqrt(18452.5) = 2.0943760539627...
  CHECK(plain.p_value == Approx(0.03622649417878664).epsilon(1e-12));
  CHECK(plain.p_value == Approx(0.03556317378476646).margin(1e-3));  // exact
  // Ties: |d_i| = ceil(i/3) (20 groups of 3, Σ(t³ − t) = 480), negative where i ≤ 12 or
  // 4 divides i: W+ = 1296.
  for (int i = 1; i <= 60; ++i) d[i - 1] = (i <= 12 || i % 4 == 0 ? -1.0 : 1.0) * std::ceil(i / 3.0);
  const WilcoxonResult tied = wilcoxon_signed_rank(d, zeros(60));
  CHECK_FALSE(tied.exact);
  CHECK(tied.w_plus == 1296.0);
  CHECK(tied.p_value == Approx(0.005081061027685793).epsilon(1e-12));
  CHECK(tied.p_value == Approx(0.0045358418797978185).margin(1e-3));  // exact
  // The boundary: 51 nonzero differences leave the exact branch, 50 stay in it.
  CHECK_FALSE(wilcoxon_signed_rank(std::vector<double>(d.begin(), d.begin() + 51), zeros(51)).exact);
  CHECK(wilcoxon_signed_rank(std::vector<double>(d.begin(), d.begin() + 50), zeros(50)).exact);
}

TEST_CASE("Holm adjustment: worked example, monotone, capped at 1, input order", "[statistics]") {
  // Sorted 0.005, 0.01, 0.03, 0.04 times 4, 3, 2, 1: 0.02, 0.03, 0.06, 0.04 → running max
  // 0.02, 0.03, 0.06, 0.06, back in the input order.
  const std::vector<double> adjusted = holm_adjust({0.01, 0.04, 0.03, 0.005});
  REQUIRE(adjusted.size() == 4);
  CHECK(adjusted[0] == Approx(0.03).margin(1e-15));
  CHECK(adjusted[1] == Approx(0.06).margin(1e-15));
  CHECK(adjusted[2] == Approx(0.06).margin(1e-15));
  CHECK(adjusted[3] == Approx(0.02).margin(1e-15));
  // 0.4·3 > 1: capped; the larger p-values are at least the cap of the smaller.
  const std::vector<double> capped = holm_adjust({0.9, 0.4, 0.5});
  CHECK(capped[0] == 1.0);
  CHECK(capped[1] == 1.0);
  CHECK(capped[2] == 1.0);
  // One hypothesis: unchanged. Equal p-values: equal adjusted values.
  CHECK(holm_adjust({0.037}) == std::vector<double>{0.037});
  const std::vector<double> equal = holm_adjust({0.01, 0.01});
  CHECK(equal[0] == 0.02);
  CHECK(equal[1] == 0.02);
  CHECK(holm_adjust({}).empty());
}

TEST_CASE("Win/loss counts: lower error wins", "[statistics]") {
  const WinsLosses wl = wins_losses({1.0, 2.0, 3.0, 4.0, 5.0}, {2.0, 2.0, 1.0, 5.0, 6.0});
  CHECK(wl.wins == 3);
  CHECK(wl.losses == 1);
  CHECK(wl.ties == 1);
}

TEST_CASE("Bootstrap interval is deterministic in its seed and contains the mean", "[statistics]") {
  std::mt19937_64 rng(11);
  const std::vector<double> x = normal_sample(rng, 22);
  const BootstrapInterval first = bootstrap_mean_ci(x);
  const BootstrapInterval again = bootstrap_mean_ci(x);
  CHECK(first.lower == again.lower);  // bitwise
  CHECK(first.upper == again.upper);
  CHECK(first.estimate == again.estimate);
  CHECK(first.n == 22);
  CHECK(first.resamples == 10000);
  CHECK(first.level == 0.95);
  const BootstrapInterval other = bootstrap_mean_ci(x, 0.95, 10000, kStatisticsSeed + 1);
  CHECK((other.lower != first.lower || other.upper != first.upper));
  CHECK(other.estimate == first.estimate);  // the sample's mean does not depend on the seed
  for (int k = 0; k < 20; ++k) {
    const std::vector<double> y = normal_sample(rng, 5 + k);
    const BootstrapInterval ci = bootstrap_mean_ci(y, 0.9, 2000);
    double sum = 0.0;
    for (const double v : y) sum += v;
    CHECK(ci.estimate == Approx(sum / static_cast<double>(y.size())).margin(1e-15));
    CHECK(ci.lower <= ci.estimate);
    CHECK(ci.estimate <= ci.upper);
    CHECK(ci.lower < ci.upper);
  }
  // A higher level gives a wider interval from the same resamples (same seed).
  const BootstrapInterval wide = bootstrap_mean_ci(x, 0.99);
  CHECK(wide.lower < first.lower);
  CHECK(wide.upper > first.upper);
}

TEST_CASE("Bootstrap intervals equal a second implementation bit for bit", "[statistics]") {
  // References from an independent implementation in Python written for this test: its own
  // MT19937-64 (checked against the standard's 10000th output, 9981545732273789042), the
  // documented rejection draw, the same summation order and the type-7 quantile; Python's
  // floats are IEEE doubles and sqrt is correctly rounded, so equal algorithms give equal
  // bits. This guards the portability the header promises: a draw through a library's
  // distribution, another quantile rule or summation order changes these values.
  const BootstrapInterval small = bootstrap_mean_ci({1, 2, 3, 4, 5, 6, 7, 8, 9, 10});
  CHECK(small.estimate == 5.5);
  CHECK(small.lower == 3.7);
  CHECK(small.upper == 7.3);
  std::vector<double> roots;
  for (int i = 1; i <= 13; ++i) roots.push_back(std::sqrt(static_cast<double>(i)));
  const BootstrapInterval r = bootstrap_mean_ci(roots, 0.9, 5000, 42);
  CHECK(r.estimate == 2.527273528243173);
  CHECK(r.lower == 2.1696230303982715);
  CHECK(r.upper == 2.8728427972779933);
  const BootstrapInterval m =
      paired_bootstrap_median_ci({1, 2, 3, 4, 5, 6, 7, 8, 9, 10}, {0.5, 3, 1, 4, 6, 2, 9, 7, 5, 8});
  CHECK(m.estimate == 0.75);
  CHECK(m.lower == -1.0);
  CHECK(m.upper == 3.0);
}

TEST_CASE("Bootstrap interval width is 2·z·s/sqrt(n)", "[statistics]") {
  // For the mean of normal data the bootstrap distribution is close to normal with standard
  // deviation s/sqrt(n) (s the population-form standard deviation of the sample), so the 95 %
  // width is 2·1.95996·s/sqrt(n). The ratio's spread comes from the 10000 resamples'
  // quantiles (about 1.4 % per end) and the sample's small skewness: ±6 % is over 3 sigma.
  std::mt19937_64 rng(13);
  for (const std::size_t n : {50, 200, 800}) {
    const std::vector<double> x = normal_sample(rng, n);
    double mean = 0.0, m2 = 0.0;
    for (const double v : x) mean += v / static_cast<double>(n);
    for (const double v : x) m2 += (v - mean) * (v - mean) / static_cast<double>(n);
    const BootstrapInterval ci = bootstrap_mean_ci(x);
    const double expected_width = 2.0 * 1.959963984540054 * std::sqrt(m2 / static_cast<double>(n));
    INFO("n = " << n);
    CHECK((ci.upper - ci.lower) / expected_width == Approx(1.0).margin(0.06));
  }
}

TEST_CASE("Bootstrap 95 % interval covers the true mean of N(0, 1) samples of 30", "[statistics]") {
  // 400 samples of size 30. The percentile interval under-covers a little at n = 30: it
  // uses the population-form s and normal-like quantiles where Student's t (2.045 for 29
  // degrees of freedom, against about 1.96·sqrt(29/30)) would be right, which predicts
  // about 0.935. The 400 samples' binomial standard deviation is 0.012: [0.90, 0.98] is
  // about 3 sigma either side and excludes a nominal 0.95 missed by much or a broken draw.
  std::mt19937_64 rng(17);
  int covered = 0;
  const int samples = 400;
  for (int k = 0; k < samples; ++k) {
    const BootstrapInterval ci = bootstrap_mean_ci(normal_sample(rng, 30), 0.95, 2000, kStatisticsSeed + k);
    if (ci.lower <= 0.0 && 0.0 <= ci.upper) ++covered;
  }
  const double coverage = static_cast<double>(covered) / samples;
  INFO("coverage " << coverage);
  CHECK(coverage >= 0.90);
  CHECK(coverage <= 0.98);
}

TEST_CASE("Bootstrap of one value collapses to it", "[statistics]") {
  const BootstrapInterval ci = bootstrap_mean_ci({2.5});
  CHECK(ci.estimate == 2.5);
  CHECK(ci.lower == 2.5);
  CHECK(ci.upper == 2.5);
  CHECK(ci.n == 1);
}

TEST_CASE("Paired median interval on constructed differences", "[statistics]") {
  // b = a + 1 exactly (small integers and halves: the sums are exact), so every difference is
  // −1: the median is −1 and every resample's median is −1.
  const std::vector<double> a = {0.5, 3.0, 7.0, 2.0, 11.5, 4.0};
  std::vector<double> b = a;
  for (double& v : b) v += 1.0;
  const BootstrapInterval ci = paired_bootstrap_median_ci(a, b);
  CHECK(ci.estimate == -1.0);
  CHECK(ci.lower == -1.0);
  CHECK(ci.upper == -1.0);
  CHECK(ci.n == 6);
  // Medians: odd n the middle difference, even n the mean of the two middle ones.
  CHECK(paired_bootstrap_median_ci({3, 1, 2}, {0, 0, 0}).estimate == 2.0);
  const BootstrapInterval even = paired_bootstrap_median_ci({4, 1, 3, 2}, {0, 0, 0, 0});
  CHECK(even.estimate == 2.5);
  // Resample medians lie within the range of the differences, and the interval around 2.5.
  CHECK(even.lower >= 1.0);
  CHECK(even.lower <= 2.5);
  CHECK(even.upper >= 2.5);
  CHECK(even.upper <= 4.0);
}

TEST_CASE("Statistics reject empty, mismatched and non-finite input", "[statistics]") {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  using Catch::Contains;
  CHECK_THAT(error_of([&] { (void)bootstrap_mean_ci({}); }), Contains("x has no values"));
  CHECK_THAT(error_of([&] { (void)bootstrap_mean_ci({1.0, nan}); }), Contains("x[1] is nan"));
  CHECK_THAT(error_of([&] { (void)bootstrap_mean_ci({inf}); }), Contains("x[0] is"));
  CHECK_THAT(error_of([&] { (void)bootstrap_mean_ci({1.0, 2.0}, 1.0); }), Contains("level"));
  CHECK_THAT(error_of([&] { (void)bootstrap_mean_ci({1.0, 2.0}, 0.0); }), Contains("level"));
  CHECK_THAT(error_of([&] { (void)bootstrap_mean_ci({1.0, 2.0}, nan); }), Contains("level"));
  CHECK_THAT(error_of([&] { (void)bootstrap_mean_ci({1.0, 2.0}, 0.95, 0); }), Contains("resamples"));
  CHECK_THAT(error_of([&] {
               (void)paired_bootstrap_median_ci({1.0, 2.0}, {1.0});
             }),
             Contains("a has 2 values and b 1"));
  CHECK_THAT(error_of([&] { (void)paired_bootstrap_median_ci({}, {}); }), Contains("a has no values"));
  CHECK_THAT(error_of([&] { (void)paired_bootstrap_median_ci({1.0}, {nan}); }), Contains("b[0] is nan"));
  CHECK_THAT(error_of([&] { (void)wilcoxon_signed_rank({1.0}, {1.0, 2.0}); }), Contains("wilcoxon_signed_rank"));
  CHECK_THAT(error_of([&] { (void)wilcoxon_signed_rank({}, {}); }), Contains("no values"));
  CHECK_THAT(error_of([&] { (void)wilcoxon_signed_rank({nan, 1.0}, {0.0, 0.0}); }), Contains("a[0] is nan"));
  CHECK_THAT(error_of([&] { (void)paired_bootstrap_median_ci({1e308}, {-1e308}); }), Contains("a[0] - b[0] overflows"));
  CHECK_THAT(error_of([&] {
               (void)wilcoxon_signed_rank({0.0, -1e308}, {1.0, 1e308});
             }),
             Contains("a[1] - b[1] overflows"));
  CHECK_THAT(error_of([&] { (void)holm_adjust({0.01, nan}); }), Contains("p[1] = nan"));
  CHECK_THAT(error_of([&] { (void)holm_adjust({1.5}); }), Contains("p[0] = 1.5"));
  CHECK_THAT(error_of([&] { (void)holm_adjust({-0.1}); }), Contains("[0, 1]"));
  CHECK_THAT(error_of([&] { (void)wins_losses({1.0, 2.0}, {1.0}); }), Contains("wins_losses"));
  CHECK_THAT(error_of([&] { (void)wins_losses({1.0}, {inf}); }), Contains("b[0] is"));
}
