// afckf ablate: a filter with each of its parts and extensions switched to its simplest
// alternative (FilterInfo::ablations), on BROAD trials and on simulated damaged-rotor and
// healthy flights; one table of what each part buys where.
#include <algorithm>
#include <array>
#include <boost/program_options.hpp>
#include <cmath>
#include <filesystem>
#include <iostream>
#include <map>
#include <sstream>

#include "ablate/ablate.hpp"
#include "afckf/core/error.hpp"
#include "afckf/core/evaluation.hpp"
#include "afckf/core/io.hpp"
#include "afckf/core/output.hpp"
#include "afckf/filters/builtin.hpp"
#include "afckf/io/trial.hpp"
#include "afckf/sim/simulator.hpp"
#include "common/cli_common.hpp"
#include "common/commands.hpp"
#include "common/metadata.hpp"
#include "common/report.hpp"
#include "common/trial_groups.hpp"
#include "common/usage_error.hpp"

namespace po = boost::program_options;
namespace fs = std::filesystem;

namespace afckf::cli {

namespace ablate {

namespace {

/// The three metrics (metric_fields) a group's columns show: BROAD's total, heading and
/// inclination RMSE, or the paper's roll, pitch and yaw RMS for the simulated flights.
std::array<const MetricField*, 3> group_fields(bool broad) {
  static const std::array<const MetricField*, 3> broad_fields = {
      &metric_field("total_rmse_deg"), &metric_field("heading_rmse_deg"), &metric_field("inclination_rmse_deg")};
  static const std::array<const MetricField*, 3> paper_fields = {
      &metric_field("roll_rms_deg"), &metric_field("pitch_rms_deg"), &metric_field("yaw_rms_deg")};
  return broad ? broad_fields : paper_fields;
}

std::array<double, 3> group_numbers(const ErrorMetrics& m, bool broad) {
  const auto fields = group_fields(broad);
  return {fields[0]->value(m), fields[1]->value(m), fields[2]->value(m)};
}

/// GROUP_METRIC: "damaged_yaw_rms_deg", "broad_total_rmse_deg".
std::array<std::string, 3> group_columns(const TrialGroup& g) {
  const auto fields = group_fields(g.broad_metrics);
  return {g.name + "_" + fields[0]->name, g.name + "_" + fields[1]->name, g.name + "_" + fields[2]->name};
}

}  // namespace

std::string Settings::validate() const {
  if (duration < 0.0 || !std::isfinite(duration)) return "--duration must be >= 0";
  if (broad_dir.empty() && seeds == 0) return "nothing to run: give --broad DIR and/or --seeds N > 0";
  return {};
}

std::vector<Ablation> variants_of(const FilterInfo& info) {
  std::vector<Ablation> v{{"defaults", "the registered defaults", {}, false}};
  v.insert(v.end(), info.ablations.begin(), info.ablations.end());
  return v;
}

std::vector<ParamSet> variant_parameters(const FilterInfo& info, const std::vector<Ablation>& variants) {
  std::vector<ParamSet> out;
  for (const Ablation& a : variants) {
    ParamSet p = info.defaults();
    for (const auto& [name, value] : a.values) p.set(name, value);
    const std::string why = info.validate(p);
    if (!why.empty()) throw std::logic_error(info.name + " ablation '" + a.label + "': " + why);
    out.push_back(std::move(p));
  }
  return out;
}

TrialGroup broad_group(const std::string& dir, unsigned threads, Progress& progress) {
  if (!fs::is_directory(dir)) throw Error("--broad " + dir + ": not a directory");
  std::vector<std::string> files;
  for (const auto& e : fs::directory_iterator(dir))
    if (e.path().extension() == ".hdf5" || e.path().extension() == ".h5") files.push_back(e.path().string());
  std::sort(files.begin(), files.end());
  if (files.empty()) throw Error("--broad " + dir + ": no .hdf5 trials");
  progress.update("reading " + std::to_string(files.size()) + " BROAD trials");
  TrialGroup g{"broad", std::vector<Trial>(files.size()), InitMode::kFirstSample, true};
  parallel_for(files.size(), threads, [&](std::size_t i) { g.trials[i] = read_trial(files[i]); });
  return g;
}

std::vector<TrialGroup> simulated_groups(const Settings& settings, Progress& progress,
                                         std::map<std::string, std::pair<double, double>>& omega_of) {
  std::vector<TrialGroup> groups;
  const unsigned seeds = settings.seeds;
  for (const std::string scenario : {"damaged-rotor", "healthy"}) {
    if (seeds == 0) break;
    progress.update("simulating " + std::to_string(seeds) + " " + scenario + " flights");
    TrialGroup g{scenario == std::string("damaged-rotor") ? "damaged" : "healthy", std::vector<Trial>(seeds),
                 InitMode::kTruth, false};
    std::vector<std::pair<double, double>> omegas(seeds);
    parallel_for(seeds, settings.threads, [&](std::size_t i) {
      std::vector<std::pair<std::string, std::string>> keys;
      if (settings.duration > 0.0) keys.emplace_back("duration_s", format_exact(settings.duration));
      const sim::SimulationOutput o = sim::simulate(scenario, i + 1, keys);
      g.trials[i] = o.trial;
      omegas[i] = {sim::truth_value(o, "omega1_m"), sim::truth_value(o, "omega2_m")};
    });
    for (unsigned i = 0; i < seeds; ++i) omega_of[g.trials[i].name] = omegas[i];
    groups.push_back(std::move(g));
  }
  return groups;
}

std::vector<Job> jobs_of(std::size_t variants, const std::vector<TrialGroup>& groups) {
  std::vector<Job> jobs;
  for (std::size_t v = 0; v < variants; ++v)
    for (std::size_t g = 0; g < groups.size(); ++g)
      for (std::size_t t = 0; t < groups[g].trials.size(); ++t) jobs.push_back({v, g, t});
  return jobs;
}

std::vector<ErrorMetrics> run_jobs(const FilterInfo& info, const std::vector<Ablation>& variants,
                                   const std::vector<ParamSet>& variant_params, const std::vector<TrialGroup>& groups,
                                   const std::vector<Job>& jobs,
                                   const std::map<std::string, std::pair<double, double>>& omega_of, unsigned threads,
                                   Progress& progress) {
  std::vector<ErrorMetrics> results(jobs.size());
  const bool has_omega = info.defaults().contains("omega_1_m") && info.defaults().contains("omega_2_m");
  parallel_for(jobs.size(), threads, [&](std::size_t j) {
    const Job& job = jobs[j];
    const Ablation& variant = variants[job.variant];
    const TrialGroup& group = groups[job.group];
    const Trial& source = group.trials[job.trial];
    ParamSet params = variant_params[job.variant];
    const auto omega = omega_of.find(source.name);
    const bool sets_omega = std::any_of(variant.values.begin(), variant.values.end(), [](const auto& kv) {
      return kv.first == "omega_1_m" || kv.first == "omega_2_m";
    });
    if (has_omega && omega != omega_of.end() && !sets_omega) {
      params.set("omega_1_m", omega->second.first);
      params.set("omega_2_m", omega->second.second);
    }
    const Trial trial = variant.without_magnetometer ? without_magnetometer(source) : source;
    results[j] = evaluate({.filter = info, .params = params, .trial = trial, .init = group.init}).metrics;
    progress.complete(j, jobs.size(), "runs");
  });
  return results;
}

Summary summarize(const std::string& filter, const std::vector<Ablation>& variants,
                  const std::vector<TrialGroup>& groups, const std::vector<Job>& jobs,
                  const std::vector<ErrorMetrics>& results) {
  NumberTable table;
  table.caption = filter + " ablation: mean RMSE (deg) per group; BROAD --init first, simulated flights --init truth";
  table.columns.push_back("variant");
  for (const TrialGroup& g : groups)
    for (const std::string& c : group_columns(g)) table.columns.push_back(c);
  std::ostringstream trials_csv;
  trials_csv << "variant,group,trial,status";
  for (const MetricField& f : metric_fields()) trials_csv << "," << f.name;
  trials_csv << "\n";
  for (std::size_t v = 0; v < variants.size(); ++v) {
    std::vector<double> row;
    for (std::size_t g = 0; g < groups.size(); ++g) {
      std::array<double, 3> sum{0.0, 0.0, 0.0};
      for (std::size_t j = 0; j < jobs.size(); ++j) {
        if (jobs[j].variant != v || jobs[j].group != g) continue;
        const auto n = group_numbers(results[j], groups[g].broad_metrics);
        for (int k = 0; k < 3; ++k) sum[k] += n[k];
        const ErrorMetrics& m = results[j];
        trials_csv << csv_field(variants[v].label) << "," << groups[g].name << ","
                   << csv_field(groups[g].trials[jobs[j].trial].name) << "," << metrics_status(m);
        // A failed run (metrics.hpp): empty cells here, "failed" in the group's mean.
        for (const MetricField& f : metric_fields())
          trials_csv << "," << (m.failed() ? std::string() : format_exact(f.value(m)));
        trials_csv << "\n";
      }
      for (int k = 0; k < 3; ++k) row.push_back(sum[k] / static_cast<double>(groups[g].trials.size()));
    }
    table.rows.emplace_back(variants[v].label, row);
  }
  return {table, trials_csv.str()};
}

std::string markdown(const Settings& s, const std::vector<Ablation>& variants, const std::vector<TrialGroup>& groups,
                     const NumberTable& table) {
  std::ostringstream md;
  md << "# " << s.filter << " ablation\n\n"
     << "Mean RMSE in degrees. BROAD: " << (s.broad_dir.empty() ? std::string("not run") : s.broad_dir) << " ("
     << (groups.front().broad_metrics ? std::to_string(groups.front().trials.size()) : std::string("0"))
     << " trials, --init first; total / heading / inclination). Simulated: seeds 1.." << s.seeds
     << " of damaged-rotor and healthy (--init truth; roll / pitch / yaw), with the true omega_1, omega_2.\n\n"
     << number_table_markdown(table, 2) << "\n| variant | what is switched |\n|---|---|\n";
  for (const Ablation& a : variants) md << "| " << a.label << " | " << a.description << " |\n";
  return md.str();
}

namespace {

/// The BROAD trials by motion class (trial_groups.hpp): each variant's total RMSE per
/// class, the mean over classes, the worst class and the mean over trials.
GroupView broad_class_view(const std::vector<Ablation>& variants, const TrialGroup& broad, std::size_t group_index,
                           const std::vector<Job>& jobs, const std::vector<ErrorMetrics>& results) {
  std::vector<const Trial*> trials;
  std::vector<std::string> names, labels;
  for (const Trial& t : broad.trials) {
    trials.push_back(&t);
    names.push_back(t.name);
  }
  for (const Ablation& a : variants) labels.push_back(a.label);
  std::vector<std::vector<double>> values(trials.size(), std::vector<double>(variants.size(), 0.0));
  for (std::size_t j = 0; j < jobs.size(); ++j)
    if (jobs[j].group == group_index) values[jobs[j].trial][jobs[j].variant] = group_fields(true)[0]->value(results[j]);
  return group_view("BROAD total RMSE (deg) per motion class", labels, names, trial_groups(trials, std::cerr), values);
}

}  // namespace

void run(const Settings& s) {
  if (const std::string why = s.validate(); !why.empty()) throw UsageError(why);
  const Registry& registry = builtin_registry();
  const FilterInfo& info = as_usage([&]() -> const FilterInfo& { return registry.get(s.filter); });
  if (info.ablations.empty()) throw UsageError("filter '" + s.filter + "' lists no ablations (see afckf filters)");
  const std::vector<Ablation> variants = variants_of(info);
  const std::vector<ParamSet> variant_params = variant_parameters(info, variants);
  // Written into a staging folder that replaces s.out as a whole at the end.
  OutputDirectory out(s.out);

  Progress progress("afckf ablate");
  std::vector<TrialGroup> groups;
  if (!s.broad_dir.empty()) groups.push_back(broad_group(s.broad_dir, s.threads, progress));
  // Simulated flights, with the truth's ω₁, ω₂ handed to the filter per trial.
  std::map<std::string, std::pair<double, double>> omega_of;  // trial name → (ω₁, ω₂)
  for (TrialGroup& g : simulated_groups(s, progress, omega_of)) groups.push_back(std::move(g));

  const std::vector<Job> jobs = jobs_of(variants.size(), groups);
  const auto results = run_jobs(info, variants, variant_params, groups, jobs, omega_of, s.threads, progress);
  progress.done();

  const Summary summary = summarize(s.filter, variants, groups, jobs, results);
  std::string md = markdown(s, variants, groups, summary.table);
  if (!s.broad_dir.empty()) {
    // The BROAD column is a mean over trials; by motion class a variant that only helps
    // where most trials are shows as such.
    const GroupView classes = broad_class_view(variants, groups.front(), 0, jobs, results);
    md +=
        "\n## BROAD by motion class\n\nThe BROAD trials by motion class (`afckf tune --folds group` holds out "
        "one class at a time): each variant's total RMSE per class, the mean over classes (each class weighs "
        "the same), the worst class and the mean over trials (the table above).\n\n" +
        classes.markdown;
    write_file_atomic(out.file("ablation_classes.csv"), number_table_csv(classes.table));
    // Each variant's full parameter set (the simulated flights add their true omega_1, omega_2).
    std::map<std::string, ParamSet> by_variant;
    for (std::size_t v = 0; v < variants.size(); ++v) by_variant.emplace(variants[v].label, variant_params[v]);
    write_file_atomic(out.file("ablation_classes.json"),
                      json_text(with_metadata({"ablate", s.command_line, parameters_json(by_variant)},
                                              nlohmann::ordered_json(classes.json))));
  }
  write_file_atomic(out.file("ablation.md"), md);
  write_file_atomic(out.file("ablation.csv"), number_table_csv(summary.table));
  write_file_atomic(out.file("ablation_trials.csv"), summary.trials_csv);
  out.commit();
  std::cout << md;
  std::cerr << "afckf ablate: wrote " << (fs::path(s.out) / "ablation.md").string()
            << ", ablation.csv, ablation_trials.csv" << (s.broad_dir.empty() ? "" : ", ablation_classes.csv/.json")
            << "\n";
}

}  // namespace ablate

int cmd_ablate(int argc, char** argv) {
  po::options_description opts(
      "afckf ablate: run a filter with each of its parts and extensions switched to its simplest alternative, "
      "on BROAD trials and simulated damaged-rotor and healthy flights, and write one table (Markdown and CSV) "
      "of what each part buys where. `afckf filters` lists the filters' ablations.\n\n"
      "BROAD trials start from the first sample (--init first), simulated flights from the true attitude, as in "
      "the paper; the simulated flights get their true centrifugal constants omega_1, omega_2 (as a calibration "
      "would give them) so that part A has something to switch off.\n\nOptions");
  ablate::Settings s;
  opts.add_options()("help,h", "show this help")("filter", po::value(&s.filter)->default_value("afckf"),
                                                 "the filter to ablate (one with ablations: afckf)")(
      "broad", po::value(&s.broad_dir),
      "folder of BROAD .hdf5 trials (e.g. ../shared/data/broad); without it no BROAD column")(
      "seeds", po::value(&s.seeds)->default_value(5), "simulated flights per scenario, seeds 1..N (0: none)")(
      "duration", real_value(&s.duration, 0.0), "simulated flight length, s (0: the scenario's, 60 s)")(
      "out", po::value(&s.out)->default_value("results/ablation"),
      "output folder: ablation.md, ablation.csv, ablation_trials.csv (and with --broad "
      "ablation_classes.csv/.json: BROAD by motion class)")(
      "threads", po::value(&s.threads)->default_value(0), "worker threads (0: all cores); results do not depend on it");
  po::variables_map vm;
  if (!parse_options(argc, argv, opts, vm)) return 0;  // --help printed
  s.command_line = settings_json(vm);
  ablate::run(s);
  return 0;
}

}  // namespace afckf::cli
