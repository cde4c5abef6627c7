#pragma once
// Pieces shared by the subcommands: option helpers, parameter files, parallel runs.

#include <cstddef>
#include <functional>
#include <iosfwd>
#include <map>
#include <string>
#include <vector>

#include "afckf/core/calibration.hpp"
#include "afckf/core/metrics.hpp"
#include "afckf/core/registry.hpp"
#include "afckf/core/runner.hpp"

namespace afckf::cli {

/// "a,b" "c" → {"a", "b", "c"}; empty items dropped.
std::vector<std::string> split_list(const std::vector<std::string>& items);

/// Filter names from --filter (all registered filters when empty); checks each exists.
std::vector<std::string> resolve_filters(const Registry& registry, const std::vector<std::string>& requested);

/// Parameters per filter: defaults, then `--params NAME=FILE.ini`, then files NAME.ini in
/// `params_dir` (when given and present), then `--set NAME.param=value`. Throws with the file
/// and line on any error, and with validate()'s message when the result is invalid.
std::map<std::string, ParamSet> load_parameters(const Registry& registry,
                                                const std::vector<std::string>& filters,
                                                const std::vector<std::string>& params_files,
                                                const std::string& params_dir,
                                                const std::vector<std::string>& assignments);

/// `--calibration FILE...` (issue 7): corrects every trial with the calibration files (what
/// `afckf identify` writes, or a simulator truth file), merged in order by
/// afckf::merge_calibration (a constant comes from the last file that has it), through
/// afckf::apply_calibration, and hands their ω₁, ω₂ (paper eq. 13) to every filter in `params`
/// that has parameters omega_1_m/omega_2_m (or omega1_m/omega2_m), unless --set or a
/// parameter file (--params, --params-dir) gave them explicitly. Says what it did on `log`.
/// No paths: does nothing.
/// Throws naming the file, line and key when the file is bad, and validate()'s message when
/// the parameters it sets are invalid.
void apply_calibration_option(const std::vector<std::string>& paths, const Registry& registry, std::vector<Trial>& trials,
                              std::map<std::string, ParamSet>& params, const std::vector<std::string>& params_files,
                              const std::string& params_dir, const std::vector<std::string>& assignments,
                              std::ostream& log);

/// The first half of apply_calibration_option: reads and merges `paths` and hands the
/// result's ω₁, ω₂ to the filters in `params` (same rules), without touching any trial.
/// Returns the merged calibration, for the caller to apply with afckf::apply_calibration.
Calibration load_calibration_option(const std::vector<std::string>& paths, const Registry& registry,
                                    std::map<std::string, ParamSet>& params, const std::vector<std::string>& params_files,
                                    const std::string& params_dir, const std::vector<std::string>& assignments,
                                    std::ostream& log);

/// `pattern` with every `placeholder` (e.g. "{seed}") replaced by `value`.
std::string expand_placeholder(const std::string& pattern, const std::string& placeholder, const std::string& value);

/// Runs body(i) for i in [0, n) on `threads` workers (0: hardware concurrency). Results
/// must be written to slot i only, so output does not depend on the thread count. The
/// first exception is rethrown after all workers stop.
void parallel_for(std::size_t n, unsigned threads, const std::function<void(std::size_t)>& body);

/// Number of worker threads to use for `requested` (0 → all cores).
unsigned thread_count(unsigned requested);

struct EvalRow {
  std::string trial;
  std::string filter;
  ErrorMetrics metrics;
};

std::string format_eval_markdown(const std::vector<EvalRow>& rows);
std::string format_eval_csv(const std::vector<EvalRow>& rows);
std::string format_eval_json(const std::vector<EvalRow>& rows);

/// A number with `digits` decimals (fixed), for tables.
std::string fixed(double v, int digits);

}  // namespace afckf::cli
