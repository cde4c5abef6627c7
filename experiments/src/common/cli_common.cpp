#include "common/cli_common.hpp"

#include <boost/program_options.hpp>

#include <atomic>
#include <cmath>
#include <cstdio>
#include <exception>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <mutex>
#include <optional>
#include <ostream>
#include <sstream>
#include <thread>

#include "afckf/core/calibration.hpp"
#include "afckf/core/parallel.hpp"
#include "afckf/core/params.hpp"
#include "common/usage_error.hpp"

namespace afckf::cli {

bool parse_options(int argc, char** argv, const boost::program_options::options_description& opts,
                   boost::program_options::variables_map& vm,
                   const boost::program_options::positional_options_description* positional) {
  namespace po = boost::program_options;
  po::command_line_parser parser(argc, argv);
  parser.options(opts);
  if (positional != nullptr) parser.positional(*positional);
  // Every error of Boost's (an unknown option, a value that does not parse, a required one
  // missing) is the command line's: exit code 2.
  po::parsed_options parsed(&opts);
  try {
    parsed = parser.run();
  } catch (const po::error& e) {
    throw UsageError(e.what());
  }
  // An empty value ("--trace ''", "--filter=") is never what was meant: taken as given it
  // would read as the option left out (no trace, every filter), so it is refused here, for
  // every option of every command, positional ones included.
  for (const po::basic_option<char>& option : parsed.options)
    for (const std::string& value : option.value)
      if (value.empty()) throw UsageError("option '--" + option.string_key + "' has an empty value");
  try {
    po::store(parsed, vm);
    // --help before notify(): a command's help is shown even when its required options are not given.
    if (vm.count("help")) {
      std::cout << opts << "\n" << kExitCodesHelp;
      return false;
    }
    po::notify(vm);
  } catch (const po::error& e) {
    throw UsageError(e.what());
  }
  // Every command's --threads: a count past kMaxThreads is a typo or an attack, not a
  // machine; starting that many threads exhausts memory or the process limit.
  if (const auto it = vm.find("threads"); it != vm.end() && !it->second.empty()) {
    const unsigned threads = it->second.as<unsigned>();
    if (threads > kMaxThreads)
      throw UsageError("--threads " + std::to_string(threads) + ": at most " + std::to_string(kMaxThreads) +
                       " (0: all cores; results do not depend on it)");
  }
  return true;
}

std::vector<std::string> split_list(const std::vector<std::string>& items) {
  std::vector<std::string> out;
  for (const auto& item : items) {
    std::stringstream ss(item);
    for (std::string part; std::getline(ss, part, ',');)
      if (!part.empty()) out.push_back(part);
  }
  return out;
}

std::vector<std::string> resolve_filters(const Registry& registry, const std::vector<std::string>& requested) {
  std::vector<std::string> names = split_list(requested);
  if (names.empty() && !requested.empty()) throw UsageError("--filter '" + join(requested, " ") + "': names no filter");
  if (names.empty()) return registry.names();
  for (const auto& n : names) as_usage([&] { (void)registry.get(n); });  // throws listing the registered ones
  return names;
}

namespace {

/// `NAME.ini` of --params-dir for every filter that has one.
void apply_params_dir(std::map<std::string, ParamSet>& out, const std::string& params_dir) {
  if (params_dir.empty()) return;
  if (!std::filesystem::is_directory(params_dir)) throw Error("--params-dir " + params_dir + ": not a directory");
  for (auto& [filter, values] : out) {
    const auto path = std::filesystem::path(params_dir) / (filter + ".ini");
    if (std::filesystem::exists(path)) values.apply_ini_file(path.string());
  }
}

/// The values of the filter that `option` (NAME=... or NAME.param=...) names, from `out`.
ParamSet& filter_values(std::map<std::string, ParamSet>& out, const std::string& option, const std::string& text,
                        std::size_t name_end) {
  if (name_end == std::string::npos) {
    throw UsageError(option + " '" + text + "': expected " +
                     (option == "--set" ? "FILTER.param=value" : "NAME=FILE.ini"));
  }
  const std::string name = text.substr(0, name_end);
  const auto it = out.find(name);
  if (it == out.end()) throw UsageError(option + " '" + text + "': filter '" + name + "' is not among --filter");
  return it->second;
}

}  // namespace

std::map<std::string, ParamSet> load_parameters(const Registry& registry, const std::vector<std::string>& filters,
                                                const std::vector<std::string>& params_files,
                                                const std::string& params_dir,
                                                const std::vector<std::string>& assignments) {
  std::map<std::string, ParamSet> out;
  for (const auto& f : filters) out.emplace(f, registry.get(f).defaults());
  apply_params_dir(out, params_dir);
  for (const auto& spec : params_files) {
    const auto eq = spec.find('=');
    filter_values(out, "--params", spec, eq).apply_ini_file(spec.substr(eq + 1));
  }
  for (const auto& a : assignments) {
    const auto dot = a.find('.');
    // A --set that does not parse, names no parameter or is outside its bounds: the command line's.
    ParamSet& values = filter_values(out, "--set", a, dot);
    as_usage([&] { values.apply_assignment(a.substr(dot + 1), "--set " + a); });
  }
  for (const auto& [name, params] : out) {
    const std::string msg = registry.get(name).validate(params);
    if (!msg.empty()) throw Error("parameters of '" + name + "': " + msg);
  }
  return out;
}

void FilterOptions::add_to(boost::program_options::options_description& opts, const std::string& calibration_note,
                           const std::string& set_note, const std::string& filter_help) {
  namespace po = boost::program_options;
  opts.add_options()(
      "filter", po::value(&filters)->multitoken(),
      filter_help.empty() ? "filters, NAME[,NAME...] (default: every registered filter)" : filter_help.c_str())(
      "params", po::value(&params)->multitoken(), "NAME=FILE.ini parameters for filter NAME (repeatable)")(
      "params-dir", po::value(&params_dir), "directory of NAME.ini files (what `afckf tune` writes)")(
      "set", po::value(&sets)->multitoken(), ("FILTER.param=value overrides (repeatable)." + set_note).c_str())(
      "calibration", po::value(&calibration)->multitoken(),
      ("calibration INI files (what `afckf identify` writes, or an `afckf simulate` truth file), merged in order (a "
       "constant comes from the last file that has it) and applied before filtering; their omega1_m, omega2_m go to "
       "the filters that take them unless --set/--params/--params-dir give them. " +
       calibration_note)
          .c_str());
}

std::vector<std::string> FilterOptions::names(const Registry& registry) const {
  return resolve_filters(registry, filters);
}

std::map<std::string, ParamSet> FilterOptions::parameters(const Registry& registry,
                                                          const std::vector<std::string>& names) const {
  return load_parameters(registry, names, params, params_dir, sets);
}

std::string describe_parameters(const FilterInfo& info, const ParamSet& values, const Trial& trial) {
  const ParamSet resolved = info.resolve(values, trial.sensor);
  std::string out = info.name + " on " + trial.name + ":\n";
  for (const ParamSpec& spec : resolved.schema()) {
    const ParamOrigin& origin = resolved.origin(spec.name);
    out += "  " + spec.name + " = " + spec.format(resolved.get(spec.name)) + "  (" + to_string(origin.source) +
           (origin.where.empty() ? "" : ": " + origin.where) + ")\n";
  }
  return out;
}

std::string describe_parameter_origins(const std::map<std::string, ParamSet>& params,
                                       const std::vector<std::string>& names) {
  std::vector<std::string> filters;
  for (const std::string& name : names) {
    const ParamSet& values = params.at(name);
    std::vector<std::string> changed;
    for (const ParamSpec& spec : values.schema()) {
      const ParamOrigin& origin = values.origin(spec.name);
      if (origin.source == ParamSource::kDefault) continue;
      changed.push_back(spec.name + " = " + spec.format(values.get(spec.name)) + " (" + to_string(origin.source) +
                        (origin.where.empty() ? "" : " " + origin.where) + ")");
    }
    if (!changed.empty()) filters.push_back(name + ": defaults but " + join(changed, ", "));
  }
  return filters.empty() ? "" : join(filters, "; ");
}

std::string FilterOptions::calibration_list() const { return join(calibration, ", "); }

namespace {

/// The calibration files merged in order (a constant comes from the last file that has it).
Calibration merge_calibration_files(const std::vector<std::string>& paths, std::ostream& log) {
  Calibration calibration;
  for (const auto& path : paths) {
    const Calibration file = read_calibration_ini(path);
    log << "calibration " << path << ":" << (file.gyro ? " gyro" : "") << (file.acc ? " acc" : "")
        << (file.mag ? " mag" : "") << (file.omega1_m || file.omega2_m ? " omega1/omega2" : "")
        << (file.empty() ? " (no calibration constants)" : "")
        << (&path != &paths.front() ? " (over the files before it)" : "") << "\n";
    if (!file.ignored_keys.empty())
      log << "  (" << file.ignored_keys.size() << (file.ignored_keys.size() == 1 ? " key" : " keys")
          << " ignored, not calibration constants: " << describe_ignored_keys(file.ignored_keys) << ")\n";
    merge_calibration(calibration, file);
  }
  return calibration;
}

}  // namespace

Calibration load_calibration_option(const std::vector<std::string>& paths, const Registry& registry,
                                    std::map<std::string, ParamSet>& params, std::ostream& log) {
  const Calibration calibration = merge_calibration_files(paths, log);
  const std::string source = paths.size() == 1 ? paths.front() : "the calibration files " + join(paths, ", ");
  for (auto& [filter, values] : params) {
    const FilterInfo& info = registry.get(filter);
    // The constants each filter declares it takes from a calibration (FilterInput), where
    // no parameter file or --set gave them.
    for (const std::string& name : info.apply_calibration(values, calibration, source))
      log << "  " << filter << "." << name << " = " << format_exact(values.get(name)) << " from the calibration\n";
    for (const FilterInput& input : info.inputs) {
      if (!from_calibration(input.quantity) || !calibration_quantity(calibration, input.quantity)) continue;
      const ParamOrigin& origin = values.origin(input.param);
      if (origin.source != ParamSource::kCalibration)
        log << "  " << filter << "." << input.param << " given by " << to_string(origin.source)
            << (origin.where.empty() ? "" : " (" + origin.where + ")") << ": kept "
            << format_exact(values.get(input.param)) << "\n";
    }
    const std::string msg = info.validate(values);
    if (!msg.empty()) throw Error(source + ": parameters of '" + filter + "' after the calibration: " + msg);
  }
  return calibration;
}

void apply_calibration_option(const FilterOptions& given, const Registry& registry, std::vector<Trial>& trials,
                              std::map<std::string, ParamSet>& params, std::ostream& log) {
  apply_calibration_option(given, registry, std::vector<std::vector<Trial>*>{&trials}, params, log);
}

void apply_calibration_option(const FilterOptions& given, const Registry& registry,
                              const std::vector<std::vector<Trial>*>& trial_lists,
                              std::map<std::string, ParamSet>& params, std::ostream& log) {
  if (given.calibration.empty()) return;
  const Calibration calibration = load_calibration_option(given.calibration, registry, params, log);
  std::size_t count = 0;
  for (std::vector<Trial>* trials : trial_lists) {
    for (auto& t : *trials) apply_calibration(t, calibration);
    count += trials->size();
  }
  log << "  applied to " << count << " trial(s)\n";
}

std::string expand_placeholder(const std::string& pattern, const std::string& placeholder, const std::string& value) {
  std::string out = pattern;
  for (std::size_t at; (at = out.find(placeholder)) != std::string::npos;) out.replace(at, placeholder.size(), value);
  return out;
}

const MetricField& metric_field(const std::string& name) {
  const MetricField* field = find_metric_field(name);
  if (field == nullptr) throw std::logic_error("no metric '" + name + "' among metric_fields()");
  return *field;
}

std::string fixed(double v, int digits) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", digits, v);
  return buf;
}

