#pragma once
// The steps of `afckf broad`, each callable on its own (the tests do): find the trial
// files → read them → run every filter on every trial → per-trial and per-group tables and
// the bar chart → results.json and README.md. cmd_broad() parses the options and calls them.

#include <array>
#include <filesystem>
#include <iosfwd>
#include <map>
#include <string>
#include <vector>

#include "afckf/core/progress.hpp"
#include "common/cli_common.hpp"
#include "common/report.hpp"

namespace afckf::cli::broad {

/// What the command line of `afckf broad` sets.
struct Settings {
  std::string dir;  ///< folder of BROAD .hdf5 trials (and trials.json)
  std::string out = "results/broad";
  std::string init = "first";
  std::vector<std::string> only;  ///< --trials: file stems, NAME[,NAME...]
  FilterOptions filter_options;
  unsigned threads = 0;
  /// The command line as parsed (settings_json of metadata.hpp; cmd_broad fills it): the
  /// "settings" of the JSON files' metadata. Empty when run() is called without one.
  nlohmann::ordered_json command_line = nlohmann::ordered_json::object();

  /// Empty when usable, else what is wrong with the options (error convention; a usage
  /// error, exit code 2).
  std::string validate() const;
};

/// The .hdf5/.h5 files of `dir`, sorted; only the stems in `wanted` when it is not empty.
/// Throws afckf::Error when a wanted stem has no file or nothing is found.
std::vector<std::string> find_trial_files(const std::string& dir, const std::vector<std::string>& wanted);

/// Every file read, in order, on `threads` workers.
std::vector<Trial> read_trials(const std::vector<std::string>& paths, unsigned threads, Progress& progress);

/// Every filter on every trial: row t · filters + f is trial t, filter f.
std::vector<EvalRow> run_filters(const std::vector<Trial>& trials, const Registry& registry,
                                 const std::vector<std::string>& names, const std::map<std::string, ParamSet>& params,
                                 InitMode mode, unsigned threads, Progress& progress);

/// The metrics of run_filters with the names they belong to.
struct Results {
  std::vector<std::string> trials;  ///< trial names, in file order
  std::vector<std::string> filters;
  std::vector<EvalRow> rows;  ///< as run_filters lays them out

  /// BROAD metric `which` (broad_metrics()[which]) of trial t, filter f.
  double metric(std::size_t t, std::size_t f, int which) const;
};
/// The metrics (metric_fields) of the tables, in order: BROAD's total, heading and
/// inclination RMSE. Their names name the files (per_trial_total_rmse_deg.csv, ...).
const std::array<const MetricField*, 3>& broad_metrics();

struct Group {
  std::string name;
  std::vector<std::string> trials;  ///< present trials in this group, in file order
};

/// The groups of trials.json in its order, restricted to the trials in `present`; groups
/// left empty are dropped. A present trial the file does not list is a warning on `log`.
/// Throws afckf::InputError naming the file when it is not JSON of that shape.
std::vector<Group> read_groups(const std::filesystem::path& json_path, const std::vector<std::string>& present,
                               std::ostream& log);
/// read_groups on the text of such a file; `where` names it in messages (the fuzz target).
std::vector<Group> parse_groups(const std::string& text, const std::string& where,
                                const std::vector<std::string>& present, std::ostream& log);

/// Metric `which` per trial, one column per filter, and a last row "mean".
NumberTable per_trial_table(const Results& results, int which);
/// Metric `which` averaged over each group's trials; rows "NAME (N)" (in the CSV: NAME and
/// N in the columns group and n_trials).
NumberTable per_group_table(const Results& results, const std::vector<Group>& groups, int which);
/// The three metrics averaged over all trials, one row per filter (what stdout shows).
NumberTable mean_table(const Results& results);

/// The leave-one-out motion classes (trial_groups.hpp) of the trials: per class the mean of
/// each filter's total, heading and inclination RMSE, the mean over classes, the worst class
/// and the mean over trials. Writes classes_METRIC.md/.csv/.tex and classes.json (with
/// `meta`, metadata.hpp) into `out`; returns the README section.
std::string write_class_tables(const std::string& out, const Results& results, const std::vector<Trial>& trials,
                               const RunMetadata& meta, std::ostream& log);

/// The filters compared on every trial (common/comparison.hpp) in BROAD metric `which`: each
/// filter's mean with its 95 % bootstrap interval and every pair's median difference, Wilcoxon
/// and Holm p, wins and losses. Writes comparison_METRIC.md/.csv/.json (with `meta`) into
/// `out`; returns the README section.
std::string write_comparison(const std::string& out, const Results& results, int which, const RunMetadata& meta);

/// results_long.csv (long_table.hpp): every run, then each group's mean per filter (without
/// groups, the mean over all trials as group "all_trials").
std::string long_table(const Results& results, const std::vector<Group>& groups);

/// Writes BASE.md/.csv/.tex; returns the table's README section.
std::string write_table(const std::filesystem::path& base, const NumberTable& table);

/// The chart of the total error per trial group (group_means_total.csv/.gp/.png/.svg in
/// `out`): per group and filter the mean over the group's trials with its min-max spread,
/// on a log axis; at most six filters, the emphasised ones first (the others are named).
/// Returns its README section. A chart gnuplot cannot render is a warning on `log`.
std::string write_group_chart(const std::string& out, const Results& results, const std::vector<Group>& groups,
                              std::ostream& log);

/// The start of README.md: what was run, how, on which machine, and with which parameters:
/// "default parameters", or each parameter `params` (as the filters ran) holds that is not
/// at its default, with its value and origin (describe_parameter_origins).
std::string index_header(const Settings& settings, const std::vector<std::string>& names,
                         const std::map<std::string, ParamSet>& params, std::size_t trials);

/// Every step in order: writes the tables, the chart, results.json and README.md into
/// settings.out and prints the means. Throws afckf::Error on invalid settings or input.
void run(const Settings& settings);

}  // namespace afckf::cli::broad
