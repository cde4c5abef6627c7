#include "common/comparison.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <sstream>

#include "afckf/core/error.hpp"
#include "afckf/core/output.hpp"
#include "afckf/core/text.hpp"
#include "common/cli_common.hpp"
#include "common/report.hpp"

namespace afckf::cli {

Comparison compare_filters(const std::string& metric, const std::vector<std::string>& filters,
                           const std::vector<std::vector<double>>& values) {
  if (values.empty()) throw Error("compare_filters: no trials");
  Comparison c;
  c.metric = metric;
  c.n = values.size();
  std::vector<std::size_t> kept;
  for (std::size_t f = 0; f < filters.size(); ++f) {
    bool finite = true;
    for (const auto& row : values) {
      if (row.size() != filters.size()) throw Error("compare_filters: a row has " + std::to_string(row.size()) +
                                                    " values for " + std::to_string(filters.size()) + " filters");
      finite = finite && std::isfinite(row[f]);
    }
    if (finite) kept.push_back(f);
    else c.left_out.push_back(filters[f]);
  }
  auto column = [&](std::size_t f) {
    std::vector<double> x;
    for (const auto& row : values) x.push_back(row[f]);
    return x;
  };
  for (std::size_t f : kept) c.filters.push_back({filters[f], bootstrap_mean_ci(column(f))});
  std::vector<double> p;
  for (std::size_t i = 0; i < kept.size(); ++i)
    for (std::size_t j = i + 1; j < kept.size(); ++j) {
      const auto a = column(kept[i]), b = column(kept[j]);
      PairComparison pc{filters[kept[i]], filters[kept[j]], paired_bootstrap_median_ci(a, b),
                        wilcoxon_signed_rank(a, b), 1.0, wins_losses(a, b)};
      p.push_back(pc.test.p_value);
      c.pairs.push_back(std::move(pc));
    }
  const std::vector<double> adjusted = holm_adjust(p);
  for (std::size_t k = 0; k < c.pairs.size(); ++k) c.pairs[k].p_holm = adjusted[k];
  return c;
}

std::optional<Comparison> compare_rows(const std::vector<EvalRow>& rows, const MetricField& metric) {
  std::vector<std::string> trials, filters;
  for (const EvalRow& r : rows) {
    if (!r.scored) return std::nullopt;
    if (std::find(trials.begin(), trials.end(), r.trial) == trials.end()) trials.push_back(r.trial);
    if (std::find(filters.begin(), filters.end(), r.filter) == filters.end()) filters.push_back(r.filter);
  }
  if (trials.size() < 2 || filters.size() < 2 || rows.size() != trials.size() * filters.size()) return std::nullopt;
  std::vector<std::vector<double>> values(trials.size(), std::vector<double>(filters.size()));
  for (const EvalRow& r : rows) {
    const auto t = static_cast<std::size_t>(std::find(trials.begin(), trials.end(), r.trial) - trials.begin());
    const auto f = static_cast<std::size_t>(std::find(filters.begin(), filters.end(), r.filter) - filters.begin());
    values[t][f] = metric.value(r.metrics);  // NaN for a failed run: compare_filters leaves it out
  }
  return compare_filters(metric.name, filters, values);
}

namespace {

std::string interval_text(const BootstrapInterval& i, int digits) {
  return fixed(i.estimate, digits) + " [" + fixed(i.lower, digits) + ", " + fixed(i.upper, digits) + "]";
}

std::string p_text(double p) {
  if (p < 1e-4) return "< 0.0001";
  return fixed(p, 4);
}

/// The pairs by Holm-adjusted p, then in their own order (stable): the clearest first.
std::vector<std::size_t> pair_order(const Comparison& c) {
  std::vector<std::size_t> order(c.pairs.size());
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(),
                   [&](std::size_t x, std::size_t y) { return c.pairs[x].p_holm < c.pairs[y].p_holm; });
  return order;
}

}  // namespace