std::string table_number(double v, int digits) { return std::isnan(v) ? std::string("failed") : fixed(v, digits); }

std::string format_eval_markdown(const std::vector<EvalRow>& rows) {
  std::ostringstream os;
  os << "| trial | filter | samples | roll RMS° | pitch RMS° | yaw RMS° | total RMSE° | heading RMSE° | "
        "inclination RMSE° |\n";
  os << "|---|---|---:|---:|---:|---:|---:|---:|---:|\n";
  for (const auto& r : rows) {
    const auto& m = r.metrics;
    os << "| " << r.trial << " | " << r.filter << " | " << m.samples << " | ";
    // A failed run has no numbers (metrics.hpp): the row says so across the metric columns.
    if (m.failed()) {
      os << failure_text(m) << " | – | – | – | – | – |\n";
      continue;
    }
    if (!r.scored) {
      os << "no ground truth: not scored | – | – | – | – | – |\n";
      continue;
    }
    os << fixed(m.euler_rms_deg.roll, 3) << " | " << fixed(m.euler_rms_deg.pitch, 3) << " | "
       << fixed(m.euler_rms_deg.yaw, 3) << " | " << fixed(m.total_rmse_deg, 3) << " | " << fixed(m.heading_rmse_deg, 3)
       << " | " << fixed(m.inclination_rmse_deg, 3) << " |\n";
  }
  // Per-filter means over trials, when more than one trial.
  std::vector<std::string> filters;
  for (const auto& r : rows)
    if (std::find(filters.begin(), filters.end(), r.filter) == filters.end()) filters.push_back(r.filter);
  if (rows.size() > filters.size()) {
    os << "\n| mean over trials | filter | trials | roll RMS° | pitch RMS° | yaw RMS° | total RMSE° | heading RMSE° | "
          "inclination RMSE° |\n";
    os << "|---|---|---:|---:|---:|---:|---:|---:|---:|\n";
    for (const auto& f : filters) {
      double s[6] = {0, 0, 0, 0, 0, 0};
      int n = 0, failed = 0;
      for (const auto& r : rows) {
        if (r.filter != f || (!r.scored && !r.metrics.failed())) continue;  // no_truth: no numbers to average
        const auto& m = r.metrics;
        const double v[6] = {m.euler_rms_deg.roll, m.euler_rms_deg.pitch, m.euler_rms_deg.yaw,
                             m.total_rmse_deg,     m.heading_rmse_deg,    m.inclination_rmse_deg};
        for (int k = 0; k < 6; ++k) s[k] += v[k];
        ++n;
        failed += m.failed() ? 1 : 0;
      }
      os << "| mean | " << f << " | " << n;
      // A mean over a failed run is no mean: it would hide the failure (or be NaN).
      if (n == 0) os << " | no trial with ground truth | – | – | – | – | –";
      else if (failed > 0) os << " | failed (" << failed << " of " << n << " trials) | – | – | – | – | –";
      else
        for (int k = 0; k < 6; ++k) os << " | " << fixed(s[k] / n, 3);
      os << " |\n";
    }
  }
  return os.str();
}

