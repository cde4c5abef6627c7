#pragma once
// Filters compared on the same trials, with the uncertainty of the comparison
// (docs/statistics.md): each filter's mean with its 95 % bootstrap interval over the trials,
// and each pair's median per-trial difference with its paired bootstrap interval, the
// two-sided Wilcoxon signed-rank p-value, its Holm adjustment over all pairs, and wins and
// losses. Deterministic: the bootstrap's fixed seed (core/statistics.hpp).

#include <cstddef>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "afckf/core/metrics.hpp"
#include "afckf/core/statistics.hpp"
#include "common/cli_common.hpp"
#include "common/metadata.hpp"

namespace afckf::cli {

struct FilterInterval {
  std::string filter;
  BootstrapInterval mean;  ///< mean over the trials and its 95 % interval
};

struct PairComparison {
  std::string a, b;                      ///< a's error minus b's
  BootstrapInterval median_difference;  ///< median of a − b per trial, 95 % paired interval
  WilcoxonResult test;                   ///< two-sided signed-rank test of a − b
  double p_holm = 1.0;                   ///< test.p_value, Holm-adjusted over every pair
  WinsLosses wins;                       ///< a lower than b (wins), higher (losses), equal
};

struct Comparison {
  std::string metric;  ///< e.g. "total_rmse_deg"
  std::size_t n = 0;   ///< trials (or seeds) every compared filter ran on
  std::string items = "trials";  ///< what the n are, in the tables' captions: "trials" or "seeds"
  std::vector<FilterInterval> filters;
  std::vector<PairComparison> pairs;      ///< every pair (i < j) in filter order
  std::vector<std::string> left_out;      ///< filters with a failed run: no numbers to compare
};

/// The comparison of `filters` over `values[trial][filter]` (one metric). A filter whose value
/// is not finite on some trial (a failed run) is left out and named in left_out, as a mean over
/// a failed run is no mean. Throws afckf::Error when there are no trials or a row's size differs.
Comparison compare_filters(const std::string& metric, const std::vector<std::string>& filters,
                           const std::vector<std::vector<double>>& values);

/// The comparison of eval's rows (trial-major, as evaluate_all lays them out) in `metric`, or
/// nothing when there are fewer than two trials or two filters, or a trial without truth.
std::optional<Comparison> compare_rows(const std::vector<EvalRow>& rows, const MetricField& metric);

/// Two Markdown tables (the intervals; the pairs, sorted by Holm p) with a line on how to read
/// them; CSV of the pairs (one row per pair); JSON of both.
std::string comparison_markdown(const Comparison& c);
std::string comparison_csv(const Comparison& c);
nlohmann::ordered_json comparison_json(const Comparison& c);

/// Writes BASE.md, BASE.csv and BASE.json (the JSON with `meta`, metadata.hpp) of `c`;
/// returns the Markdown.
std::string write_comparison_files(const std::string& base, const Comparison& c, const RunMetadata& meta);

}  // namespace afckf::cli
