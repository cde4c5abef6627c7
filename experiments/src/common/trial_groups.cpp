#include "common/trial_groups.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <map>
#include <ostream>
#include <sstream>

#include <nlohmann/json.hpp>

#include "afckf/core/error.hpp"
#include "afckf/core/text.hpp"
#include "afckf/tuning/objective.hpp"
#include "broad/broad.hpp"

namespace fs = std::filesystem;

namespace afckf::cli {

namespace {

bool contains(const std::vector<std::string>& v, const std::string& x) {
  return std::find(v.begin(), v.end(), x) != v.end();
}

/// The disturbed classes and the word of BROAD's file names that marks each.
const std::vector<std::pair<std::string, std::string>>& disturbance_words() {
  static const std::vector<std::pair<std::string, std::string>> words = {{"tapping", "tapping"},
                                                                         {"vibration", "vibration"},
                                                                         {"stationary_magnet", "stationary_magnet"},
                                                                         {"attached_magnet", "attached_magnet"},
                                                                         {"office_environment", "office"},
                                                                         {"mixed", "mixed"}};
  return words;
}

/// Speed and motion → class: the combined trials form one class whatever their speed.
std::string undisturbed_class(const std::string& speed, const std::string& motion) {
  if (motion == "combined") return "combined";
  if (speed.empty() || motion.empty()) return {};
  return speed + "_" + motion;
}

/// The groups trials.json lists for each present trial of one folder (none when the folder
/// has no trials.json).
std::map<std::string, std::vector<std::string>> json_groups(const fs::path& dir, const std::vector<std::string>& names,
                                                            std::ostream& log) {
  std::map<std::string, std::vector<std::string>> of;
  const fs::path json_path = dir / "trials.json";
  std::error_code ec;
  if (!fs::is_regular_file(json_path, ec)) return of;
  for (const broad::Group& g : broad::read_groups(json_path, names, log))
    for (const auto& t : g.trials) of[t].push_back(g.name);
  return of;
}

}  // namespace

const std::vector<std::string>& broad_motion_classes() {
  static const std::vector<std::string> classes = {
      "slow_rotation", "fast_rotation",     "slow_translation", "fast_translation",   "combined", "tapping",
      "vibration",     "stationary_magnet", "attached_magnet",  "office_environment", "mixed"};
  return classes;
}

std::string broad_class_from_name(const std::string& name) {
  // NN_undisturbed_SPEED_MOTION[_with_breaks][_X] or NN_disturbed_WHAT[_X].
  std::size_t digits = 0;
  while (digits < name.size() && name[digits] >= '0' && name[digits] <= '9') ++digits;
  if (digits == 0 || digits >= name.size() || name[digits] != '_') return {};
  const std::string rest = name.substr(digits + 1);
  const std::string undisturbed = "undisturbed_", disturbed = "disturbed_";
  if (rest.rfind(undisturbed, 0) == 0) {
    std::stringstream words(rest.substr(undisturbed.size()));
    std::string speed, motion;
    std::getline(words, speed, '_');
    std::getline(words, motion, '_');
    if (speed != "slow" && speed != "fast") return {};
    if (motion != "rotation" && motion != "translation" && motion != "combined") return {};
    return undisturbed_class(speed, motion);
  }
  if (rest.rfind(disturbed, 0) == 0) {
    const std::string what = rest.substr(disturbed.size());
    for (const auto& [cls, word] : disturbance_words())
      if (what.find(word) != std::string::npos) return cls;
  }
  return {};
}

std::string broad_class_from_groups(const std::vector<std::string>& groups) {
  std::string speed, motion;
  for (const char* s : {"slow", "fast"})
    if (contains(groups, s)) speed = s;
  for (const char* m : {"rotation", "translation", "combined"})
    if (contains(groups, m)) motion = m;
  if (const std::string c = undisturbed_class(speed, motion); !c.empty()) return c;
  for (const auto& [cls, word] : disturbance_words())
    if (contains(groups, cls)) return cls;
  return {};
}

std::vector<std::string> trial_groups(const std::vector<const Trial*>& trials, std::ostream& log) {
  // The trials read from each folder, for one trials.json read per folder.
  std::map<fs::path, std::vector<std::string>> by_dir;
  for (const Trial* p : trials) {
    const Trial& t = *p;
    if (!t.source.empty() && t.source.rfind("sim:", 0) != 0) by_dir[fs::path(t.source).parent_path()].push_back(t.name);
  }
  std::map<fs::path, std::map<std::string, std::vector<std::string>>> listed;
  for (const auto& [dir, names] : by_dir) listed[dir] = json_groups(dir, names, log);

  std::vector<std::string> out;
  for (const Trial* p : trials) {
    const Trial& t = *p;
    std::string group;
    for (const auto& [key, value] : t.metadata)
      if (key == "group") group = value;
    if (group.empty() && t.source.rfind("sim:", 0) == 0) {
      group = t.source.substr(4);
      group = group.substr(0, group.find(':'));
    }
    if (group.empty() && !t.source.empty()) {
      const auto& of = listed[fs::path(t.source).parent_path()];
      if (const auto g = of.find(t.name); g != of.end()) group = broad_class_from_groups(g->second);
    }
    if (group.empty()) group = broad_class_from_name(t.name);
    if (group.empty()) group = t.name;
    const std::string where = t.source.empty() ? t.name : t.source;
    if (trim(group).empty()) throw InputError(where + ": empty group name");
    if (group.find_first_of(",\"\r\n") != std::string::npos)
      throw InputError(where + ": group name '" + excerpt(group) + "' holds a comma, quote or line break");
    out.push_back(group);
  }
  return out;
}

GroupView group_view(const std::string& caption, const std::vector<std::string>& columns,
                     const std::vector<std::string>& trial_names, const std::vector<std::string>& groups,
                     const std::vector<std::vector<double>>& values) {
  if (trial_names.empty()) throw Error("group_view: no trials");
  if (groups.size() != trial_names.size() || values.size() != trial_names.size())
    throw Error("group_view: trials, groups and values differ in number");
  for (const auto& row : values)
    if (row.size() != columns.size()) throw Error("group_view: a row has not one value per column");
  std::vector<std::string> names;  // in the order of their first trial
  std::vector<std::size_t> group_of;
  for (const auto& g : groups) {
    if (!contains(names, g)) names.push_back(g);
    group_of.push_back(static_cast<std::size_t>(std::find(names.begin(), names.end(), g) - names.begin()));
  }
  const std::size_t n_cols = columns.size();
  std::vector<tuning::GroupMeans> by_column;  // one summary per column
  for (std::size_t c = 0; c < n_cols; ++c) {
    std::vector<double> column;
    for (const auto& row : values) column.push_back(row[c]);
    by_column.push_back(tuning::group_means(column, group_of, names.size()));
  }

  GroupView view;
  view.table.caption = caption;
  view.table.columns = {"group (trials)"};
  view.table.columns.insert(view.table.columns.end(), columns.begin(), columns.end());
  std::vector<double> over_groups(n_cols), worst(n_cols), over_trials(n_cols);
  view.worst_group.assign(n_cols, {});
  for (std::size_t c = 0; c < n_cols; ++c) {
    over_groups[c] = by_column[c].over_groups;
    over_trials[c] = by_column[c].over_values;
    worst[c] = by_column[c].of_group[by_column[c].worst];
    view.worst_group[c] = names[by_column[c].worst];
  }
  nlohmann::json doc;
  doc["columns"] = columns;
  doc["groups"] = nlohmann::json::array();
  for (std::size_t g = 0; g < names.size(); ++g) {
    std::vector<double> mean(n_cols);
    std::vector<std::string> members;
    for (std::size_t t = 0; t < trial_names.size(); ++t)
      if (group_of[t] == g) members.push_back(trial_names[t]);
    nlohmann::json entry{{"name", names[g]}, {"trials", members}, {"mean", nlohmann::json::object()}};
    for (std::size_t c = 0; c < n_cols; ++c) {
      mean[c] = by_column[c].of_group[g];
      entry["mean"][columns[c]] = std::isnan(mean[c]) ? nlohmann::json() : nlohmann::json(mean[c]);
    }
    doc["groups"].push_back(entry);
    view.table.rows.emplace_back(names[g] + " (" + std::to_string(members.size()) + ")", mean);
    view.table.keys.emplace_back(names[g], members.size());
  }
  // For a reader the counts are in the labels; the CSV has them in n_trials (report.hpp).
  view.table.rows.emplace_back("mean over " + std::to_string(names.size()) + " groups", over_groups);
  view.table.keys.emplace_back("mean_over_groups", trial_names.size());
  view.table.rows.emplace_back("worst group", worst);
  view.table.keys.emplace_back("worst_group", std::nullopt);
  view.table.rows.emplace_back("mean over " + std::to_string(trial_names.size()) + " trials", over_trials);
  view.table.keys.emplace_back("mean_over_trials", trial_names.size());

  auto number = [](double v) { return std::isnan(v) ? nlohmann::json() : nlohmann::json(v); };
  for (std::size_t c = 0; c < n_cols; ++c) {
    doc["mean_over_groups"][columns[c]] = number(over_groups[c]);
    doc["mean_over_trials"][columns[c]] = number(over_trials[c]);
    doc["worst_group"][columns[c]] = {{"name", view.worst_group[c]}, {"mean", number(worst[c])}};
  }
  view.json = std::move(doc);

  std::ostringstream md;
  md << number_table_markdown(view.table, 2) << "\nWorst group: ";
  for (std::size_t c = 0; c < n_cols; ++c) md << (c ? ", " : "") << columns[c] << " " << view.worst_group[c];
  md << ". Mean over groups: each group weighs the same, however many trials it holds.\n";
  view.markdown = md.str();
  return view;
}

}  // namespace afckf::cli
