#pragma once
// Pieces shared by the subcommands: option helpers, parameter files, parallel runs.

#include <boost/program_options/options_description.hpp>
#include <boost/program_options/positional_options.hpp>
#include <boost/program_options/variables_map.hpp>
#include <cstddef>
#include <functional>
#include <iosfwd>
#include <map>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "afckf/core/calibration.hpp"
#include "afckf/core/metrics.hpp"
#include "afckf/core/parallel.hpp"
#include "afckf/core/registry.hpp"
#include "afckf/core/runner.hpp"
#include "common/metadata.hpp"

namespace afckf::cli {

/// The --init option's help, the same for every command that takes it.
inline constexpr const char* kInitHelp =
    "initial attitude: 'first' (from the first acc/mag sample: an estimate each filter may revise at once, as "
    "its paper starts) or 'truth' (the true first attitude, given: every filter holds it from the first sample)";

/// Parses a subcommand's arguments into `vm` (store and notify). With --help (which `opts`
/// must declare) prints `opts` to stdout and returns false: the command then exits with 0.
/// Throws UsageError (exit code 2, usage_error.hpp) on unknown, malformed, missing or empty
/// options and on --threads past kMaxThreads. --help ends with the exit codes.
/// `positional`, when given, maps bare arguments to options.
bool parse_options(int argc, char** argv, const boost::program_options::options_description& opts,
                   boost::program_options::variables_map& vm,
                   const boost::program_options::positional_options_description* positional = nullptr);

/// "a,b" "c" → {"a", "b", "c"}; empty items dropped.
std::vector<std::string> split_list(const std::vector<std::string>& items);

/// Filter names from --filter (all registered filters when none is given); checks each
/// exists. A --filter that names none (",") is an error, not every filter. Throws
/// UsageError for a name that is not registered.
std::vector<std::string> resolve_filters(const Registry& registry, const std::vector<std::string>& requested);

/// Parameters per filter: defaults, then `--params NAME=FILE.ini`, then files NAME.ini in
/// `params_dir` (when given and present), then `--set NAME.param=value`. Throws with the file
/// and line on any error of a file (afckf::Error), UsageError for a --params or --set that
/// does not parse or names no filter or parameter, and afckf::Error with validate()'s
/// message when the result is invalid.
std::map<std::string, ParamSet> load_parameters(const Registry& registry, const std::vector<std::string>& filters,
                                                const std::vector<std::string>& params_files,
                                                const std::string& params_dir,
                                                const std::vector<std::string>& assignments);

/// The options of every command that runs filters: which filters, their parameters and the
/// calibration of the trials. Bound to a command's options by add_to().
struct FilterOptions {
  std::vector<std::string> filters;      ///< --filter NAME[,NAME...] (empty: all registered)
  std::vector<std::string> params;       ///< --params NAME=FILE.ini
  std::string params_dir;                ///< --params-dir DIR of NAME.ini files
  std::vector<std::string> sets;         ///< --set FILTER.param=value
  std::vector<std::string> calibration;  ///< --calibration FILE...

