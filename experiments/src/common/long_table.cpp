#include "common/long_table.hpp"

#include <algorithm>
#include <stdexcept>

#include "afckf/core/text.hpp"
#include "common/report.hpp"

namespace afckf::cli {

namespace {

/// One row per metric: the first four cells and the status are the same in each; the values
/// are written only when the status is "ok".
void add_rows(std::string& out, const std::string& first_cells, const std::vector<double>& values,
              const std::string& status) {
  const auto& fields = metric_fields();
  for (std::size_t k = 0; k < fields.size(); ++k) {
    out += first_cells + "," + fields[k].name + "," + (status == "ok" ? format_exact(values[k]) : std::string()) + "," +
           fields[k].unit + "," + status + "\n";
  }
}

}  // namespace

void LongTable::add_run(const EvalRow& row) {
  std::vector<double> values;
  for (const MetricField& f : metric_fields()) values.push_back(f.value(row.metrics));
  add_rows(text_, csv_field(row.trial) + "," + csv_field(row.filter) + ",,1", values, eval_row_status(row));
}

void LongTable::add_mean(const std::string& group, const std::string& filter,
                         const std::vector<const ErrorMetrics*>& runs) {
  if (runs.empty()) throw std::logic_error("LongTable::add_mean: a mean over no run");
  const auto& fields = metric_fields();
  std::vector<double> mean(fields.size(), 0.0);
  bool failed = false;
  for (const ErrorMetrics* m : runs) {
    for (std::size_t k = 0; k < fields.size(); ++k) mean[k] += fields[k].value(*m);
    failed = failed || m->failed();
  }
  for (double& v : mean) v /= static_cast<double>(runs.size());
  std::string first_cells = ",";  // no trial
  first_cells += csv_field(filter) + "," + csv_field(group) + "," + std::to_string(runs.size());
  add_rows(text_, first_cells, mean, failed ? "filter_failed" : "ok");
}

std::string format_eval_long(const std::vector<EvalRow>& rows) {
  LongTable table;
  std::vector<std::string> filters;
  for (const EvalRow& r : rows) {
    table.add_run(r);
    if (std::find(filters.begin(), filters.end(), r.filter) == filters.end()) filters.push_back(r.filter);
  }
  // The means of the Markdown table, under the same condition (more than one trial).
  if (rows.size() > filters.size()) {
    for (const std::string& f : filters) {
      std::vector<const ErrorMetrics*> runs;
      for (const EvalRow& r : rows)
        if (r.filter == f && (r.scored || r.metrics.failed())) runs.push_back(&r.metrics);  // no_truth: no numbers
      if (!runs.empty()) table.add_mean("all_trials", f, runs);
    }
  }
  return table.text();
}

}  // namespace afckf::cli