std::string comparison_markdown(const Comparison& c) {
  std::ostringstream md;
  md << "**" << c.metric << ": mean over " << c.n << " " << c.items << " with its 95 % bootstrap interval**\n\n"
     << "| filter | mean [95 % interval] | n |\n|---|---:|---:|\n";
  for (const FilterInterval& f : c.filters)
    md << "| " << f.filter << " | " << interval_text(f.mean, 2) << " | " << f.mean.n << " |\n";
  md << "\n**" << c.metric << ": every pair on the same " << c.n << " " << c.items << "**\n\n"
     << "| a | b | median a − b [95 % interval] | wins / losses / ties of a | Wilcoxon p | Holm p |\n"
     << "|---|---|---:|---:|---:|---:|\n";
  for (std::size_t k : pair_order(c)) {
    const PairComparison& pc = c.pairs[k];
    md << "| " << pc.a << " | " << pc.b << " | " << interval_text(pc.median_difference, 2) << " | " << pc.wins.wins
       << " / " << pc.wins.losses << " / " << pc.wins.ties << " | " << p_text(pc.test.p_value)
       << (pc.test.exact ? "" : " (normal)") << " | " << p_text(pc.p_holm) << (pc.p_holm <= 0.05 ? " *" : "")
       << " |\n";
  }
  md << "\nA negative median difference: a has the lower error on the typical trial. `*`: the "
        "Holm-adjusted p is at most 0.05, a difference in sign these " << c.items << " support with the family-wise "
        "error over all pairs held at 5 %. The intervals describe these " << c.items << "' spread, not a population "
        "of recordings; with n pairs no exact p is below 2/2^n (docs/statistics.md).\n";
  if (!c.left_out.empty())
    md << "Left out (a failed run, so no mean): " << join(c.left_out, ", ") << ".\n";
  return md.str();
}

std::string comparison_csv(const Comparison& c) {
  std::ostringstream csv;
  csv << "metric,a,b,n,median_difference,median_difference_lower,median_difference_upper,wins,losses,ties,"
         "wilcoxon_n,w_plus,w_minus,p_value,p_exact,p_holm\n";
  for (const PairComparison& pc : c.pairs)
    csv << c.metric << "," << csv_field(pc.a) << "," << csv_field(pc.b) << "," << pc.median_difference.n << ","
        << format_exact(pc.median_difference.estimate) << "," << format_exact(pc.median_difference.lower) << ","
        << format_exact(pc.median_difference.upper) << "," << pc.wins.wins << "," << pc.wins.losses << ","
        << pc.wins.ties << "," << pc.test.n << "," << format_exact(pc.test.w_plus) << ","
        << format_exact(pc.test.w_minus) << "," << format_exact(pc.test.p_value) << ","
        << (pc.test.exact ? "true" : "false") << "," << format_exact(pc.p_holm) << "\n";
  return csv.str();
}

nlohmann::ordered_json comparison_json(const Comparison& c) {
  using Json = nlohmann::ordered_json;
  auto interval = [](const BootstrapInterval& i) {
    return Json{{"estimate", i.estimate}, {"lower", i.lower},         {"upper", i.upper},
                {"n", i.n},               {"level", i.level},         {"resamples", i.resamples}};
  };
  Json filters = Json::array(), pairs = Json::array();
  for (const FilterInterval& f : c.filters) filters.push_back(Json{{"filter", f.filter}, {"mean", interval(f.mean)}});
  for (const PairComparison& pc : c.pairs)
    pairs.push_back(Json{{"a", pc.a},
                         {"b", pc.b},
                         {"median_difference", interval(pc.median_difference)},
                         {"wins", pc.wins.wins},
                         {"losses", pc.wins.losses},
                         {"ties", pc.wins.ties},
                         {"wilcoxon", Json{{"n", pc.test.n},
                                           {"w_plus", pc.test.w_plus},
                                           {"w_minus", pc.test.w_minus},
                                           {"p_value", pc.test.p_value},
                                           {"exact", pc.test.exact}}},
                         {"p_holm", pc.p_holm}});
  return Json{{"metric", c.metric}, {"n_trials", c.n},  {"seed", kStatisticsSeed},
              {"filters", filters}, {"pairs", pairs},   {"left_out", c.left_out}};
}

std::string write_comparison_files(const std::string& base, const Comparison& c, const RunMetadata& meta) {
  const std::string md = comparison_markdown(c);
  write_file_atomic(base + ".md", md);
  write_file_atomic(base + ".csv", comparison_csv(c));
  write_file_atomic(base + ".json", json_text(with_metadata(meta, comparison_json(c))));
  return md;
}

}  // namespace afckf::cli
