#include "broad/broad.hpp"

#include <algorithm>
#include <limits>
#include <optional>
#include <ostream>
#include <sstream>

#include <nlohmann/json.hpp>

#include "afckf/core/error.hpp"
#include "afckf/core/evaluation.hpp"
#include "afckf/core/io.hpp"
#include "afckf/core/output.hpp"
#include "afckf/core/text.hpp"
#include "afckf/io/trial.hpp"
#include "common/comparison.hpp"
#include "common/figure_style.hpp"
#include "common/long_table.hpp"
#include "common/plot.hpp"
#include "common/run_info.hpp"
#include "common/trial_groups.hpp"

namespace fs = std::filesystem;

namespace afckf::cli::broad {

std::string Settings::validate() const {
  if (dir.empty()) return "--dir is required (a folder of BROAD .hdf5 trials), or set AFCKF_BROAD_DIR to one";
  return {};
}

std::vector<std::string> find_trial_files(const std::string& dir, const std::vector<std::string>& wanted) {
  if (!fs::is_directory(dir)) throw Error("--dir " + dir + ": not a directory");
  std::vector<std::string> paths;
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
      throw Error("--trials: no " + w + ".hdf5 in " + dir);
  if (paths.empty()) throw Error(dir + ": no .hdf5 trials found");
  return paths;
}

std::vector<Trial> read_trials(const std::vector<std::string>& paths, unsigned threads, Progress& progress) {
  std::vector<Trial> trials(paths.size());
  progress.update("reading " + std::to_string(paths.size()) + " trials");
  parallel_for(paths.size(), threads, [&](std::size_t i) { trials[i] = read_trial(paths[i]); });
  return trials;
}

std::vector<EvalRow> run_filters(const std::vector<Trial>& trials, const Registry& registry,
                                 const std::vector<std::string>& names, const std::map<std::string, ParamSet>& params,
                                 InitMode mode, unsigned threads, Progress& progress) {
  std::vector<EvalRow> rows(trials.size() * names.size());
  parallel_for(rows.size(), threads, [&](std::size_t job) {
    const Trial& trial = trials[job / names.size()];
    const std::string& name = names[job % names.size()];
    const EvalResult run =
        evaluate({.filter = registry.get(name), .params = params.at(name), .trial = trial, .init = mode});
    rows[job] = EvalRow{trial.name, name, run.metrics};
    progress.complete(job, rows.size(), "runs (" + trial.name + ", " + name + ")");
  });
  return rows;
}

const std::array<const MetricField*, 3>& broad_metrics() {
  static const std::array<const MetricField*, 3> fields = {
      &metric_field("total_rmse_deg"), &metric_field("heading_rmse_deg"), &metric_field("inclination_rmse_deg")};
  return fields;
}

double Results::metric(std::size_t t, std::size_t f, int which) const {
  return broad_metrics()[which]->value(rows[t * filters.size() + f].metrics);
}

std::vector<Group> read_groups(const fs::path& json_path, const std::vector<std::string>& present, std::ostream& log) {
  const std::string where = json_path.string();
  return parse_groups(read_file(where), where, present, log);
}

std::vector<Group> parse_groups(const std::string& text, const std::string& where,
                                const std::vector<std::string>& present, std::ostream& log) {
  std::vector<Group> groups;
  try {
    const nlohmann::json doc = nlohmann::json::parse(text);
    for (const auto& g : doc.at("groups")) groups.push_back({g.at("name").get<std::string>(), {}});
    const nlohmann::json& trials = doc.at("trials");
    for (const auto& name : present) {
      const auto t = trials.find(name);
      if (t == trials.end()) {
        log << "afckf: warning: " << name << " is not listed in " << where << ": it counts in no group\n";
        continue;
      }
      for (const auto& g : t->at("groups"))
        for (auto& group : groups)
          if (group.name == g.get<std::string>()) group.trials.push_back(name);
    }
  } catch (const nlohmann::json::exception& e) {
    throw InputError(where + ": " + e.what());
  }
  std::vector<Group> non_empty;
  for (auto& g : groups)
    if (!g.trials.empty()) non_empty.push_back(std::move(g));
  return non_empty;
}

namespace {
/// A table's columns: the row label, then one per filter.
std::vector<std::string> columns(const std::string& label, const std::vector<std::string>& filters) {
  std::vector<std::string> c = {label};
  c.insert(c.end(), filters.begin(), filters.end());
  return c;
}
}  // namespace

NumberTable per_trial_table(const Results& r, int which) {
  NumberTable t{std::string("BROAD ") + broad_metrics()[which]->name + " per trial", columns("trial", r.filters), {}};
  for (std::size_t i = 0; i < r.trials.size(); ++i) {
    std::vector<double> v;
    for (std::size_t f = 0; f < r.filters.size(); ++f) v.push_back(r.metric(i, f, which));
    t.rows.emplace_back(r.trials[i], v);
  }
  std::vector<double> mean(r.filters.size(), 0.0);
  for (std::size_t f = 0; f < r.filters.size(); ++f) {
    for (std::size_t i = 0; i < r.trials.size(); ++i) mean[f] += r.metric(i, f, which);
    mean[f] /= static_cast<double>(r.trials.size());
  }
  t.rows.emplace_back("mean", mean);
  return t;
}

NumberTable per_group_table(const Results& r, const std::vector<Group>& groups, int which) {
  NumberTable t{std::string("BROAD ") + broad_metrics()[which]->name + ", mean per group",
                columns("group (trials)", r.filters),
                {}};
  for (const auto& g : groups) {
    std::vector<double> v(r.filters.size(), 0.0);
    for (std::size_t f = 0; f < r.filters.size(); ++f) {
      for (const auto& name : g.trials) {
        const auto i = static_cast<std::size_t>(std::find(r.trials.begin(), r.trials.end(), name) - r.trials.begin());
        v[f] += r.metric(i, f, which);
      }
      v[f] /= static_cast<double>(g.trials.size());
    }
    t.rows.emplace_back(g.name + " (" + std::to_string(g.trials.size()) + ")", v);
    t.keys.emplace_back(g.name, g.trials.size());  // the CSV: group,n_trials,...
  }
  return t;
}

NumberTable mean_table(const Results& r) {
  NumberTable t{"mean over " + std::to_string(r.trials.size()) + " trials (deg)", {"filter"}, {}};
  for (const MetricField* field : broad_metrics()) t.columns.push_back(field->name);
  const double n = static_cast<double>(r.trials.size());
  for (std::size_t f = 0; f < r.filters.size(); ++f) {
    double s[3] = {0, 0, 0};
    for (std::size_t i = 0; i < r.trials.size(); ++i)
      for (int w = 0; w < 3; ++w) s[w] += r.metric(i, f, w);
    t.rows.emplace_back(r.filters[f], std::vector<double>{s[0] / n, s[1] / n, s[2] / n});
  }
  return t;
}

std::string write_table(const fs::path& base, const NumberTable& t) {
  const std::string md = number_table_markdown(t, 2);
  write_file_atomic(base.string() + ".md", md);
  write_file_atomic(base.string() + ".csv", number_table_csv(t));
  write_file_atomic(base.string() + ".tex", number_table_latex(t, 2));
  return "## " + t.caption + "\n\n" + md + "\n(also `" + base.filename().string() + ".csv`, `.tex`)\n\n";
}

std::string write_class_tables(const std::string& out, const Results& results, const std::vector<Trial>& trials,
                               const RunMetadata& meta, std::ostream& log) {
  std::vector<const Trial*> pointers;
  for (const Trial& t : trials) pointers.push_back(&t);
  const std::vector<std::string> classes = trial_groups(pointers, log);
  std::string section =
      "## Motion classes: the leave-one-out view\n\nThe trials by motion class (undisturbed by speed and motion, "
      "disturbed by disturbance; `afckf tune --folds group` holds out one class at a time): each class's mean, "
      "the mean over classes (each class weighs the same, however many trials it holds) and the worst class, "
      "next to the mean over trials. A mean over classes far from the mean over trials, or a worst class far "
      "above both, says one kind of motion dominates.\n\n";
  nlohmann::ordered_json doc = with_metadata(meta, nlohmann::ordered_json::object());
  for (int which = 0; which < 3; ++which) {
    std::vector<std::vector<double>> values(results.trials.size(), std::vector<double>(results.filters.size()));
    for (std::size_t t = 0; t < results.trials.size(); ++t)
      for (std::size_t f = 0; f < results.filters.size(); ++f) values[t][f] = results.metric(t, f, which);
    const std::string name = broad_metrics()[which]->name;
    const GroupView view =
        group_view("BROAD " + name + " per motion class", results.filters, results.trials, classes, values);
    const fs::path base = fs::path(out) / ("classes_" + name);
    write_file_atomic(base.string() + ".md", number_table_markdown(view.table, 2));
    write_file_atomic(base.string() + ".csv", number_table_csv(view.table));
    write_file_atomic(base.string() + ".tex", number_table_latex(view.table, 2));
    section += view.markdown + "\n(also `" + base.filename().string() + ".csv`, `.tex`)\n\n";
    doc[name] = view.json;
  }
  write_file_atomic((fs::path(out) / "classes.json").string(), json_text(doc));
  return section + "`classes.json` holds each class's trials and means, the means and the worst class.\n\n";
}

std::string write_comparison(const std::string& out, const Results& results, int which, const RunMetadata& meta) {
  // The rows eval compares (compare_rows): broad lays them out as evaluate_all does.
  const std::optional<Comparison> c = compare_rows(results.rows, *broad_metrics()[which]);
  if (!c) return "## Is the difference real?\n\nNothing to compare: it takes two filters on two trials or more.\n\n";
  const fs::path base = fs::path(out) / ("comparison_" + c->metric);
  const std::string md = write_comparison_files(base.string(), *c, meta);
  return "## Is the difference real?\n\n" + md + "\n(also `" + base.filename().string() + ".csv`, `.json`)\n\n";
}

std::string long_table(const Results& r, const std::vector<Group>& groups) {
  LongTable table;
  for (const EvalRow& row : r.rows) table.add_run(row);
  // The per-group tables' means (per_group_table: the same runs summed in the same order), or
  // without trials.json the mean over all trials.
  const std::vector<Group> means = groups.empty() ? std::vector<Group>{{"all_trials", r.trials}} : groups;
  for (const Group& g : means) {
    for (std::size_t f = 0; f < r.filters.size(); ++f) {
      std::vector<const ErrorMetrics*> runs;
      for (const auto& name : g.trials) {
        const auto t = static_cast<std::size_t>(std::find(r.trials.begin(), r.trials.end(), name) - r.trials.begin());
        runs.push_back(&r.rows[t * r.filters.size() + f].metrics);
      }
      table.add_mean(g.name, r.filters[f], runs);
    }
  }
  return table.text();
}

namespace {

/// The filters the group chart draws: at most kChartFilters, the emphasised ones first (in
/// the order given), so that each group's points stay apart.
constexpr std::size_t kChartFilters = 6;
std::vector<std::size_t> chart_filters(const std::vector<std::string>& names) {
  std::vector<std::size_t> out;
  for (int pass = 0; pass < 2; ++pass)
    for (std::size_t f = 0; f < names.size() && out.size() < kChartFilters; ++f)
      if (emphasised_filter(names[f]) == (pass == 0)) out.push_back(f);
  std::sort(out.begin(), out.end());
  return out;
}

/// index, group, then mean, min and max of each drawn filter's total RMSE over the group.
std::string group_chart_csv(const Results& r, const std::vector<Group>& groups, const std::vector<std::size_t>& drawn) {
  std::ostringstream csv;
  csv << "index,group";
  for (std::size_t f : drawn) csv << "," << r.filters[f] << "," << r.filters[f] << "_min," << r.filters[f] << "_max";
  csv << "\n";
  for (std::size_t g = 0; g < groups.size(); ++g) {
    csv << g << "," << groups[g].name << " (" << groups[g].trials.size() << ")";
    for (std::size_t f : drawn) {
      double sum = 0.0, lo = std::numeric_limits<double>::infinity(), hi = -lo;
      for (const auto& name : groups[g].trials) {
        const auto t = static_cast<std::size_t>(std::find(r.trials.begin(), r.trials.end(), name) - r.trials.begin());
        const double v = r.metric(t, f, 0);
        sum += v;
        lo = std::min(lo, v);
        hi = std::max(hi, v);
      }
      csv << "," << format_exact(sum / static_cast<double>(groups[g].trials.size())) << "," << format_exact(lo) << ","
          << format_exact(hi);
    }
    csv << "\n";
  }
  return csv.str();
}

}  // namespace

std::string write_group_chart(const std::string& out, const Results& results, const std::vector<Group>& groups,
                              std::ostream& log) {
  const std::vector<std::size_t> drawn = chart_filters(results.filters);
  std::vector<std::string> names, left_out;
  for (std::size_t f = 0; f < results.filters.size(); ++f)
    (std::find(drawn.begin(), drawn.end(), f) != drawn.end() ? names : left_out).push_back(results.filters[f]);
  const fs::path chart = fs::path(out) / "group_means_total";
  write_file_atomic(chart.string() + ".csv", group_chart_csv(results, groups, drawn));
  BarPlot plot;
  plot.title = "BROAD: total RMSE per trial group (point: mean over the group's trials; bar: min to max)";
  plot.y_label = "total RMSE (deg, log scale)";
  plot.data_csv = chart.string() + ".csv";
  plot.series = names;
  for (const Group& g : groups) plot.categories.push_back(g.name + " (" + std::to_string(g.trials.size()) + ")");
  plot.x_label = "trial group (trials)";
  if (!left_out.empty())
    plot.note = "not drawn (at most " + std::to_string(kChartFilters) + " filters; see the tables): " + join(left_out, ", ");
  const std::string left = plot.note.empty() ? "" : " " + plot.note + ".";
  try {
    render_bar_plot(plot, chart.string());
    return "![group means](group_means_total.png)\n\n`group_means_total.png`, `.svg` (data: `.csv`)." + left + "\n\n";
  } catch (const RenderError& e) {
    log << "afckf broad: warning: " << e.what() << "\n";
    return "Chart not rendered: " + std::string(e.what()) + " (data: `group_means_total.csv`, script `.gp`)\n\n";
  }
}

std::string index_header(const Settings& s, const std::vector<std::string>& names,
                         const std::map<std::string, ParamSet>& params, std::size_t trials) {
  const FilterOptions& options = s.filter_options;
  const std::string changed = describe_parameter_origins(params, names);
  std::ostringstream index;
  index << "# BROAD benchmark results\n\nWritten by `afckf broad` on " << utc_timestamp() << ", commit "
        << source_commit() << ", " << machine_description() << ".\n\nTrials: " << trials << " from `" << s.dir
        << "`; filters: " << join(names, ", ") << "; initialisation: " << s.init
        << (changed.empty() ? "; default parameters" : "; parameters: " + changed)
        << (options.calibration.empty() ? std::string()
                                        : "; calibration " + options.calibration_list() + " applied to every trial")
        << ".\nErrors: BROAD's total, heading and inclination RMSE (deg) over each trial's movement phase.\n\n";
  return index.str();
}

}  // namespace afckf::cli::broad
