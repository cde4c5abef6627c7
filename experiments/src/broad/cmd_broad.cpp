// afckf broad: every filter on every BROAD trial of a folder; per-trial and per-group
// tables (total, heading, inclination RMSE) and a bar chart of the group means. The steps
// are in broad.cpp; this file is the command line and the order they run in.
#include <boost/program_options.hpp>
#include <iostream>
#include <sstream>

#include "afckf/core/error.hpp"
#include "afckf/core/io.hpp"
#include "afckf/core/output.hpp"
#include "afckf/filters/builtin.hpp"
#include "afckf/io/trial.hpp"
#include "broad/broad.hpp"
#include "common/commands.hpp"
#include "common/metadata.hpp"
#include "common/trial_source.hpp"
#include "common/usage_error.hpp"

namespace po = boost::program_options;
namespace fs = std::filesystem;

namespace afckf::cli {

namespace broad {

void run(const Settings& s) {
  if (const std::string why = s.validate(); !why.empty()) throw UsageError(why);
  const InitMode mode = as_usage([&] { return parse_init_mode(s.init); });
  const Registry& registry = builtin_registry();
  const auto names = s.filter_options.names(registry);
  auto params = s.filter_options.parameters(registry, names);
  const auto paths = find_trial_files(s.dir, split_list(s.only));
  // Everything is written into a staging folder and replaces s.out as a whole at the end.
  OutputDirectory out(s.out);

  Progress progress("[broad] ");
  std::vector<Trial> trials = read_trials(paths, s.threads, progress);
  if (!s.filter_options.calibration.empty()) {
    progress.done();
    apply_calibration_option(s.filter_options, registry, trials, params, std::cerr);
  }
  Results results{{}, names, run_filters(trials, registry, names, params, mode, s.threads, progress)};
  for (const auto& t : trials) results.trials.push_back(t.name);
  progress.done();

  std::vector<Group> groups;
  const fs::path json_path = fs::path(s.dir) / "trials.json";
  if (fs::exists(json_path)) groups = read_groups(json_path, results.trials, std::cerr);
  else
    std::cerr << "afckf broad: warning: no trials.json in " << s.dir
              << ": no per-group tables (the motion classes come from the file names)\n";

  const RunMetadata meta{"broad", s.command_line, parameters_json(params)};
  std::string index = index_header(s, names, params, trials.size());
  for (int which = 0; which < 3; ++which) {
    const std::string metric = broad_metrics()[which]->name;
    index += write_table(fs::path(out.path()) / ("per_trial_" + metric), per_trial_table(results, which));
    if (groups.empty()) continue;
    const NumberTable per_group = per_group_table(results, groups, which);
    index += write_table(fs::path(out.path()) / ("groups_" + metric), per_group);
    if (which == 0) index += write_group_chart(out.path(), results, groups, std::cerr);
  }
  index += write_comparison(out.path(), results, 0, meta);
  {
    // read_groups above has warned of any trial trials.json does not list; once is enough.
    std::ostringstream warned;
    index += write_class_tables(out.path(), results, trials, meta, warned);
  }
  // Every number, machine-readable.
  write_file_atomic(out.file("results.json"), format_eval_json(results.rows, meta));
  write_file_atomic(out.file("results_long.csv"), long_table(results, groups));
  index +=
      "`results.json` holds every metric of every run (the `afckf eval --format json` shape, with the run's "
      "metadata); `results_long.csv` the same and the group means, one row per trial or group, filter and metric "
      "(the `afckf eval --format long` shape).\n";
  write_file_atomic(out.file("README.md"), index);
  out.commit();
  std::cout << number_table_markdown(mean_table(results), 2) << "\nwrote " << s.out
            << "/README.md and the tables and chart it lists\n";
}

}  // namespace broad

int cmd_broad(int argc, char** argv) {
  po::options_description opts(
      "afckf broad: run filters on every BROAD trial of a folder; per-trial and per-group RMSE tables and a bar chart");
  broad::Settings s;
  // The one setting of where BROAD lives (trial_source.hpp): also what the specs `broad` and
  // `broad:GROUP` of eval, tune and identify read.
  s.dir = broad_dir_setting();
  opts.add_options()("help,h", "show this help")(
      "dir", po::value(&s.dir), "folder of BROAD .hdf5 trials (and trials.json); default: $AFCKF_BROAD_DIR")(
      "trials", po::value(&s.only)->multitoken(), "only these trials (file stems), NAME[,NAME...]");
  s.filter_options.add_to(opts, "The same files apply to every trial (BROAD's trials share one IMU).");
  opts.add_options()("init", po::value(&s.init)->default_value("first"), kInitHelp)(
      "out", po::value(&s.out)->default_value("results/broad"), "output folder")(
      "threads", po::value(&s.threads)->default_value(0), "worker threads (0: all cores)");
  po::variables_map vm;
  if (!parse_options(argc, argv, opts, vm)) return 0;  // --help printed
  s.command_line = settings_json(vm);
  // The folder the run read, also when it came from $AFCKF_BROAD_DIR rather than --dir.
  if (!vm.count("dir") && !s.dir.empty()) s.command_line["dir"] = s.dir;
  broad::run(s);
  return 0;
}

}  // namespace afckf::cli
