// A sweep's definition and its manifest (sweep.hpp): the axes parsed from the command
// line, the points they span, sweep.json written and read back, the report settings and
// the shard.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <numeric>
#include <random>
#include <set>

#include <sys/stat.h>

#include "afckf/core/error.hpp"
#include "afckf/core/io.hpp"
#include "afckf/core/text.hpp"
#include "common/cli_common.hpp"
#include "sweep/sweep.hpp"
#include "sweep/sweep_detail.hpp"

namespace afckf::cli {

namespace sweep_detail {

/// A number as a short text (what the simulator is given, and the table shows).
std::string short_text(double v, int digits) {
  char buffer[64];
  std::snprintf(buffer, sizeof buffer, "%.*g", digits, v);
  return buffer;
}

std::vector<std::string> split_on(const std::string& text, char separator) {
  std::vector<std::string> parts;
  std::size_t start = 0;
  for (std::size_t at; (at = text.find(separator, start)) != std::string::npos; start = at + 1)
    parts.push_back(text.substr(start, at - start));
  parts.push_back(text.substr(start));
  return parts;
}

std::size_t metric_index(const std::string& metric) {
  const auto& names = sweep_metric_names();
  return static_cast<std::size_t>(std::find(names.begin(), names.end(), metric) - names.begin());
}

}  // namespace sweep_detail

using sweep_detail::metric_index;
using sweep_detail::short_text;
using sweep_detail::split_on;

namespace {

using Json = nlohmann::ordered_json;

constexpr std::size_t kMaxAxisValues = 10000;

/// Letters, digits, '_' (and '-' when `dash`): simulator keys, filter and scenario names. A
/// name read from a sweep.json becomes part of file names (figures/map_<filter>.png).
bool plain_name(const std::string& name, bool dash = false) {
  return !name.empty() && name.size() <= 100 && std::all_of(name.begin(), name.end(), [dash](char c) {
    return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '_' || (dash && c == '-');
  });
}

/// A value of a --values list: what the table's cells and the shell can hold unquoted.
bool plain_value(const std::string& value) {
  return !value.empty() && value.find_first_of("\",\n\r\t ") == std::string::npos;
}

/// "KEY=REST" → (KEY, REST); the key is a simulator key's shape (letters, digits, '_').
std::pair<std::string, std::string> split_assignment(const std::string& spec, const char* option) {
  const auto eq = spec.find('=');
  if (eq == std::string::npos) throw Error(std::string(option) + " '" + excerpt(spec) + "': expected KEY=...");
  const std::string key(trim(std::string_view(spec).substr(0, eq)));
  if (!plain_name(key))
    throw Error(std::string(option) + " '" + excerpt(spec) + "': '" + excerpt(key) +
                "' is not a simulator key (afckf simulate --list shows them)");
  return {key, std::string(trim(std::string_view(spec).substr(eq + 1)))};
}

double parse_bound(const std::string& text, const std::string& spec, const char* what) {
  const auto v = parse_real(text);
  if (!v) throw Error("--grid '" + excerpt(spec) + "': " + what + ": " + number_error(text));
  return *v;
}

const char* init_name(InitMode mode) { return mode == InitMode::kTruth ? "truth" : "first"; }

}  // namespace

// ---- Axes and points ------------------------------------------------------------------------

SweepAxis parse_grid_axis(const std::string& spec, bool sampled) {
  const auto [key, rest] = split_assignment(spec, "--grid");
  const std::vector<std::string> parts = split_on(rest, ':');
  SweepAxis axis;
  axis.key = key;
  axis.range = true;
  if (sampled ? parts.size() != 2 : parts.size() != 3)
    throw Error("--grid '" + excerpt(spec) + "': expected " +
                (sampled ? "KEY=LO:HI (with --lhs the sample size is --lhs N)" : "KEY=LO:HI:N"));
  axis.lo = parse_bound(parts[0], spec, "LO");
  axis.hi = parse_bound(parts[1], spec, "HI");
  if (!std::isfinite(axis.hi - axis.lo)) throw Error("--grid '" + excerpt(spec) + "': HI - LO is not finite");
  if (sampled) {
    if (!(axis.lo < axis.hi)) throw Error("--grid '" + excerpt(spec) + "': LO must be below HI");
    return axis;
  }
  const auto n = parse_integer(parts[2], 1, static_cast<std::int64_t>(kMaxAxisValues));
  if (!n) throw Error("--grid '" + excerpt(spec) + "': N must be a whole number from 1 to 10000");
  axis.count = static_cast<std::size_t>(*n);
  if (axis.count == 1 ? axis.lo != axis.hi : !(axis.lo < axis.hi))
    throw Error("--grid '" + excerpt(spec) + "': LO must be below HI (or equal to it with N = 1)");
  for (std::size_t i = 0; i < axis.count; ++i) {
    // The last value is HI itself, not LO plus a rounded sum of steps.
    const double v = i + 1 == axis.count && axis.count > 1
                         ? axis.hi
                         : axis.lo + (axis.hi - axis.lo) * static_cast<double>(i) /
                                         static_cast<double>(std::max<std::size_t>(axis.count - 1, 1));
    axis.values.push_back(short_text(v, 10));
  }
  return axis;
}

SweepAxis parse_values_axis(const std::string& spec) {
  const auto [key, rest] = split_assignment(spec, "--values");
  SweepAxis axis;
  axis.key = key;
  for (const std::string& item : split_on(rest, ',')) {
    const std::string value(trim(item));
    if (value.empty()) throw Error("--values '" + excerpt(spec) + "': an empty value");
    if (!plain_value(value))
      throw Error("--values '" + excerpt(spec) + "': '" + excerpt(value) + "' holds a quote or white space");
    if (std::find(axis.values.begin(), axis.values.end(), value) != axis.values.end())
      throw Error("--values '" + excerpt(spec) + "': '" + excerpt(value) + "' is given twice");
    axis.values.push_back(value);
    if (!parse_real(value)) axis.numeric = false;
  }
  if (axis.values.size() > kMaxAxisValues) throw Error("--values '" + excerpt(spec) + "': more than 10000 values");
  return axis;
}

std::size_t SweepDefinition::point_count() const {
  const std::size_t cap = kMaxSweepFlights + 1;
  std::size_t n = lhs_samples > 0 ? lhs_samples : 1;
  for (const SweepAxis& axis : axes)
    if (lhs_samples == 0 || !axis.range) {
      if (axis.values.empty()) return 0;
      n = n > cap / axis.values.size() ? cap : std::min(cap, n * axis.values.size());
    }
  return n;
}

std::size_t SweepDefinition::unit_count() const {
  const std::size_t cap = kMaxSweepFlights + 1, n = point_count();
  if (seeds.empty()) return 0;
  return n > cap / seeds.size() ? cap : std::min(cap, n * seeds.size());
}

std::vector<std::vector<std::string>> SweepDefinition::points() const {
  // Latin hypercube: per range axis a random permutation of the n strata and a uniform
  // position inside each, from one std::mt19937_64 (whose output the standard fixes; the
  // transforms are written out so every library gives the same points).
  std::vector<std::vector<std::string>> sampled;  // [axis][sample], range axes only
  if (lhs_samples > 0) {
    std::mt19937_64 engine(lhs_seed);
    for (const SweepAxis& axis : axes) {
      std::vector<std::string> column;
      if (axis.range) {
        std::vector<std::size_t> strata(lhs_samples);
        std::iota(strata.begin(), strata.end(), std::size_t{0});
        for (std::size_t i = lhs_samples - 1; i > 0; --i) std::swap(strata[i], strata[engine() % (i + 1)]);
        for (std::size_t i = 0; i < lhs_samples; ++i) {
          const double u = static_cast<double>(engine() >> 11) * 0x1p-53;
          const double v =
              axis.lo + (axis.hi - axis.lo) * (static_cast<double>(strata[i]) + u) / static_cast<double>(lhs_samples);
          column.push_back(short_text(v, 6));
        }
      }
      sampled.push_back(std::move(column));
    }
  }
  // The grid of the listed values (all axes without sampling), last axis fastest.
  std::vector<std::size_t> listed;
  for (std::size_t a = 0; a < axes.size(); ++a)
    if (lhs_samples == 0 || !axes[a].range) listed.push_back(a);
  std::size_t combinations = 1;
  for (std::size_t a : listed) combinations *= axes[a].values.size();
  std::vector<std::vector<std::string>> out;
  const std::size_t samples = lhs_samples > 0 ? lhs_samples : 1;
  out.reserve(samples * combinations);
  for (std::size_t s = 0; s < samples; ++s)
    for (std::size_t c = 0; c < combinations; ++c) {
      std::vector<std::string> point(axes.size());
      std::size_t rest = c;
      for (auto it = listed.rbegin(); it != listed.rend(); ++it) {
        const auto& values = axes[*it].values;
        point[*it] = values[rest % values.size()];
        rest /= values.size();
      }
      for (std::size_t a = 0; a < axes.size(); ++a)
        if (lhs_samples > 0 && axes[a].range) point[a] = sampled[a][s];
      out.push_back(std::move(point));
    }
  return out;
}

void SweepDefinition::record() {
  parameters_record = Json::object();
  for (const std::string& f : filters) {
    Json values = Json::object();
    const ParamSet& set = params.at(f);
    for (const ParamSpec& spec : set.schema()) values[spec.name] = spec.format(set.get(spec.name));
    parameters_record[f] = std::move(values);
  }
  calibration_record = calibration ? Json(format_calibration_ini(*calibration)) : Json(nullptr);
}

Json SweepDefinition::to_json() const {
  Json axes_json = Json::array();
  for (const SweepAxis& a : axes) {
    Json j{{"key", a.key}};
    if (a.range && lhs_samples > 0) j["range"] = Json::array({a.lo, a.hi});
    else j["values"] = a.values;
    axes_json.push_back(std::move(j));
  }
  Json settings = Json::array();
  for (const auto& [k, v] : sim_settings) settings.push_back(Json::array({k, v}));
  return Json{{"scenario", scenario},
              {"axes", std::move(axes_json)},
              {"sampling", lhs_samples > 0 ? Json{{"lhs_samples", lhs_samples}, {"lhs_seed", lhs_seed}} : Json("grid")},
              {"seeds", seeds},
              {"sim_settings", std::move(settings)},
              {"filters", filters},
              {"filter_parameters", parameters_record},
              {"calibration", calibration_record},
              {"truth_inputs", truth_inputs},
              {"lost_position_error_m", lost_position_error_m},
              {"init", init_name(init)}};
}

SweepDefinition SweepDefinition::from_json(const Json& j, const std::string& where) {
  SweepDefinition d;
  std::string member;
  try {
    member = "scenario";
    d.scenario = j.at("scenario").get<std::string>();
    if (!plain_name(d.scenario, /*dash=*/true)) throw std::out_of_range("scenario");
    member = "axes";
    std::set<std::string> keys;
    for (const Json& a : j.at("axes")) {
      SweepAxis axis;
      axis.key = a.at("key").get<std::string>();
      if (!plain_name(axis.key) || !keys.insert(axis.key).second) throw std::out_of_range("key");
      if (a.contains("range")) {
        axis.range = true;
        axis.lo = a.at("range").at(0).get<double>();
        axis.hi = a.at("range").at(1).get<double>();
        if (!(axis.lo < axis.hi) || !std::isfinite(axis.hi - axis.lo)) throw std::out_of_range("range");
      } else {
        axis.values = a.at("values").get<std::vector<std::string>>();
        if (axis.values.empty() || axis.values.size() > kMaxAxisValues) throw std::out_of_range("values");
        const std::set<std::string> distinct(axis.values.begin(), axis.values.end());
        if (distinct.size() != axis.values.size()) throw std::out_of_range("values");
        for (const std::string& v : axis.values) {
          if (!plain_value(v)) throw std::out_of_range("values");
          if (!parse_real(v)) axis.numeric = false;
        }
      }
      d.axes.push_back(std::move(axis));
    }
    if (d.axes.empty()) throw std::out_of_range("axes");
    member = "sampling";
    const Json& sampling = j.at("sampling");
    if (sampling.is_object()) {
      d.lhs_samples = sampling.at("lhs_samples").get<std::size_t>();
      d.lhs_seed = sampling.at("lhs_seed").get<std::uint64_t>();
      if (d.lhs_samples == 0 || d.lhs_samples > kMaxAxisValues) throw std::out_of_range("lhs_samples");
    } else if (sampling.get<std::string>() != "grid") {
      throw std::out_of_range("sampling");
    }
    for (const SweepAxis& axis : d.axes)
      if (axis.range && d.lhs_samples == 0) throw std::out_of_range("axes");
    member = "seeds";
    d.seeds = j.at("seeds").get<std::vector<std::uint64_t>>();
    if (d.seeds.empty()) throw std::out_of_range("seeds");
    member = "sim_settings";
    for (const Json& kv : j.at("sim_settings"))
      d.sim_settings.emplace_back(kv.at(0).get<std::string>(), kv.at(1).get<std::string>());
    member = "filters";
    d.filters = j.at("filters").get<std::vector<std::string>>();
    const std::set<std::string> distinct(d.filters.begin(), d.filters.end());
    if (d.filters.empty() || distinct.size() != d.filters.size() ||
        !std::all_of(d.filters.begin(), d.filters.end(), [](const std::string& f) { return plain_name(f); }))
      throw std::out_of_range("filters");
    member = "filter_parameters";
    d.parameters_record = j.at("filter_parameters");
    member = "calibration";
    d.calibration_record = j.at("calibration");
    member = "truth_inputs";
    d.truth_inputs = j.at("truth_inputs").get<bool>();
    member = "lost_position_error_m";
    d.lost_position_error_m = j.at("lost_position_error_m").get<double>();
    member = "init";
    d.init = parse_init_mode(j.at("init").get<std::string>());
  } catch (const std::exception&) {
    throw InputError(where + ": definition member '" + member + "' is missing or malformed");
  }
  if (d.unit_count() > kMaxSweepFlights) throw InputError(where + ": more than 10^7 flights");
  return d;
}

SweepManifest read_sweep_manifest(const std::string& folder, bool own) {
  const std::string path = (std::filesystem::path(folder) / "sweep.json").string();
  struct stat st {};
  if (::lstat(path.c_str(), &st) != 0)
    throw InputError(folder + ": no sweep.json: not a folder written by afckf sweep");
  // A resume reads its own manifest back (and rewrites it): no input of the run, and only a
  // file of its own, not a link planted in its place.
  if (own && !S_ISREG(st.st_mode)) throw InputError(path + ": not a regular file");
  const std::string text = read_file(path, kMaxTextFileBytes, own ? ReadAs::kOwnState : ReadAs::kInput);
  return parse_sweep_manifest(text, path);
}

SweepManifest parse_sweep_manifest(const std::string& text, const std::string& where) {
  Json j;
  try {
    j = Json::parse(text);
  } catch (const std::exception& e) {
    throw InputError(where + ": not JSON: " + e.what());
  }
  if (!j.is_object() || !j.contains("format") || j["format"] != "afckf-sweep 1")
    throw InputError(where + ": not an afckf sweep manifest (format 'afckf-sweep 1')");
  SweepManifest m;
  if (!j.contains("definition") || !j["definition"].is_object())
    throw InputError(where + ": member 'definition' is missing");
  m.definition_json = j["definition"];
  m.definition = SweepDefinition::from_json(m.definition_json, where);
  const bool has_metadata = j.contains("metadata") && j["metadata"].is_object() && j["metadata"].contains("parameters");
  m.parameters = has_metadata ? j["metadata"]["parameters"] : m.definition.parameters_record;
  try {
    if (!j.at("shard").is_null())
      m.shard = SweepShard{j["shard"].at("index").get<std::size_t>(), j["shard"].at("count").get<std::size_t>()};
    const Json& r = j.at("report");
    m.report.metric = r.at("metric").get<std::string>();
    m.report.stat = r.at("stat").get<std::string>();
    m.report.fail_deg = r.at("fail_deg").get<double>();
  } catch (const std::exception&) {
    throw InputError(where + ": member 'shard' or 'report' is malformed");
  }
  if (m.shard && (m.shard->index < 1 || m.shard->index > m.shard->count))
    throw InputError(where + ": shard index " + std::to_string(m.shard->index) + " is not in 1.." +
                     std::to_string(m.shard->count));
  if (const std::string problem = m.report.validate(); !problem.empty())
    throw InputError(where + ": report: " + problem);
  return m;
}

std::string sweep_unit_file(std::size_t unit) {
  char name[32];
  std::snprintf(name, sizeof name, "u%08zu.csv", unit);
  return name;
}

std::string SweepReport::validate() const {
  if (metric_index(metric) == sweep_metric_names().size())
    return "--metric '" + excerpt(metric) + "' is not one of " + join(sweep_metric_names(), ", ");
  if (stat != "median" && stat != "mean" && stat != "max")
    return "--stat '" + excerpt(stat) + "' is not one of median, mean, max";
  if (!(fail_deg > 0.0 && fail_deg <= 180.0)) return "--fail-deg must be in (0, 180]";
  return "";
}

Json SweepReport::to_json() const { return Json{{"metric", metric}, {"stat", stat}, {"fail_deg", fail_deg}}; }

const std::vector<std::string>& sweep_metric_names() {
  // The metrics in degrees, in metric_fields() order; the variances (deg²) spread no error
  // a failure map could show.
  static const std::vector<std::string> names = [] {
    std::vector<std::string> out;
    for (const MetricField& f : metric_fields())
      if (std::string(f.unit) == "deg") out.emplace_back(f.name);
    return out;
  }();
  return names;
}

SweepShard parse_shard(const std::string& text) {
  const auto slash = text.find('/');
  const auto k = slash == std::string::npos ? std::nullopt : parse_integer(text.substr(0, slash), 1, 100000);
  const auto n = slash == std::string::npos ? std::nullopt : parse_integer(text.substr(slash + 1), 1, 100000);
  if (!k || !n || *k > *n) throw Error("--shard '" + excerpt(text) + "': expected K/N with 1 <= K <= N <= 100000");
  return SweepShard{static_cast<std::size_t>(*k), static_cast<std::size_t>(*n)};
}

std::string sweep_manifest(const SweepDefinition& definition, const std::optional<SweepShard>& shard,
                           const SweepReport& report, const RunMetadata& meta) {
  return with_metadata(meta,
                       Json{{"format", "afckf-sweep 1"},
                            {"definition", definition.to_json()},
                            {"shard", shard ? Json{{"index", shard->index}, {"count", shard->count}} : Json(nullptr)},
                            {"report", report.to_json()}})
             .dump(2) +
         "\n";
}

std::string first_difference(const Json& a, const Json& b) {
  for (const auto& [key, value] : a.items())
    if (!b.contains(key) || b.at(key) != value) return key;
  for (const auto& [key, value] : b.items())
    if (!a.contains(key)) return key;
  return "";
}

}  // namespace afckf::cli
