// afckf broad: every filter on every BROAD trial of a folder; per-trial and per-group
// tables (total, heading, inclination RMSE) and a bar chart of the group means.
#include <boost/program_options.hpp>
#include <filesystem>
#include <iostream>
#include <set>
#include <sstream>

#include "afckf/core/io.hpp"
#include "afckf/filters/builtin.hpp"
#include "cli_common.hpp"
#include "commands.hpp"
#include "json.hpp"
#include "plot.hpp"
#include "report.hpp"
#include "run_info.hpp"

namespace po = boost::program_options;
namespace fs = std::filesystem;

namespace afckf::cli {

namespace {

struct Group {
  std::string name;
  std::vector<std::string> trials;  ///< present trials in this group, in file order
};

/// Groups of trials.json in its order, restricted to the trials found.
std::vector<Group> read_groups(const fs::path& json_path, const std::vector<std::string>& present) {
  const JsonValue doc = parse_json(read_file(json_path.string()), json_path.string());
  std::vector<Group> groups;
  for (const auto& g : doc.at("groups").array) groups.push_back({g.at("name").string, {}});
  const JsonValue& trials = doc.at("trials");
  for (const auto& name : present) {
    const JsonValue* t = trials.find(name);
    if (!t) {
      std::cerr << "afckf broad: warning: " << name << " is not listed in " << json_path.string()
                << ": it counts in no group\n";
      continue;
    }
    for (const auto& g : t->at("groups").array)
      for (auto& group : groups)
        if (group.name == g.string) group.trials.push_back(name);
  }
  std::vector<Group> non_empty;
  for (auto& g : groups)
    if (!g.trials.empty()) non_empty.push_back(std::move(g));
  return non_empty;
}

void write_all_formats(const fs::path& base, const NumberTable& t) {
  write_file_atomic(base.string() + ".md", number_table_markdown(t, 2));
  write_file_atomic(base.string() + ".csv", number_table_csv(t));
  write_file_atomic(base.string() + ".tex", number_table_latex(t, 2));
}

}  // namespace

int cmd_broad(int argc, char** argv) {
  po::options_description opts(
      "afckf broad: run filters on every BROAD trial of a folder; per-trial and per-group RMSE tables and a bar chart");
  std::string dir, out = "results/broad", init = "first";
  std::vector<std::string> only;
  FilterOptions filter_options;
  unsigned threads = 0;
  opts.add_options()("help,h", "show this help")("dir", po::value(&dir), "folder of BROAD .hdf5 trials (and trials.json)")(
      "trials", po::value(&only)->multitoken(), "only these trials (file stems), NAME[,NAME...]");
  filter_options.add_to(opts, "The same files apply to every trial (BROAD's trials share one IMU).");
  opts.add_options()(
      "init", po::value(&init)->default_value("first"), "initial attitude: 'first' or 'truth'")(
      "out", po::value(&out)->default_value("results/broad"), "output folder")(
      "threads", po::value(&threads)->default_value(0), "worker threads (0: all cores)");
  po::variables_map vm;
  if (!parse_options(argc, argv, opts, vm)) return 0;  // --help printed
  if (dir.empty()) throw std::invalid_argument("--dir is required (a folder of BROAD .hdf5 trials)");
  if (!fs::is_directory(dir)) throw std::invalid_argument("--dir " + dir + ": not a directory");
  const InitMode mode = parse_init_mode(init);
  const Registry& registry = builtin_registry();
  const auto names = filter_options.names(registry);
  auto param_sets = filter_options.parameters(registry, names);

  std::vector<std::string> paths;
  const auto wanted = split_list(only);
  for (const auto& e : fs::directory_iterator(dir)) {
    const auto ext = e.path().extension().string();
    if (ext != ".hdf5" && ext != ".h5") continue;
    const std::string stem = e.path().stem().string();
    if (!wanted.empty() && std::find(wanted.begin(), wanted.end(), stem) == wanted.end()) continue;
    paths.push_back(e.path().string());
  }
  std::sort(paths.begin(), paths.end());
  for (const auto& w : wanted)
    if (std::none_of(paths.begin(), paths.end(), [&](const std::string& p) { return fs::path(p).stem() == w; }))
      throw std::invalid_argument("--trials: no " + w + ".hdf5 in " + dir);
  if (paths.empty()) throw std::invalid_argument(dir + ": no .hdf5 trials found");

  Progress progress("[broad] ");
  std::vector<Trial> trials(paths.size());
  progress.update("reading " + std::to_string(paths.size()) + " trials");
  parallel_for(paths.size(), threads, [&](std::size_t i) { trials[i] = read_trial(paths[i]); });
  if (!filter_options.calibration.empty()) {
    progress.done();
    apply_calibration_option(filter_options, registry, trials, param_sets, std::cerr);
  }
  std::vector<std::string> trial_names;
  for (const auto& t : trials) trial_names.push_back(t.name);

  std::vector<EvalRow> rows(trials.size() * names.size());
  std::atomic<std::size_t> finished{0};
  parallel_for(rows.size(), threads, [&](std::size_t job) {
    const Trial& trial = trials[job / names.size()];
    const std::string& name = names[job % names.size()];
    rows[job] = EvalRow{trial.name, name, compute_metrics(trial, run_filter(registry.get(name), param_sets.at(name), trial, mode))};
    progress.update(std::to_string(++finished) + "/" + std::to_string(rows.size()) + " runs (" + trial.name + ", " + name + ")");
  });
  progress.done();
  auto metric_of = [&](std::size_t t, std::size_t f, int which) {
    const auto& m = rows[t * names.size() + f].metrics;
    return which == 0 ? m.total_rmse_deg : which == 1 ? m.heading_rmse_deg : m.inclination_rmse_deg;
  };

  fs::create_directories(out);
  const char* metric_names[3] = {"total", "heading", "inclination"};
  std::vector<std::string> columns = {"trial"};
  columns.insert(columns.end(), names.begin(), names.end());
  std::vector<Group> groups;
  const fs::path json_path = fs::path(dir) / "trials.json";
  if (fs::exists(json_path)) groups = read_groups(json_path, trial_names);
  else std::cerr << "afckf broad: warning: no trials.json in " << dir << ": only the per-trial tables are written\n";

  std::ostringstream index;
  index << "# BROAD benchmark results\n\nWritten by `afckf broad` on " << utc_timestamp() << ", commit " << source_commit()
        << ", " << machine_description() << ".\n\nTrials: " << trials.size() << " from `" << dir << "`; filters: ";
  for (std::size_t f = 0; f < names.size(); ++f) index << (f ? ", " : "") << names[f];
  index << "; initialisation: " << init << (filter_options.params_dir.empty() ? "; default parameters" : "; parameters from " + filter_options.params_dir)
        << (filter_options.calibration.empty()
                ? std::string()
                : "; calibration " + filter_options.calibration_list() + " applied to every trial")
        << ".\nErrors: BROAD's total, heading and inclination RMSE (deg) over each trial's movement phase.\n\n";

  for (int which = 0; which < 3; ++which) {
    NumberTable per_trial{std::string("BROAD ") + metric_names[which] + " RMSE (deg) per trial", columns, {}};
    for (std::size_t t = 0; t < trials.size(); ++t) {
      std::vector<double> v;
      for (std::size_t f = 0; f < names.size(); ++f) v.push_back(metric_of(t, f, which));
      per_trial.rows.emplace_back(trials[t].name, v);
    }
    std::vector<double> mean(names.size(), 0.0);
    for (std::size_t f = 0; f < names.size(); ++f) {
      for (std::size_t t = 0; t < trials.size(); ++t) mean[f] += metric_of(t, f, which);
      mean[f] /= static_cast<double>(trials.size());
    }
    per_trial.rows.emplace_back("mean", mean);
    const fs::path base = fs::path(out) / (std::string("per_trial_") + metric_names[which]);
    write_all_formats(base, per_trial);
    index << "## " << per_trial.caption << "\n\n" << number_table_markdown(per_trial, 2) << "\n(also `"
          << base.filename().string() << ".csv`, `.tex`)\n\n";

    if (groups.empty()) continue;
    std::vector<std::string> gcols = {"group (trials)"};
    gcols.insert(gcols.end(), names.begin(), names.end());
    NumberTable per_group{std::string("BROAD ") + metric_names[which] + " RMSE (deg), mean per group", gcols, {}};
    for (const auto& g : groups) {
      std::vector<double> v(names.size(), 0.0);
      for (std::size_t f = 0; f < names.size(); ++f) {
        for (const auto& tn : g.trials) {
          const std::size_t t = static_cast<std::size_t>(std::find(trial_names.begin(), trial_names.end(), tn) - trial_names.begin());
          v[f] += metric_of(t, f, which);
        }
        v[f] /= static_cast<double>(g.trials.size());
      }
      per_group.rows.emplace_back(g.name + " (" + std::to_string(g.trials.size()) + ")", v);
    }
    const fs::path gbase = fs::path(out) / (std::string("groups_") + metric_names[which]);
    write_all_formats(gbase, per_group);
    index << "## " << per_group.caption << "\n\n" << number_table_markdown(per_group, 2) << "\n(also `"
          << gbase.filename().string() << ".csv`, `.tex`)\n\n";
    if (which == 0) {
      // Bar chart of the group means of the total error.
      std::ostringstream csv;
      csv << "group";
      for (const auto& n : names) csv << "," << n;
      csv << "\n";
      for (const auto& [label, v] : per_group.rows) {
        csv << label;
        for (double x : v) csv << "," << format_exact(x);
        csv << "\n";
      }
      const fs::path chart = fs::path(out) / "group_means_total";
      write_file_atomic(chart.string() + ".csv", csv.str());
      std::string error;
      if (render_bar_plot({"BROAD: total RMSE per trial group", "total RMSE (deg)", chart.string() + ".csv", names},
                          chart.string(), error))
        index << "![group means](group_means_total.png)\n\n`group_means_total.png`, `.svg` (data: `.csv`)\n\n";
      else {
        std::cerr << "afckf broad: warning: " << error << "\n";
        index << "Bar chart not rendered: " << error << " (data: `group_means_total.csv`, script `.gp`)\n\n";
      }
    }
  }
  // Every number, machine-readable.
  write_file_atomic((fs::path(out) / "results.json").string(), format_eval_json(rows));
  index << "`results.json` holds every metric of every run (the `afckf eval --format json` shape).\n";
  write_file_atomic((fs::path(out) / "README.md").string(), index.str());
  std::cout << number_table_markdown(
                   [&] {
                     NumberTable t{"mean over " + std::to_string(trials.size()) + " trials (deg)",
                                   {"filter", "total", "heading", "inclination"}, {}};
                     for (std::size_t f = 0; f < names.size(); ++f) {
                       double s[3] = {0, 0, 0};
                       for (std::size_t tr = 0; tr < trials.size(); ++tr)
                         for (int w = 0; w < 3; ++w) s[w] += metric_of(tr, f, w);
                       t.rows.emplace_back(names[f], std::vector<double>{s[0] / trials.size(), s[1] / trials.size(),
                                                                         s[2] / trials.size()});
                     }
                     return t;
                   }(),
                   2)
            << "\nwrote " << out << "/README.md and the tables and chart it lists\n";
  return 0;
}

}  // namespace afckf::cli
