// The comparison table of `afckf broad` (experiments/src/common/comparison.hpp) on constructed
// per-trial errors whose answer is known: the statistics themselves are tested against
// independent references in test_statistics.cpp; this checks what the table makes of them.
#include <catch2/catch.hpp>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <limits>
#include <string>
#include <vector>

#include "afckf/core/error.hpp"
#include "afckf/core/io.hpp"
#include "common/comparison.hpp"
#include "paper/paper.hpp"

using namespace afckf;

namespace {

// Six trials, three filters: y is x + 1 on every trial (x always better by exactly 1); z is x
// with ±0.25 alternating (as often better as worse, by the same amount; both exact in binary).
std::vector<std::vector<double>> constructed() {
  std::vector<std::vector<double>> v;
  for (int t = 0; t < 6; ++t) {
    const double x = 1.0 + t;
    v.push_back({x, x + 1.0, x + (t % 2 == 0 ? 0.25 : -0.25)});
  }
  return v;
}

bool contains(const std::string& s, const std::string& part) { return s.find(part) != std::string::npos; }

}  // namespace

TEST_CASE("comparison: known per-trial differences give their medians, signs, p-values and Holm", "[comparison]") {
  const cli::Comparison c = cli::compare_filters("total_rmse_deg", {"x", "y", "z"}, constructed());
  REQUIRE(c.n == 6);
  REQUIRE(c.filters.size() == 3);
  REQUIRE(c.pairs.size() == 3);
  CHECK(c.left_out.empty());
  // The mean of x is 3.5 exactly; its interval holds it and lies within the data's range.
  CHECK(c.filters[0].mean.estimate == 3.5);
  CHECK(c.filters[0].mean.lower >= 1.0);
  CHECK(c.filters[0].mean.lower < 3.5);
  CHECK(c.filters[0].mean.upper > 3.5);
  CHECK(c.filters[0].mean.upper <= 6.0);
  const cli::PairComparison& xy = c.pairs[0];
  CHECK(xy.a == "x");
  CHECK(xy.b == "y");
  // x − y = −1 on every trial: the median and every resample's median are −1.
  CHECK(xy.median_difference.estimate == Approx(-1.0).margin(1e-12));
  CHECK(xy.median_difference.lower == Approx(-1.0).margin(1e-12));
  CHECK(xy.median_difference.upper == Approx(-1.0).margin(1e-12));
  CHECK(xy.wins.wins == 6);
  CHECK(xy.wins.losses == 0);
  // All six differences of one sign: the exact two-sided p is 2/2^6.
  CHECK(xy.test.p_value == 2.0 / 64.0);
  const cli::PairComparison& xz = c.pairs[1];
  CHECK(xz.wins.wins == 3);
  CHECK(xz.wins.losses == 3);
  CHECK(xz.test.p_value == 1.0);  // symmetric differences: no evidence either way
  // Holm over three pairs: 3·(1/32) for the smallest, then max(that, 2·(1/32)), then 1. Each
  // 1/32 alone is below 0.05; after the adjustment neither is, and the table marks none.
  CHECK(c.pairs[0].p_holm == Approx(3.0 / 32.0).epsilon(1e-12));
  CHECK(c.pairs[2].p_holm == Approx(3.0 / 32.0).epsilon(1e-12));
  CHECK(c.pairs[1].p_holm == 1.0);
  const std::string md = cli::comparison_markdown(c);
  INFO(md);
  CHECK(contains(md, "| x | y | -1.00 [-1.00, -1.00] | 6 / 0 / 0 | 0.0312 | 0.0938 |"));
  CHECK_FALSE(contains(md, " * |"));
  // Deterministic: the same inputs give the same bytes.
  CHECK(cli::comparison_csv(c) == cli::comparison_csv(cli::compare_filters("total_rmse_deg", {"x", "y", "z"}, constructed())));
}

