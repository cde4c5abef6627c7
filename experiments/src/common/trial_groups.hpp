#pragma once
// The motion group of a trial: the one place that says which trials belong together when
// a parameter choice is scored on a kind of motion it was not chosen on (`afckf tune
// --folds group`, `--aggregate groups`, the per-class tables of `afckf broad` and
// `afckf ablate`).
//
// A trial's group, the first rule that applies:
//  1. a `# group = NAME` header key of a CSV trial (Trial::metadata "group");
//  2. a simulated trial (source "sim:SCENARIO"): its scenario;
//  3. a BROAD trial listed in the trials.json next to its file: its motion class from the
//     groups listed there (broad_class_from_groups);
//  4. its motion class from its name, BROAD's file naming (broad_class_from_name);
//  5. else the trial's own name: each such file is its own group (leave-one-file-out).
// BROAD's leave-one-out classes (broad_motion_classes): the undisturbed trials by speed and
// motion (slow_rotation, fast_rotation, slow_translation, fast_translation; "with_breaks"
// variants join their class; the combined trials, slow and fast, are one class "combined"),
// the disturbed ones by disturbance (tapping, vibration, stationary_magnet,
// attached_magnet, office_environment, mixed).

#include <iosfwd>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "afckf/core/types.hpp"
#include "common/report.hpp"

namespace afckf::cli {

/// BROAD's leave-one-out motion classes, in the benchmark's trial order.
const std::vector<std::string>& broad_motion_classes();

/// The class of a BROAD trial name (file stem, e.g. "05_undisturbed_slow_rotation_with_breaks_B"
/// → "slow_rotation", "27_disturbed_phone_vibration_B" → "vibration"); "" when the name
/// does not follow BROAD's naming.
std::string broad_class_from_name(const std::string& name);

/// The class from the groups trials.json lists for a trial (["all_trials", "undisturbed",
/// "rotation", "slow", "with_breaks"] → "slow_rotation"); "" when they name no class.
std::string broad_class_from_groups(const std::vector<std::string>& groups);

/// The group of every trial, by the rules above (one trials.json read per folder; a
/// trials.json that is no such file is an afckf::InputError naming it). Throws
/// afckf::InputError naming the trial when a group name is empty or holds a comma, quote
/// or line break (it goes into CSV cells unquoted).
std::vector<std::string> trial_groups(const std::vector<const Trial*>& trials, std::ostream& log);

/// The per-group view of per-trial values for a fixed parameter set: `values[t][c]` is
/// trial t's value in column c (a filter, an ablation variant).
struct GroupView {
  /// Rows "GROUP (N)", "mean over G groups", "worst group", "mean over N trials"; keyed
  /// (CSV: group,n_trials,...) GROUP, mean_over_groups, worst_group, mean_over_trials.
  NumberTable table;
  std::vector<std::string> worst_group;  ///< per column: the group with the largest mean
  std::string markdown;                  ///< the table and a line naming each column's worst group
  nlohmann::json json;                   ///< groups with their trials and means, the means, the worst group
};
/// Throws afckf::Error when the sizes differ or there are no trials. Groups in the order of
/// their first trial; every group weighs the same in the mean over groups.
GroupView group_view(const std::string& caption, const std::vector<std::string>& columns,
                     const std::vector<std::string>& trial_names, const std::vector<std::string>& groups,
                     const std::vector<std::vector<double>>& values);

}  // namespace afckf::cli
