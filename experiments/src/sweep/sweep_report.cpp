// A complete sweep's report (sweep.hpp): statistics over seeds per point, where each filter
// breaks (breaks_at.csv, summary.md), results.json and the figures.
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <limits>
#include <numeric>
#include <ostream>
#include <sstream>

#include "afckf/core/error.hpp"
#include "afckf/core/io.hpp"
#include "afckf/core/output.hpp"
#include "afckf/core/text.hpp"
#include "common/cli_common.hpp"
#include "afckf/sim/simulator.hpp"
#include "common/plot.hpp"
#include "sweep/sweep.hpp"
#include "sweep/sweep_detail.hpp"

namespace afckf::cli {

namespace {

using Json = nlohmann::ordered_json;
using sweep_detail::metric_index;

/// Statistics of one filter at one point over the seeds that flew.
struct PointStats {
  std::size_t flown = 0;   ///< seeds whose flight was simulated
  std::size_t failed = 0;  ///< of those, where the metric exceeds the threshold or the filter threw
  double median = std::numeric_limits<double>::quiet_NaN();
  double mean = std::numeric_limits<double>::quiet_NaN();
  double min = std::numeric_limits<double>::quiet_NaN();
  double max = std::numeric_limits<double>::quiet_NaN();
  double stat(const std::string& name) const { return name == "mean" ? mean : name == "max" ? max : median; }
};

/// A statistic as points.csv shows it: exact, "inf" (a filter threw), or empty (no flight).
std::string stat_text(double v) {
  if (std::isnan(v)) return "";
  if (std::isinf(v)) return "inf";
  return format_exact(v);
}

Json stat_json(double v) { return std::isfinite(v) ? Json(v) : Json(nullptr); }

struct ReportData {
  std::vector<std::vector<std::string>> points;
  /// stats[point][filter]
  std::vector<std::vector<PointStats>> stats;
  /// Per point: the mean over its flights of their mean yaw rate (NaN when none has one).
  std::vector<double> yaw_rate;
};

ReportData gather(const SweepDefinition& d, const SweepReport& report, const std::vector<SweepRow>& rows) {
  ReportData data;
  data.points = d.points();
  const std::size_t filters = d.filters.size(), seeds = d.seeds.size();
  const std::size_t metric = metric_index(report.metric);
  data.stats.assign(data.points.size(), std::vector<PointStats>(filters));
  for (std::size_t p = 0; p < data.points.size(); ++p) {
    double sum = 0.0;
    std::size_t n = 0;
    for (std::size_t k = 0; k < seeds && filters > 0; ++k) {
      const double rate = rows[(p * seeds + k) * filters].mean_yaw_rate_rad_s;
      if (std::isfinite(rate)) sum += rate, ++n;
    }
    data.yaw_rate.push_back(n ? sum / static_cast<double>(n) : std::numeric_limits<double>::quiet_NaN());
  }
  for (std::size_t p = 0; p < data.points.size(); ++p)
    for (std::size_t f = 0; f < filters; ++f) {
      std::vector<double> values;
      PointStats& s = data.stats[p][f];
      for (std::size_t k = 0; k < seeds; ++k) {
        const SweepRow& row = rows[(p * seeds + k) * filters + f];
        if (row.status == "no_flight") continue;
        ++s.flown;
        // A filter that threw is broken there: +∞ for the statistics.
        const double v = row.status == "ok" ? row.metrics[metric] : std::numeric_limits<double>::infinity();
        if (v > report.fail_deg) ++s.failed;
        values.push_back(v);
      }
      if (values.empty()) continue;
      std::sort(values.begin(), values.end());
      const std::size_t n = values.size();
      s.median = n % 2 ? values[n / 2] : 0.5 * (values[n / 2 - 1] + values[n / 2]);
      double sum = 0.0;
      for (double v : values) sum += v;
      s.mean = sum / static_cast<double>(n);
      s.min = values.front();
      s.max = values.back();
    }
  return data;
}

/// Position of a point's value on an axis, for ordering: its index among the axis's values
/// (a grid ascends; a list is taken in the order given, benign to severe), or, for a sampled
/// range, the number.
double axis_position(const SweepAxis& axis, const std::string& value) {
  if (axis.values.empty()) return *parse_real(value);
  return static_cast<double>(std::find(axis.values.begin(), axis.values.end(), value) - axis.values.begin());
}

/// Where a filter breaks along one axis (breaks_at.csv).
struct BreakPoint {
  std::string last_ok_alone, first_fail_alone;  ///< the other axes at their first value ("" when none)
  std::string first_fail_anywhere;              ///< lowest value failing at some value of the others
  std::size_t failed_points = 0, evaluated_points = 0;
};

BreakPoint find_break(const SweepDefinition& d, const SweepReport& report, const ReportData& data, std::size_t axis,
                      std::size_t filter) {
  BreakPoint b;
  const SweepAxis& ax = d.axes[axis];
  std::vector<std::pair<double, std::size_t>> alone;  // (position, point) with the others at their first value
  double anywhere = std::numeric_limits<double>::infinity();
  for (std::size_t p = 0; p < data.points.size(); ++p) {
    const double v = data.stats[p][filter].stat(report.stat);
    if (std::isnan(v)) continue;
    ++b.evaluated_points;
    const bool fails = v > report.fail_deg;
    const double position = axis_position(ax, data.points[p][axis]);
    if (fails) {
      ++b.failed_points;
      if (position < anywhere) {
        anywhere = position;
        b.first_fail_anywhere = data.points[p][axis];
      }
    }
    bool others_first = true;
    for (std::size_t a = 0; a < d.axes.size(); ++a)
      if (a != axis && (d.axes[a].values.empty() || data.points[p][a] != d.axes[a].values.front()))
        others_first = false;
    if (others_first) alone.emplace_back(position, p);
  }
  std::sort(alone.begin(), alone.end());
  for (const auto& [position, p] : alone) {
    if (data.stats[p][filter].stat(report.stat) > report.fail_deg) {
      b.first_fail_alone = data.points[p][axis];
      break;
    }
    b.last_ok_alone = data.points[p][axis];
  }
  return b;
}

std::string results_json(const SweepDefinition& d, const std::vector<SweepRow>& rows,
                         const std::vector<std::vector<std::string>>& points, const RunMetadata& meta) {
  Json out = Json::array();
  const std::size_t seeds = d.seeds.size();
  for (const SweepRow& row : rows) {
    const auto& point = points[row.unit / seeds];
    Json values = Json::object();
    for (std::size_t a = 0; a < d.axes.size(); ++a)
      values[d.axes[a].key] = d.axes[a].numeric ? Json(*parse_real(point[a])) : Json(point[a]);
    Json j{{"point", row.unit / seeds},
           {"values", std::move(values)},
           {"seed", d.seeds[row.unit % seeds]},
           {"filter", row.filter},
           {"status", row.status}};
    if (row.status != "no_flight") j["samples"] = row.samples;
    for (std::size_t m = 0; m < sweep_metric_names().size(); ++m)
      j[sweep_metric_names()[m]] = row.metrics.empty() ? Json(nullptr) : Json(row.metrics[m]);
    j["mean_yaw_rate_rad_s"] = stat_json(row.mean_yaw_rate_rad_s);
    out.push_back(std::move(j));
  }
  return json_text(with_metadata(meta, Json{{"sweep", d.to_json()}, {"results", std::move(out)}}));
}

std::string points_csv(const SweepDefinition& d, const SweepReport& report, const ReportData& data) {
  std::string out = "point";
  for (const SweepAxis& a : d.axes) out += "," + a.key;
  out += ",filter,metric,flights,median,mean,min,max,failed_flights\n";
  for (std::size_t p = 0; p < data.points.size(); ++p)
    for (std::size_t f = 0; f < d.filters.size(); ++f) {
      const PointStats& s = data.stats[p][f];
      out += std::to_string(p);
      for (const std::string& v : data.points[p]) out += "," + v;
      out += "," + d.filters[f] + "," + report.metric + "," + std::to_string(s.flown) + "," + stat_text(s.median) +
             "," + stat_text(s.mean) + "," + stat_text(s.min) + "," + stat_text(s.max) + "," +
             std::to_string(s.failed) + "\n";
    }
  return out;
}

std::string breaks_csv(const SweepDefinition& d, const SweepReport& report, const ReportData& data) {
  std::string out =
      "filter,axis,metric,stat,fail_deg,last_ok_alone,first_fail_alone,first_fail_anywhere,failed_points,points\n";
  for (std::size_t f = 0; f < d.filters.size(); ++f)
    for (std::size_t a = 0; a < d.axes.size(); ++a) {
      const BreakPoint b = find_break(d, report, data, a, f);
      out += d.filters[f] + "," + d.axes[a].key + "," + report.metric + "," + report.stat + "," +
             format_exact(report.fail_deg) + "," + b.last_ok_alone + "," + b.first_fail_alone + "," +
             b.first_fail_anywhere + "," + std::to_string(b.failed_points) + "," + std::to_string(b.evaluated_points) +
             "\n";
    }
  return out;
}

/// The axes whose value varies over the points: the ones a figure can show.
std::vector<std::size_t> varying_axes(const SweepDefinition& d) {
  std::vector<std::size_t> out;
  for (std::size_t a = 0; a < d.axes.size(); ++a)
    if ((d.axes[a].range && d.lhs_samples > 0) || d.axes[a].values.size() > 1) out.push_back(a);
  return out;
}

/// Lowest colour of the maps: a power of ten at or below the smallest statistic (≥ 0.01°).
double colour_floor(const ReportData& data, const SweepReport& report) {
  double lowest = 1.0;
  for (const auto& per_filter : data.stats)
    for (const PointStats& s : per_filter) {
      const double v = s.stat(report.stat);
      if (std::isfinite(v) && v > 0.0) lowest = std::min(lowest, v);
    }
  return std::max(0.01, std::pow(10.0, std::floor(std::log10(lowest))));
}

/// How the figures show an axis: its label from the simulator's key schema (the key's
/// meaning and unit, list_keys) and the factor its values are shown with: a unitless key whose
/// meaning speaks of per cent ("0.01: reads 1 % high") is shown in %.
struct AxisView {
  std::string label;
  double scale = 1.0;
  /// `value` (as the sweep holds it) as a tick label.
  std::string tick(const std::string& value) const {
    if (scale == 1.0) return value;
    const std::optional<double> v = parse_real(value);
    if (!v) return value;
    std::ostringstream os;
    os.precision(6);
    os << *v * scale;
    return os.str();
  }
};

/// A key's meaning short enough for an axis: without its parenthetical remarks, up to its
/// first ':' or ';', and past about 60 characters cut at the last ", " (the first clauses
/// name the quantity, the rest explain it).
std::string short_meaning(const std::string& meaning) {
  std::string text;
  int depth = 0;
  for (char c : meaning) {
    depth += c == '(';
    if (depth == 0 && !(c == ' ' && !text.empty() && text.back() == ' ')) text += c;
    depth -= c == ')' && depth > 0;
  }
  text = trim(text);
  text = text.substr(0, std::min({text.find(": "), text.find("; "), text.size()}));
  if (const std::size_t comma = text.rfind(", ", 70); text.size() > 60 && comma != std::string::npos && comma > 0)
    text.resize(comma);
  return text;
}

AxisView axis_view(const std::string& scenario, const std::string& key) {
  for (const sim::KeyInfo& k : sim::list_keys(scenario)) {
    if (k.name != key) continue;
    std::string text = k.meaning;
    // "damaged: ...", "handheld: ...": the scenario is in the title.
    if (const std::size_t colon = text.find(": "); colon != std::string::npos && text.find(' ') > colon)
      text = text.substr(colon + 2);
    text = short_meaning(text);
    AxisView view;
    std::string unit = k.unit;
    if (unit == "1" && k.meaning.find(" %") != std::string::npos) {
      view.scale = 100.0;
      unit = "%";
    }
    view.label = text + (unit.empty() || unit == "1" ? "" : " (" + unit + ")") + "  [" + key + "]";
    return view;
  }
  return AxisView{key};  // not a simulator key: shown as it is named
}

/// The tick labels of grid axis `a`: each value as `view` shows it and, when the axis sets
/// the spin (the mean yaw rate of its flights differs by more than 10 % between its values;
/// a rate axis itself excepted), that rate under it: body_drag_yaw reads as the spin rate
/// the text speaks of.
std::vector<std::string> grid_ticks(const SweepDefinition& d, const ReportData& data, std::size_t a,
                                    const AxisView& view, bool* spin) {
  std::vector<std::string> ticks;
  std::vector<double> rates;
  for (const std::string& v : d.axes[a].values) {
    ticks.push_back(view.tick(v));
    double sum = 0.0;
    std::size_t n = 0;
    for (std::size_t p = 0; p < data.points.size(); ++p)
      if (data.points[p][a] == v && std::isfinite(data.yaw_rate[p])) sum += data.yaw_rate[p], ++n;
    rates.push_back(n ? sum / static_cast<double>(n) : std::numeric_limits<double>::quiet_NaN());
  }
  const auto [lo, hi] = std::minmax_element(rates.begin(), rates.end());
  *spin = !rates.empty() && view.label.find("(rad/s)") == std::string::npos &&
          std::all_of(rates.begin(), rates.end(), [](double r) { return std::isfinite(r); }) &&
          *hi - *lo > 0.1 * std::abs(*hi);
  if (*spin)
    for (std::size_t i = 0; i < ticks.size(); ++i) ticks[i] += "\n" + fixed(std::abs(rates[i]), 1) + " rad/s";
  return ticks;
}

/// A metric as a label: "total_rmse_deg" is "total RMSE (deg)".
std::string metric_label(const std::string& metric) {
  std::string m = metric;
  if (const std::size_t at = m.find("_rmse_deg"); at != std::string::npos) m = m.substr(0, at) + " RMSE (deg)";
  std::replace(m.begin(), m.end(), '_', ' ');
  return m;
}

/// The study a report belongs to: its folder's name (failure_maps.sh names them a, b, h1...).
/// A staging folder (output.hpp: "<name>.afckf-tmp-XXXXXX", as afckf merge writes into)
/// stands for the folder it becomes.
std::string study_name(const std::string& folder) {
  const std::filesystem::path p = std::filesystem::path(folder).lexically_normal();
  std::string name = (p.has_filename() ? p.filename() : p.parent_path().filename()).string();
  if (const std::size_t staged = name.rfind(".afckf-tmp-"); staged != std::string::npos && staged > 0)
    name.resize(staged);
  return name;
}

/// One varying axis: every filter's statistic against it, in one plot (figures/profile.png).
std::vector<std::string> draw_profile(const OutputDirectory& figures, const SweepDefinition& d,
                                      const SweepReport& report, const ReportData& data, std::size_t a,
                                      const std::string& title, const std::string& label) {
  std::string csv = d.axes[a].key;
  for (const std::string& f : d.filters) csv += "," + f;
  csv += "\n";
  for (std::size_t p = 0; p < data.points.size(); ++p) {
    csv += d.axes[a].numeric ? data.points[p][a] : std::to_string(p);
    for (std::size_t f = 0; f < d.filters.size(); ++f) {
      const double v = data.stats[p][f].stat(report.stat);
      csv += ',';  // appended apart: "," + std::string prepends, which GCC 12's -Wrestrict misreads
      csv += std::isfinite(v) ? format_exact(v) : std::string("NaN");
    }
    csv += "\n";
  }
  write_file_atomic(figures.file("profile.csv"), csv);
  const AxisView view = axis_view(d.scenario, d.axes[a].key);
  LinePlot plot;
  plot.title = title + ": " + label + "; dashed: fails above " + format_exact(report.fail_deg) + " deg";
  plot.x_label = d.axes[a].numeric ? view.label : view.label + ", in the order given";
  plot.x_scale = d.axes[a].numeric ? view.scale : 1.0;
  plot.y_label = label;
  plot.log_y = true;
  plot.threshold = report.fail_deg;
  plot.data_csv = figures.file("profile.csv");
  plot.series = d.filters;
  render_line_plot(plot, figures.file("profile"));
  return {"figures/profile.png"};
}

/// A point's x or y in a map's data: its value when the points are scattered, else the
/// index of its value among the axis's (the ticks label the cells).
std::string map_cell(const SweepDefinition& d, bool scattered, const std::vector<std::string>& point, std::size_t a) {
  const SweepAxis& axis = d.axes[a];
  if (scattered) return axis_view(d.scenario, axis.key).tick(point[a]);
  return std::to_string(std::find(axis.values.begin(), axis.values.end(), point[a]) - axis.values.begin());
}

/// One filter's map over the axes `axes` as gnuplot data (figures/map_<filter>.dat), and
/// its panel.
HeatMap write_map_data(const OutputDirectory& figures, const SweepDefinition& d, const SweepReport& report,
                       const ReportData& data, const std::vector<std::size_t>& axes, bool scattered, std::size_t f) {
  const SweepAxis &ax = d.axes[axes[0]], &ay = d.axes[axes[1]];
  // Grid: blocks of constant x (gnuplot's grid format, which its contouring needs).
  std::vector<std::size_t> order(data.points.size());
  std::iota(order.begin(), order.end(), std::size_t{0});
  if (!scattered)
    std::stable_sort(order.begin(), order.end(), [&](std::size_t p, std::size_t q) {
      return std::stoul(map_cell(d, scattered, data.points[p], axes[0])) <
             std::stoul(map_cell(d, scattered, data.points[q], axes[0]));
    });
  std::string text = "# " + ax.key + (scattered ? "" : " (index)") + " " + ay.key + (scattered ? "" : " (index)") +
                     " " + report.stat + "_" + report.metric + "\n";
  std::string previous;
  for (std::size_t p : order) {
    const std::string x = map_cell(d, scattered, data.points[p], axes[0]);
    if (!scattered && !previous.empty() && x != previous) text += "\n";
    previous = x;
    const double v = data.stats[p][f].stat(report.stat);
    text += x + " " + map_cell(d, scattered, data.points[p], axes[1]) + " " +
            (std::isnan(v)   ? std::string("NaN")
             : std::isinf(v) ? std::string("180")
                             : format_exact(v)) +
            "\n";
  }
  const std::string file = figures.file("map_" + d.filters[f] + ".dat");
  write_file_atomic(file, text);
  // Whether the threshold is crossed inside the map: else there is no contour to draw.
  std::size_t above = 0, below = 0;
  for (std::size_t p = 0; p < data.points.size(); ++p) {
    const double v = data.stats[p][f].stat(report.stat);
    if (std::isnan(v)) continue;
    ++(v > report.fail_deg ? above : below);
  }
  const std::string level = format_exact(report.fail_deg) + " deg";
  return HeatMap{d.filters[f], file,
                 below == 0   ? "above " + level + " everywhere"
                 : above == 0 ? "below " + level + " everywhere"
                              : std::string()};
}

/// Two varying axes: a heat map per filter (figures/map_<filter>.png) and all of them side
/// by side (figures/maps.png, listed first).
std::vector<std::string> draw_maps(const OutputDirectory& figures, const SweepDefinition& d, const SweepReport& report,
                                   const ReportData& data, const std::vector<std::size_t>& axes,
                                   const std::string& title, const std::string& label) {
  HeatMapFigure figure;
  const SweepAxis &ax = d.axes[axes[0]], &ay = d.axes[axes[1]];
  const AxisView vx = axis_view(d.scenario, ax.key), vy = axis_view(d.scenario, ay.key);
  figure.x_label = vx.label;
  figure.y_label = vy.label;
  figure.value_label = label;
  figure.value_min = colour_floor(data, report);
  figure.value_max = 180.0;
  figure.threshold = report.fail_deg;
  figure.scattered = d.lhs_samples > 0;
  if (!figure.scattered) {
    bool spin_x = false, spin_y = false;
    figure.x_ticks = grid_ticks(d, data, axes[0], vx, &spin_x);
    figure.y_ticks = grid_ticks(d, data, axes[1], vy, &spin_y);
    if (spin_x) figure.x_label += "; under each value: the mean spin (yaw) rate of its flights";
    if (spin_y) figure.y_label += "; beside each value: the mean spin (yaw) rate of its flights";
  }
  std::vector<HeatMap> panels;
  for (std::size_t f = 0; f < d.filters.size(); ++f)
    panels.push_back(write_map_data(figures, d, report, data, axes, figure.scattered, f));
  std::vector<std::string> drawn;
  for (const HeatMap& panel : panels) {
    HeatMapFigure one = figure;
    one.title = title + ": " + panel.title + ", " + label;
    one.panels = {panel};
    render_heat_maps(one, figures.file("map_" + panel.title));
    drawn.push_back("figures/map_" + panel.title + ".png");
  }
  figure.title = title + ": " + label + (figure.scattered ? "; fails above " : "; line: ") +
                 format_exact(report.fail_deg) + " deg";
  figure.panels = panels;
  render_heat_maps(figure, figures.file("maps"));
  drawn.insert(drawn.begin(), "figures/maps.png");
  return drawn;
}

/// figures/: heat maps over the two varying axes (scatter for sampled points), or the
/// statistic over the one varying axis. Returns what was drawn, for the summary.
std::vector<std::string> draw_figures(const std::string& folder, const SweepDefinition& d, const SweepReport& report,
                                      const ReportData& data, std::ostream& log) {
  const std::vector<std::size_t> axes = varying_axes(d);
  if (axes.empty() || axes.size() > 2) {
    log << "afckf sweep: no figures: they show one or two varying axes, this sweep has " << axes.size() << "\n";
    return {};
  }
  if (!gnuplot_available()) {
    log << "afckf sweep: gnuplot is not installed (Debian: gnuplot-nox): no figures\n";
    return {};
  }
  OutputDirectory figures((std::filesystem::path(folder) / "figures").string());
  const std::string label = report.stat + " over seeds of " + metric_label(report.metric);
  const std::string title = "Study " + study_name(folder) + " (" + d.scenario + ")";
  const std::vector<std::string> drawn = axes.size() == 1
                                             ? draw_profile(figures, d, report, data, axes.front(), title, label)
                                             : draw_maps(figures, d, report, data, axes, title, label);
  figures.commit();
  return drawn;
}

/// summary.md's boundary table, the maps' contour as a table: per value of the second of
/// the two varying axes `varying` of a grid, where along the first the filter starts to fail.
void boundary_table(std::ostream& os, const SweepDefinition& d, const SweepReport& report, const ReportData& data,
                    const std::vector<std::size_t>& varying) {
  const SweepAxis &ax = d.axes[varying[0]], &ay = d.axes[varying[1]];
  os << "## The boundary: first " << ax.key << " that fails, per " << ay.key << "\n\n| filter |";
  for (const std::string& y : ay.values) os << " " << y << " |";
  os << "\n|---|";
  for (std::size_t i = 0; i < ay.values.size(); ++i) os << "---:|";
  os << "\n";
  for (std::size_t f = 0; f < d.filters.size(); ++f) {
    os << "| " << d.filters[f] << " |";
    for (const std::string& y : ay.values) {
      std::string first = "—";
      for (const std::string& x : ax.values) {
        const auto at = std::find_if(data.points.begin(), data.points.end(), [&](const auto& point) {
          return point[varying[0]] == x && point[varying[1]] == y;
        });
        if (at == data.points.end()) continue;
        const double v = data.stats[static_cast<std::size_t>(at - data.points.begin())][f].stat(report.stat);
        if (v > report.fail_deg) {
          first = x;
          break;
        }
      }
      os << " " << first << " |";
    }
    os << "\n";
  }
  os << "\n(— : holds over the whole " << ax.key << " range)\n\n";
}

std::string summary_md(const SweepDefinition& d, const SweepReport& report, const ReportData& data,
                       const std::vector<SweepRow>& rows, const std::vector<std::string>& figures) {
  std::ostringstream os;
  std::size_t flights = 0, no_flight = 0, filter_failures = 0;
  for (std::size_t i = 0; i < rows.size(); i += d.filters.size()) {
    ++flights;
    if (rows[i].status == "no_flight") ++no_flight;
  }
  for (const SweepRow& r : rows) filter_failures += r.status == "filter_failed";
  os << "# Sweep: " << d.scenario << "\n\n";
  os << "- points: " << data.points.size()
     << (d.lhs_samples > 0 ? " (Latin hypercube, " + std::to_string(d.lhs_samples) + " samples)" : " (grid)")
     << "; seeds: " << d.seeds.size() << "; flights: " << flights << " (" << no_flight
     << " lost: not simulated, or the vehicle lost control); filter runs that failed: " << filter_failures << "\n";
  for (const SweepAxis& a : d.axes) {
    // Streamed piece by piece: "[" + std::string prepends, which GCC 12's -Wrestrict misreads.
    os << "- " << a.key << ": ";
    if (a.range && d.lhs_samples > 0) os << "[" << format_exact(a.lo) << ", " << format_exact(a.hi) << "]";
    else os << join(a.values, ", ");
    os << "\n";
  }
  for (const auto& [k, v] : d.sim_settings) os << "- fixed: " << k << " = " << v << "\n";
  os << "- filters: " << join(d.filters, ", ") << (d.truth_inputs ? " (calibration inputs from the truth)" : "")
     << "\n";
  os << "- a filter fails at a point when the " << report.stat << " over seeds of " << report.metric << " exceeds "
     << format_exact(report.fail_deg) << " deg\n\n";
  os << "## Where each filter breaks\n\n"
        "Each axis in its order (a grid ascending, a list as given). \"alone\": with every other axis at its first "
        "value, the last value that holds and the first that fails; \"anywhere\": the first value at which it fails "
        "for some value of the other axes.\n\n";
  for (std::size_t a = 0; a < d.axes.size(); ++a) {
    os << "### " << d.axes[a].key
       << "\n\n| filter | holds alone up to | fails alone from | fails anywhere from | "
          "failed points |\n|---|---:|---:|---:|---:|\n";
    for (std::size_t f = 0; f < d.filters.size(); ++f) {
      const BreakPoint b = find_break(d, report, data, a, f);
      auto shown = [](const std::string& s) { return s.empty() ? std::string("—") : s; };
      os << "| " << d.filters[f] << " | " << shown(b.last_ok_alone) << " | " << shown(b.first_fail_alone) << " | "
         << shown(b.first_fail_anywhere) << " | " << b.failed_points << " / " << b.evaluated_points << " |\n";
    }
    os << "\n";
  }
  const std::vector<std::size_t> varying = varying_axes(d);
  if (varying.size() == 2 && d.lhs_samples == 0) boundary_table(os, d, report, data, varying);
  if (!figures.empty()) {
    os << "## Figures\n\n";
    for (const std::string& f : figures) os << "![" << f << "](" << f << ")\n";
  }
  return os.str();
}

}  // namespace

std::string write_sweep_report(const std::string& folder, const SweepDefinition& definition, const SweepReport& report,
                               const std::vector<SweepRow>& rows, const RunMetadata& meta, std::ostream& log) {
  const ReportData data = gather(definition, report, rows);
  auto path = [&](const char* name) { return (std::filesystem::path(folder) / name).string(); };
  std::string table = sweep_csv_header(definition);
  for (const SweepRow& row : rows) table += row.text + "\n";
  write_file_atomic(path("results.csv"), table);
  write_file_atomic(path("results.json"), results_json(definition, rows, data.points, meta));
  write_file_atomic(path("points.csv"), points_csv(definition, report, data));
  write_file_atomic(path("breaks_at.csv"), breaks_csv(definition, report, data));
  const std::vector<std::string> figures = draw_figures(folder, definition, report, data, log);
  const std::string summary = summary_md(definition, report, data, rows, figures);
  write_file_atomic(path("summary.md"), summary);
  return summary;
}

}  // namespace afckf::cli