  /// Adds --filter, --params, --params-dir, --set and --calibration to `opts`;
  /// `calibration_note` ends the --calibration help with what it applies to in this command,
  /// `set_note` the --set help; `filter_help`, when given, replaces the --filter help (a
  /// command whose --filter means something else than "default: every filter").
  void add_to(boost::program_options::options_description& opts, const std::string& calibration_note,
              const std::string& set_note = "", const std::string& filter_help = "");
  /// The filter names (resolve_filters).
  std::vector<std::string> names(const Registry& registry) const;
  /// Their parameters (load_parameters).
  std::map<std::string, ParamSet> parameters(const Registry& registry, const std::vector<std::string>& names) const;
  /// The --calibration files, ", "-separated (for reports).
  std::string calibration_list() const;
};

/// For `eval --show-params`: every parameter of `info` as the filter runs on `trial` (after
/// the sensor description's inputs), one `  name = value  (origin)` line each.
std::string describe_parameters(const FilterInfo& info, const ParamSet& values, const Trial& trial);

/// For reports: the parameters of `names` that are not at their defaults, with their values
/// and origins, "NAME: defaults but a = 1 (file tuned/NAME.ini:3), b = 2 (command line
/// --set NAME.b=2); ..." (filters at their defaults are not named), or "" when every
/// parameter of every filter is at its default.
std::string describe_parameter_origins(const std::map<std::string, ParamSet>& params,
                                       const std::vector<std::string>& names);

/// `--calibration FILE...`: reads the calibration files `paths` (what `afckf identify`
/// writes, or a simulator truth file), merged in order by afckf::merge_calibration (a
/// constant comes from the last file that has it), and gives every filter in `params` the
/// calibration constants it declares as inputs (FilterInfo::inputs: the AFCKF's ω₁, ω₂ of
/// paper eq. 13) where they are still at their defaults: a parameter file or --set wins.
/// Says what it did on `log`. Returns the merged calibration for the caller to apply with
/// afckf::apply_calibration. Throws naming the file, line and key when a file is bad, and
/// validate()'s message when the parameters it sets are invalid.
Calibration load_calibration_option(const std::vector<std::string>& paths, const Registry& registry,
                                    std::map<std::string, ParamSet>& params, std::ostream& log);

/// load_calibration_option on `given.calibration`, then the calibration applied to every
/// trial. Nothing when no files are given.
void apply_calibration_option(const FilterOptions& given, const Registry& registry, std::vector<Trial>& trials,
                              std::map<std::string, ParamSet>& params, std::ostream& log);
/// The same for trials in several lists (tune's training and test trials): the files are
/// read once and the calibration applied to every trial of every list.
void apply_calibration_option(const FilterOptions& given, const Registry& registry,
                              const std::vector<std::vector<Trial>*>& trial_lists,
                              std::map<std::string, ParamSet>& params, std::ostream& log);

/// `pattern` with every `placeholder` (e.g. "{seed}") replaced by `value`.
std::string expand_placeholder(const std::string& pattern, const std::string& placeholder, const std::string& value);

struct EvalRow {
  std::string trial;
  std::string filter;
  ErrorMetrics metrics;
  /// False for a run of a trial without ground truth (EvalResult::scored): its metrics are
  /// NaN, its status no_truth unless the filter failed.
  bool scored = true;
};

/// The row's status field: metrics_status (ok, filter_failed), or "no_truth" for an
/// unscored run whose filter did not fail.
std::string eval_row_status(const EvalRow& row);

/// The eval tables. A failed run (ErrorMetrics::failed, metrics.hpp) is a marked row, not an
/// error: status filter_failed (as the sweep's results) with its failed_samples, empty CSV
/// cells and JSON nulls for its metrics, failure_text() in Markdown, never a number; a
/// Markdown mean over trials that includes one says "failed (k of n trials)". An unscored
/// run (no ground truth) is the same with status no_truth, "no ground truth" in Markdown,
/// and left out of the means.
std::string format_eval_markdown(const std::vector<EvalRow>& rows);
std::string format_eval_csv(const std::vector<EvalRow>& rows);
/// {"schema_version", "metadata" (metadata.hpp: `meta`), "results":[...]}: per row the
/// trial, the filter and metrics_json's members.
/// With `comparison`, also its JSON (comparison.hpp) under "comparison".
std::string format_eval_json(const std::vector<EvalRow>& rows, const RunMetadata& meta,
                             const nlohmann::ordered_json* comparison = nullptr);

/// One run's metrics as results.json holds them: status ("ok" or "filter_failed"), samples,
/// failed_samples, then each metric of metric_fields() under its CSV name (a value that is not
/// finite, every one of a failed run, is null). Keys in that order.
nlohmann::ordered_json metrics_json(const ErrorMetrics& m);

/// `value` as compact JSON text with a final newline, what every results file holds.
std::string json_text(const nlohmann::ordered_json& value);

/// The metric of metric_fields() called `name` (a name the program itself gives: a missing
/// one is a bug, std::logic_error).
const MetricField& metric_field(const std::string& name);

/// A number with `digits` decimals (fixed), for tables.
std::string fixed(double v, int digits);
/// fixed(v, digits), or "failed" for NaN: a table cell whose number a failed run (or a mean
/// over one) took away (metrics.hpp).
std::string table_number(double v, int digits);

}  // namespace afckf::cli
