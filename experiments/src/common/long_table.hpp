#pragma once
// The long-format CSV of metrics, for programs (pandas, R, a spreadsheet's pivot table): one
// row per trial, filter and metric. `afckf eval --format long` prints it, `afckf broad`
// writes it as results_long.csv.
//
//   trial,filter,group,n_trials,metric,value,unit,status
//
// A run's rows: its trial and filter, group empty, n_trials 1, one row per metric of
// afckf::metric_fields() in that order (metric its name, unit its unit), value its exact
// decimal (format_exact; empty unless the run is scored and ok), status eval_row_status's:
// "ok", "filter_failed", or "no_truth" for a run of a trial without ground truth.
// A mean's rows: trial empty, group the set of trials it averages (eval: "all_trials";
// broad: each group of trials.json), n_trials how many, value the mean over them (empty,
// status filter_failed, when one of them failed: a mean over a failed run is no number).
#include <string>
#include <vector>

#include "afckf/core/metrics.hpp"
#include "common/cli_common.hpp"

namespace afckf::cli {

/// The long table, built row by row; text() is the CSV with its header.
class LongTable {
 public:
  /// The rows of one run.
  void add_run(const EvalRow& row);
  /// The rows of `filter`'s mean over `group`: `runs` (at least one) are its runs on the
  /// group's trials, summed in that order and divided by their number (as the Markdown
  /// tables' means are).
  void add_mean(const std::string& group, const std::string& filter, const std::vector<const ErrorMetrics*>& runs);
  const std::string& text() const { return text_; }

 private:
  std::string text_ = "trial,filter,group,n_trials,metric,value,unit,status\n";
};

/// `afckf eval --format long`: every run in row order, then, when there is more than one
/// trial, each filter's mean over all trials with ground truth (group "all_trials"; none
/// for a filter without such a trial), as the Markdown table's means.
std::string format_eval_long(const std::vector<EvalRow>& rows);

}  // namespace afckf::cli
