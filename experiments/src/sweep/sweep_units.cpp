// A sweep's units (sweep.hpp): one simulated flight, every filter evaluated on it, and the
// rows of results.csv they give, written and read back.
#include <cmath>
#include <limits>
#include <optional>

#include "afckf/core/error.hpp"
#include "afckf/core/evaluation.hpp"
#include "afckf/core/metrics.hpp"
#include "afckf/core/text.hpp"
#include "afckf/sim/simulator.hpp"
#include "common/cli_common.hpp"
#include "sweep/sweep.hpp"
#include "sweep/sweep_detail.hpp"

namespace afckf::cli {

using sweep_detail::short_text;
using sweep_detail::split_on;

// ---- Running ----------------------------------------------------------------------------------

std::string sweep_csv_header(const SweepDefinition& definition) {
  std::string h = "point";
  for (const SweepAxis& a : definition.axes) h += "," + a.key;
  h += ",seed,filter,status,samples";
  for (const std::string& m : sweep_metric_names()) h += "," + m;
  return h + ",mean_yaw_rate_rad_s\n";
}

namespace {

std::string row_text(const SweepDefinition& definition, const std::vector<std::string>& point, std::size_t unit,
                     const SweepRow& row) {
  const std::size_t seeds = definition.seeds.size();
  std::string t = std::to_string(unit / seeds);
  auto cell = [&t](const std::string& text) {
    t.push_back(',');
    t.append(text);
  };
  for (const std::string& v : point) cell(v);
  cell(std::to_string(definition.seeds[unit % seeds]));
  cell(row.filter);
  cell(row.status);
  cell(row.status != "no_flight" ? std::to_string(row.samples) : std::string());
  for (std::size_t m = 0; m < sweep_metric_names().size(); ++m)
    cell(row.metrics.empty() ? std::string() : format_exact(row.metrics[m]));
  cell(std::isnan(row.mean_yaw_rate_rad_s) ? std::string() : format_exact(row.mean_yaw_rate_rad_s));
  return t;
}

std::vector<double> metric_values(const ErrorMetrics& m) {
  std::vector<double> values;
  for (const std::string& name : sweep_metric_names()) values.push_back(metric_field(name).value(m));
  return values;
}

}  // namespace

std::vector<SweepRow> run_sweep_unit(const SweepDefinition& definition, const Registry& registry,
                                     const std::vector<std::vector<std::string>>& points, std::size_t unit,
                                     std::string& log) {
  const std::size_t seeds = definition.seeds.size();
  const std::vector<std::string>& point = points[unit / seeds];
  const std::uint64_t seed = definition.seeds[unit % seeds];
  std::vector<std::pair<std::string, std::string>> overrides = definition.sim_settings;
  for (std::size_t a = 0; a < definition.axes.size(); ++a) overrides.emplace_back(definition.axes[a].key, point[a]);
  std::string where = "point " + std::to_string(unit / seeds) + " (";
  for (std::size_t a = 0; a < definition.axes.size(); ++a)
    where += (a ? " " : "") + definition.axes[a].key + "=" + point[a];
  where += ") seed " + std::to_string(seed);

  std::vector<SweepRow> rows;
  std::optional<sim::SimulationOutput> flight;
  try {
    flight = sim::simulate(definition.scenario, seed, overrides);
  } catch (const std::exception& e) {
    log += "afckf sweep: " + where + ": the flight could not be simulated: " + e.what() + "\n";
  }
  if (flight) {
    const double off_path = sim::truth_value(*flight, "max_position_error_m");
    if (!(off_path <= definition.lost_position_error_m)) {
      log += "afckf sweep: " + where + ": the vehicle lost control (" + short_text(off_path, 3) +
             " m off its path): no flight\n";
      flight.reset();
    }
  }
  if (!flight) {
    for (const std::string& f : definition.filters) {
      SweepRow row;
      row.unit = unit;
      row.filter = f;
      row.status = "no_flight";
      row.mean_yaw_rate_rad_s = std::numeric_limits<double>::quiet_NaN();
      row.text = row_text(definition, point, unit, row);
      rows.push_back(std::move(row));
    }
    return rows;
  }
  Trial& trial = flight->trial;
  if (definition.calibration) apply_calibration(trial, *definition.calibration);
  Calibration truth;
  if (definition.truth_inputs) {
    truth.omega1_m = sim::truth_value(*flight, "omega1_m");
    truth.omega2_m = sim::truth_value(*flight, "omega2_m");
  }
  double yaw_rate = std::numeric_limits<double>::quiet_NaN();
  for (const auto& [name, value] : flight->truth_constants)
    if (name == "mean_yaw_rate_rad_s") yaw_rate = value;
  for (const std::string& f : definition.filters) {
    SweepRow row;
    row.unit = unit;
    row.filter = f;
    row.mean_yaw_rate_rad_s = yaw_rate;
    try {
      const FilterInfo& info = registry.get(f);
      ParamSet params = definition.params.at(f);
      if (definition.truth_inputs) info.apply_calibration(params, truth, "the simulator's truth");
      const EvalResult run = evaluate({.filter = info, .params = params, .trial = trial, .init = definition.init});
      row.samples = run.metrics.samples;
      // A failed run (evaluation.hpp) is a filter_failed row with no metrics, not a NaN score.
      if (run.failed()) throw Error(run.failure());
      row.metrics = metric_values(run.metrics);
    } catch (const std::exception& e) {
      row.status = "filter_failed";
      log += "afckf sweep: " + where + ": " + f + " failed: " + e.what() + "\n";
    }
    row.text = row_text(definition, point, unit, row);
    rows.push_back(std::move(row));
  }
  return rows;
}

std::vector<SweepRow> parse_sweep_rows(const SweepDefinition& definition,
                                       const std::vector<std::vector<std::string>>& points,
                                       const std::vector<std::size_t>& units, const std::string& text,
                                       const std::string& where) {
  const std::string header = sweep_csv_header(definition);
  if (text.compare(0, header.size(), header) != 0)
    throw InputError(where + ":1: not the header of this sweep's table (expected '" +
                     excerpt(header.substr(0, header.size() - 1), 200) + "')");
  const std::size_t filters = definition.filters.size();
  const std::size_t metric_count = sweep_metric_names().size();
  std::vector<SweepRow> rows;
  rows.reserve(units.size() * filters);
  std::size_t at = header.size(), line = 1;
  while (at < text.size()) {
    const std::size_t end = text.find('\n', at);
    ++line;
    const std::string here = where + ":" + std::to_string(line);
    if (end == std::string::npos) throw InputError(here + ": the last line has no end (a cut file?)");
    const std::string row_line = text.substr(at, end - at);
    at = end + 1;
    const std::size_t index = rows.size();
    if (index >= units.size() * filters)
      throw InputError(here + ": more rows than the " + std::to_string(units.size() * filters) + " expected");
    SweepRow row;
    row.unit = units[index / filters];
    row.filter = definition.filters[index % filters];
    const std::vector<std::string> cells = split_on(row_line, ',');
    const std::size_t axes = definition.axes.size();
    if (cells.size() != axes + 5 + metric_count + 1)
      throw InputError(here + ": " + std::to_string(cells.size()) + " fields, expected " +
                       std::to_string(axes + 6 + metric_count));
    row.status = cells[axes + 3];
    if (row.status != "ok" && row.status != "no_flight" && row.status != "filter_failed")
      throw InputError(here + ": status '" + excerpt(row.status) + "' is not ok, no_flight or filter_failed");
    if (row.status != "no_flight") {
      const auto n = parse_integer(cells[axes + 4], 0, kLargestExactInteger);
      if (!n) throw InputError(here + ": samples: " + number_error(cells[axes + 4]));
      row.samples = static_cast<std::size_t>(*n);
    }
    if (row.status == "ok")
      for (std::size_t m = 0; m < metric_count; ++m) {
        const auto v = parse_real(cells[axes + 5 + m]);
        if (!v) throw InputError(here + ": " + sweep_metric_names()[m] + ": " + number_error(cells[axes + 5 + m]));
        row.metrics.push_back(*v);
      }
    const std::string& rate = cells.back();
    if (rate.empty()) {
      row.mean_yaw_rate_rad_s = std::numeric_limits<double>::quiet_NaN();
    } else {
      const auto v = parse_real(rate);
      if (!v) throw InputError(here + ": mean_yaw_rate_rad_s: " + number_error(rate));
      row.mean_yaw_rate_rad_s = *v;
    }
    row.text = row_line;
    // Re-formatting the parsed row must give the line back: that checks the point, the
    // axis values, the seed and the filter against the definition in one comparison.
    const std::string expected = row_text(definition, points[row.unit / definition.seeds.size()], row.unit, row);
    if (expected != row_line)
      throw InputError(here + ": the row is not unit " + std::to_string(row.unit) + " (" + row.filter +
                       ") of this sweep; expected '" + excerpt(expected, 120) + "'");
    rows.push_back(std::move(row));
  }
  if (rows.size() != units.size() * filters)
    throw InputError(where + ": " + std::to_string(rows.size()) + " rows, expected " +
                     std::to_string(units.size() * filters));
  return rows;
}

}  // namespace afckf::cli