TEST_CASE("comparison: a clear difference over enough trials is marked after Holm", "[comparison]") {
  // Twelve trials, a better than b on each: exact p = 2/2^12, Holm over one pair leaves it.
  std::vector<std::vector<double>> v;
  for (int t = 0; t < 12; ++t) v.push_back({1.0 + 0.1 * t, 2.0 + 0.3 * t});
  const cli::Comparison c = cli::compare_filters("total_rmse_deg", {"a", "b"}, v);
  REQUIRE(c.pairs.size() == 1);
  CHECK(c.pairs[0].p_holm == 2.0 / 4096.0);
  CHECK(contains(cli::comparison_markdown(c), " * |"));
  const auto json = cli::comparison_json(c);
  CHECK(json.at("n_trials") == 12);
  CHECK(json.at("pairs").at(0).at("wilcoxon").at("exact") == true);
  CHECK(json.at("pairs").at(0).at("wins") == 12);
}

TEST_CASE("comparison: a filter with a failed run is left out and named, not averaged", "[comparison]") {
  std::vector<std::vector<double>> v = constructed();
  v[2][1] = std::numeric_limits<double>::quiet_NaN();
  const cli::Comparison c = cli::compare_filters("total_rmse_deg", {"x", "y", "z"}, v);
  CHECK(c.left_out == std::vector<std::string>{"y"});
  REQUIRE(c.filters.size() == 2);
  REQUIRE(c.pairs.size() == 1);
  CHECK(c.pairs[0].b == "z");
  CHECK(contains(cli::comparison_markdown(c), "Left out (a failed run, so no mean): y."));
  CHECK_THROWS_AS(cli::compare_filters("m", {"x"}, {}), Error);
  CHECK_THROWS_AS(cli::compare_filters("m", {"x", "y"}, {{1.0}}), Error);
}

TEST_CASE("comparison: paper compares the filters over the seeds per axis, and says so with one seed",
          "[comparison][paper]") {
  namespace fs = std::filesystem;
  const fs::path dir = fs::temp_directory_path() / "afckf_test_paper_comparison";
  fs::remove_all(dir);
  fs::create_directories(dir);
  // Six seeds; a's yaw RMS is below b's on every one: exact p = 2/2^6 for the pair.
  std::vector<cli::paper::Run> runs;
  for (std::uint64_t seed = 1; seed <= 6; ++seed) {
    ErrorMetrics a, b;
    a.euler_rms_deg = {1.0, 1.0, 1.0 + 0.1 * static_cast<double>(seed)};
    b.euler_rms_deg = {1.0, 1.0, 2.0 + 0.3 * static_cast<double>(seed)};
    runs.push_back({seed, {a, b}});
  }
  const auto& spec = cli::paper::scenarios().front();
  const std::string section = cli::paper::write_seed_comparisons(dir.string(), spec, {"a", "b"}, runs, {"paper"});
  INFO(section);
  CHECK(contains(section, "over 6 seeds"));
  CHECK(contains(section, "yaw_rms_deg: every pair on the same 6 seeds"));
  for (const char* axis : {"yaw", "pitch", "roll"})
    for (const char* ext : {".md", ".csv", ".json"})
      CHECK(fs::exists(dir / ("comparison_" + spec.name + "_" + axis + "_rms_deg" + ext)));
  const auto json = nlohmann::json::parse(read_file((dir / ("comparison_" + spec.name + "_yaw_rms_deg.json")).string()));
  CHECK(json.at("schema_version") == 1);
  CHECK(json.at("pairs").at(0).at("wilcoxon").at("p_value").get<double>() == 2.0 / 64.0);
  // Roll and pitch are equal on every seed: all ties, p = 1.
  const auto roll = nlohmann::json::parse(read_file((dir / ("comparison_" + spec.name + "_roll_rms_deg.json")).string()));
  CHECK(roll.at("pairs").at(0).at("ties") == 6);
  CHECK(roll.at("pairs").at(0).at("wilcoxon").at("p_value") == 1.0);
  // One seed: nothing to compare over.
  runs.resize(1);
  CHECK(contains(cli::paper::write_seed_comparisons(dir.string(), spec, {"a", "b"}, runs, {"paper"}), "One seed"));
  fs::remove_all(dir);
}
