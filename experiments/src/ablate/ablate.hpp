#pragma once
// The steps of `afckf ablate`, each callable on its own: the variants' parameters → the
// trial groups (BROAD files, simulated flights) → every variant on every trial → the
// table of means and the per-trial CSV. cmd_ablate() parses the options and calls them.

#include <array>
#include <map>
#include <string>
#include <utility>
#include <vector>

#include "afckf/core/progress.hpp"
#include "common/cli_common.hpp"
#include "common/report.hpp"

namespace afckf::cli::ablate {

/// What the command line of `afckf ablate` sets.
struct Settings {
  std::string filter = "afckf";
  std::string broad_dir;  ///< empty: no BROAD column
  std::string out = "results/ablation";
  unsigned seeds = 5;  ///< simulated flights per scenario (0: none)
  unsigned threads = 0;
  double duration = 0.0;  ///< simulated flight length, s (0: the scenario's)
  /// The command line as parsed (settings_json of metadata.hpp; cmd_ablate fills it): the
  /// "settings" of ablation_classes.json's metadata. Empty when run() is called without one.
  nlohmann::ordered_json command_line = nlohmann::ordered_json::object();

  /// Empty when usable, else what is wrong with the options (a usage error, exit code 2).
  std::string validate() const;
};

/// A group of trials evaluated alike, and the three numbers the table shows for it.
struct TrialGroup {
  std::string name;  ///< "broad", "damaged", "healthy"
  std::vector<Trial> trials;
  InitMode init = InitMode::kTruth;
  bool broad_metrics = false;  ///< total/heading/inclination, else roll/pitch/yaw
};

/// The variants: the filter's defaults first, then each listed ablation.
std::vector<Ablation> variants_of(const FilterInfo& info);

/// Every variant's parameters, checked before anything runs (an invalid one is a bug of
/// the filter's ablation list: std::logic_error).
std::vector<ParamSet> variant_parameters(const FilterInfo& info, const std::vector<Ablation>& variants);

/// The BROAD trials of `dir` (--init first, BROAD metrics). Throws afckf::Error when `dir`
/// is not a folder or holds no trials.
TrialGroup broad_group(const std::string& dir, unsigned threads, Progress& progress);

/// Seeds 1..N of the damaged-rotor and healthy flights (--init truth); `omega_of` gets each
/// trial's true ω₁, ω₂ by trial name.
std::vector<TrialGroup> simulated_groups(const Settings& settings, Progress& progress,
                                         std::map<std::string, std::pair<double, double>>& omega_of);

/// One run: a variant on one trial of one group.
struct Job {
  std::size_t variant, group, trial;
};
/// Every (variant, group, trial), variants outermost.
std::vector<Job> jobs_of(std::size_t variants, const std::vector<TrialGroup>& groups);

/// Every job's metrics, in fixed slots (the output does not depend on the thread count).
/// Simulated trials get their true ω₁, ω₂ unless the variant sets them.
std::vector<ErrorMetrics> run_jobs(const FilterInfo& info, const std::vector<Ablation>& variants,
                                   const std::vector<ParamSet>& variant_params, const std::vector<TrialGroup>& groups,
                                   const std::vector<Job>& jobs,
                                   const std::map<std::string, std::pair<double, double>>& omega_of, unsigned threads,
                                   Progress& progress);

/// Means per variant and group (ablation.csv), and one CSV row per run (ablation_trials.csv).
struct Summary {
  NumberTable table;
  std::string trials_csv;
};
Summary summarize(const std::string& filter, const std::vector<Ablation>& variants,
                  const std::vector<TrialGroup>& groups, const std::vector<Job>& jobs,
                  const std::vector<ErrorMetrics>& results);

/// ablation.md: what was run, the table, and what each variant switches.
std::string markdown(const Settings& settings, const std::vector<Ablation>& variants,
                     const std::vector<TrialGroup>& groups, const NumberTable& table);

/// Every step in order: writes ablation.md, ablation.csv and ablation_trials.csv into
/// settings.out and prints ablation.md.
void run(const Settings& settings);

}  // namespace afckf::cli::ablate