std::string format_eval_csv(const std::vector<EvalRow>& rows) {
  std::ostringstream os;
  os << "trial,filter,status,samples,failed_samples";
  for (const MetricField& f : metric_fields()) os << "," << f.name;
  os << "\n";
  for (const auto& r : rows) {
    const auto& m = r.metrics;
    os << r.trial << "," << r.filter << "," << eval_row_status(r) << "," << m.samples << "," << m.failed_samples;
    // A failed or unscored run's metric cells are empty, as in the sweep's filter_failed rows.
    for (const MetricField& f : metric_fields())
      os << "," << (m.failed() || !r.scored ? std::string() : format_exact(f.value(m)));
    os << "\n";
  }
  return os.str();
}

std::string eval_row_status(const EvalRow& row) {
  return !row.scored && !row.metrics.failed() ? "no_truth" : metrics_status(row.metrics);
}

nlohmann::ordered_json metrics_json(const ErrorMetrics& m) {
  using Json = nlohmann::ordered_json;
  // The keys are the CSV's columns (metric_fields); a failed run's metrics are NaN, which
  // nlohmann writes as null.
  Json out{{"status", metrics_status(m)}, {"samples", m.samples}, {"failed_samples", m.failed_samples}};
  for (const MetricField& f : metric_fields()) out[f.name] = f.value(m);
  return out;
}

std::string format_eval_json(const std::vector<EvalRow>& rows, const RunMetadata& meta,
                             const nlohmann::ordered_json* comparison) {
  using Json = nlohmann::ordered_json;
  Json results = Json::array();
  for (const auto& r : rows) {
    Json row{{"trial", r.trial}, {"filter", r.filter}};
    const Json metrics = metrics_json(r.metrics);
    for (const auto& [key, value] : metrics.items()) row[key] = value;
    row["status"] = eval_row_status(r);  // no_truth is the row's, not the metrics'.
    results.push_back(std::move(row));
  }
  Json doc{{"results", std::move(results)}};
  if (comparison != nullptr) doc["comparison"] = *comparison;
  return json_text(with_metadata(meta, doc));
}

std::string json_text(const nlohmann::ordered_json& value) {
  // Names come from files and the command line: bytes that are not UTF-8 become U+FFFD
  // instead of failing the whole report.
  return value.dump(-1, ' ', false, nlohmann::ordered_json::error_handler_t::replace) + "\n";
}

}  // namespace afckf::cli
