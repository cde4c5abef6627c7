#include "common/long_table.hpp"

#include <algorithm>

#include "afckf/core/text.hpp"
#include "common/report.hpp"

namespace afckf::cli {

namespace {

/// One row per metric: the first four cells and the status are the same in each.
void add_rows(std::string& out, const std::string& first_cells, const std::vector<double>& values, bool failed) {
  const auto& fields = metric_fields();
  for (std::size_t k = 0; k < fields.size(); ++k) {
    out += first_cells + "," + fields[k].name + "," + (failed ? std::string() : format_exact(values[k])) + "," +
           fields[k].unit + "," + (failed ? "filter_failed" : "ok") + "\n";
  }
}

}  // namespace

void LongTable::add_run(const std::string& trial, const std::string& filter, const ErrorMetrics& metrics) {
  std::vector<double> values;
  for (const MetricField& f : metric_fields()) values.push_back(f.value(metrics));
  add_rows(text_, csv_field(trial) + "," + csv_field(filter) + ",,1", values, metrics.failed());
}

void LongTable::add_mean(const std::string& group, const std::string& filter,
                         const std::vector<const ErrorMetrics*>& runs) {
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
  add_rows(text_, first_cells, mean, failed || runs.empty());
}

std::string format_eval_long(const std::vector<EvalRow>& rows) {
  LongTable table;
  std::vector<std::string> filters;
  for (const EvalRow& r : rows) {
    table.add_run(r.trial, r.filter, r.metrics);
    if (std::find(filters.begin(), filters.end(), r.filter) == filters.end()) filters.push_back(r.filter);
  }
  // The means of the Markdown table, under the same condition (more than one trial).
  if (rows.size() > filters.size()) {
    for (const std::string& f : filters) {
      std::vector<const ErrorMetrics*> runs;
      for (const EvalRow& r : rows)
        if (r.filter == f) runs.push_back(&r.metrics);
      table.add_mean("all_trials", f, runs);
    }
  }
  return table.text();
}

}  // namespace afckf::cli
