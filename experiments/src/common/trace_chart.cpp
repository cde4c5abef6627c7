// Figures of trace files (afckf eval --trace): one filter's strip chart and the comparison
// of several filters on one trial (plot.hpp).
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>

#include "afckf/core/error.hpp"
#include "afckf/core/text.hpp"
#include "common/figure_style.hpp"
#include "common/plot.hpp"
#include "common/plot_script.hpp"

namespace afckf::cli {

using namespace script;

namespace {

/// A trace's columns as numbers (format_trace_csv writes every value with format_exact).
struct TraceTable {
  std::vector<std::string> header;
  std::vector<std::vector<double>> columns;  ///< [column][row]
  std::size_t column(const std::string& name) const {
    return static_cast<std::size_t>(std::find(header.begin(), header.end(), name) - header.begin());
  }
};

TraceTable read_trace(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path + ": cannot open for reading");
  std::string line;
  // A header is a few hundred bytes; a longer first line is not a trace.
  constexpr std::size_t kMaxHeader = 1 << 16;
  char ch;
  while (in.get(ch) && ch != '\n' && line.size() <= kMaxHeader) line += ch;
  if (!line.empty() && line.back() == '\r') line.pop_back();
  if (line.size() > kMaxHeader || line.rfind("t,", 0) != 0)
    throw InputError(path + ":1: not a trace: the first line must be a header starting with 't,'");
  TraceTable t;
  std::stringstream names(line);
  for (std::string name; std::getline(names, name, ',');) t.header.push_back(name);
  t.columns.resize(t.header.size());
  std::size_t line_no = 1;
  while (std::getline(in, line)) {
    ++line_no;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.empty()) continue;
    std::size_t k = 0, from = 0;
    for (; from <= line.size() && k < t.header.size(); ++k) {
      const std::size_t to = std::min(line.find(',', from), line.size());
      const std::optional<double> v = parse_real(std::string_view(line).substr(from, to - from));
      if (!v) throw InputError(path + ":" + std::to_string(line_no) + ": column " + t.header[k] + " is not a number");
      t.columns[k].push_back(*v);
      from = to + 1;
    }
    if (k != t.header.size() || from <= line.size())
      throw InputError(path + ":" + std::to_string(line_no) + ": not " + std::to_string(t.header.size()) +
                       " values as the header names");
  }
  if (t.columns[0].empty()) throw InputError(path + ": a trace without rows");
  return t;
}

/// The runs of the eval column's 1s (none without one).
std::vector<std::pair<double, double>> evaluated_runs(const TraceTable& t) {
  const std::size_t e = t.column("eval");
  if (e == t.header.size()) return {};
  std::vector<bool> mask;
  for (double v : t.columns[e]) mask.push_back(v != 0.0);
  return marked_intervals(t.columns[0], mask);
}

/// A flag: only 0 and 1, and 1 somewhere (a signal that stays 0, a bias a filter does not
/// estimate, is no flag).
bool is_flag(const std::vector<double>& v) {
  return std::all_of(v.begin(), v.end(), [](double x) { return x == 0.0 || x == 1.0; }) &&
         std::find(v.begin(), v.end(), 1.0) != v.end();
}

/// A tic step giving about three labelled tics over the panel's columns (a thin panel has
/// room for no more); 0 when they hold no finite spread (gnuplot's own then).
double tic_step(const TraceTable& t, const std::vector<std::string>& names) {
  double lo = std::numeric_limits<double>::infinity(), hi = -lo;
  for (const std::string& n : names) {
    const std::size_t k = t.column(n);
    if (k == t.header.size()) continue;  // strip_chart_script names it
    for (double v : t.columns[k])
      if (std::isfinite(v)) {
        lo = std::min(lo, v);
        hi = std::max(hi, v);
      }
  }
  if (!(hi > lo)) return 0.0;
  const double rough = (hi - lo) / 3.0;
  const double decade = std::pow(10.0, std::floor(std::log10(rough)));
  for (double m : {1.0, 2.0, 5.0})
    if (m * decade >= rough) return m * decade;
  return 10.0 * decade;
}

/// An error column as an axis label: "err_total_deg" is "total error (deg)".
std::string column_label(const std::string& name) {
  if (name.rfind("err_", 0) == 0 && name.size() > 8 && name.compare(name.size() - 4, 4, "_deg") == 0)
    return name.substr(4, name.size() - 8) + " error (deg)";
  return name;
}

/// The x range of a chart: the window asked for, within the trace's first and last time.
std::string x_range(double t_from, double t_to, double t_first, double t_last) {
  const double lo = t_from < t_to ? std::max(t_from, t_first) : t_first;
  const double hi = t_from < t_to ? std::min(t_to, t_last) : t_last;
  return lo < hi ? "set xrange [" + number(lo) + ":" + number(hi) + "]\n" : std::string();
}

/// One panel of a stacked layout: its place on the page (screen fractions, from the top).
std::string panel_place(double top, double height) {
  return "set origin 0, " + number(top - height) + "\nset size 1, " + number(height) + "\n";
}

/// The terminals and the body once per terminal (PNG; SVG with `svg`).
std::string stacked_output(const std::string& out_base, const std::string& body, int height, bool svg) {
  const std::string size = "1400," + std::to_string(height);
  std::string os = "set terminal pngcairo size " + size + " enhanced font 'sans,10'\nset output " +
                   quoted_file(output_name(out_base) + ".png") + "\n" + body;
  if (svg)
    os += "set terminal svg size " + size + " enhanced font 'sans,10' background rgb 'white'\nset output " +
          quoted_file(output_name(out_base) + ".svg") + "\n" + body;
  return os + "unset output\n";
}

/// Page layout of stacked panels: pixel heights, a title band on top and the time axis's
/// labels under the last.
struct Stack {
  std::vector<double> pixels;
  double title = 50.0, axis = 45.0;
  int height() const {
    double sum = title + axis;
    for (double p : pixels) sum += p;
    return static_cast<int>(std::ceil(sum));
  }
  /// Top and height of panel i as screen fractions; the last one includes the axis band.
  std::pair<double, double> place(std::size_t i) const {
    const double h = height();
    double top = title;
    for (std::size_t k = 0; k < i; ++k) top += pixels[k];
    const double px = pixels[i] + (i + 1 == pixels.size() ? axis : 0.0);
    return {1.0 - top / h, px / h};
  }
};

/// Margins and tic labels of panel i of `n`: the time axis labelled on the last only.
std::string stacked_axes(std::size_t i, std::size_t n) {
  return i + 1 == n ? "set bmargin 3\nset format x\nset xlabel 'time (s)'\n"
                    : "set bmargin 0.5\nset format x " + quoted("") + "\nunset xlabel\n";
}

}  // namespace

StripChart trace_strip_chart(const std::string& trace_csv, const std::vector<std::string>& panels) {
  const TraceTable table = read_trace(trace_csv);
  StripChart c;
  c.data_csv = trace_csv;
  c.title = std::filesystem::path(trace_csv).filename().string() + ": " + trace_filter_name(trace_csv) +
            "'s errors, diagnostic signals and flags";
  c.header = table.header;
  c.t_first = table.columns[0].front();
  c.t_last = table.columns[0].back();
  c.evaluated = evaluated_runs(table);
  auto has = [&c](const std::string& n) { return std::find(c.header.begin(), c.header.end(), n) != c.header.end(); };
  if (has("err_total_deg")) c.panels.push_back({"err_total_deg", "err_heading_deg", "err_inclination_deg"});
  std::vector<std::vector<std::string>> asked;
  if (panels.empty()) {
    // The fixed columns of format_trace_csv end with yaw_deg or err_inclination_deg.
    const std::string last_fixed = has("err_inclination_deg") ? "err_inclination_deg" : "yaw_deg";
    const auto first = std::find(c.header.begin(), c.header.end(), last_fixed);
    if (first == c.header.end()) throw InputError(trace_csv + ":1: not a trace: no column " + last_fixed);
    for (auto it = first + 1; it != c.header.end(); ++it) asked.push_back({*it});
  } else {
    for (const std::string& item : panels) {
      std::vector<std::string> names;
      std::stringstream items(item);
      for (std::string n; std::getline(items, n, ',');)
        if (!n.empty()) names.push_back(n);
      if (!names.empty()) asked.push_back(names);
    }
  }
  for (const auto& names : asked) {
    // A lone flag: a step in the flag panel, not a panel of its own.
    const std::size_t k = names.size() == 1 ? table.column(names[0]) : table.header.size();
    if (k < table.header.size() && is_flag(table.columns[k])) c.flags.push_back(names[0]);
    else c.panels.push_back(names);
  }
  for (const auto& names : c.panels) c.y_steps.push_back(tic_step(table, names));
  return c;
}

std::string strip_chart_script(const StripChart& c, const std::string& out_base) {
  if (c.panels.empty() && c.flags.empty()) throw Error(c.data_csv + ": nothing to plot (no panels)");
  auto column = [&c](const std::string& name) {
    for (std::size_t i = 0; i < c.header.size(); ++i)
      if (c.header[i] == name) return i + 1;  // gnuplot counts from 1
    const std::vector<std::string> known(c.header.begin() + (c.header.empty() ? 0 : 1), c.header.end());
    throw Error(c.data_csv + ": no column '" + name + "'; it has: " + join(known, ", "));
  };
  // The error panel twice a signal panel's height; a signal panel at most 110 px and at least
  // 70, the page at most about 2000 px; the flags 20 px each.
  const bool errors = !c.panels.empty() && c.panels.front().front() == "err_total_deg";
  const double weights = static_cast<double>(c.panels.size()) + (errors ? 1.2 : 0.0);
  const double flags_px = c.flags.empty() ? 0.0 : 24.0 + 20.0 * static_cast<double>(c.flags.size());
  const double unit = std::clamp((1900.0 - flags_px) / std::max(weights, 1.0), 70.0, 110.0);
  Stack stack;
  for (std::size_t p = 0; p < c.panels.size(); ++p) stack.pixels.push_back(unit * (errors && p == 0 ? 2.2 : 1.0));
  if (!c.flags.empty()) stack.pixels.push_back(flags_px);
  const std::string data = quoted_file(reference(c.data_csv, out_base));
  // Room on the left for the flags' names (in characters).
  std::size_t left = 12;
  for (const std::string& f : c.flags) left = std::max(left, f.size() + 3);
  std::ostringstream body;
  body << "set datafile separator ','\nset key autotitle columnheader\nset key outside right top noenhanced\n"
       << "set format y '%g'\n" << x_range(c.t_from, c.t_to, c.t_first, c.t_last) << shading_objects(c.evaluated)
       << note_label(1, c.evaluated.empty() ? "" : kShadeNote, 0.99, 0.012, "right") << "set lmargin " << left
       << "\nset rmargin 34\nset tmargin 0.5\nset multiplot title " << quoted(c.title) << " noenhanced\n";
  const std::size_t n = stack.pixels.size();
  for (std::size_t p = 0; p < c.panels.size(); ++p) {
    const auto [top, height] = stack.place(p);
    const std::vector<SeriesStyle> styles = series_styles(c.panels[p], false);
    const double step = p < c.y_steps.size() ? c.y_steps[p] : 0.0;
    // Each panel sets what the flag panel changes: the body runs again for the SVG.
    body << panel_place(top, height) << stacked_axes(p, n) << "set autoscale y\nset grid xtics ytics\nset ytics "
         << (errors && p == 0 ? std::string("autofreq") : step > 0.0 ? number(step) : std::string("autofreq"))
         << "\n" << (errors && p == 0 ? "set ylabel 'error (deg)'\n" : "unset ylabel\n") << "plot ";
    for (std::size_t k = 0; k < c.panels[p].size(); ++k)
      body << (k ? ", \\\n     " : "") << data << " using 1:" << column(c.panels[p][k]) << " with lines "
           << line_spec(styles[k]) << " title " << quoted(c.panels[p][k]) << " noenhanced";
    body << "\n";
  }
  if (!c.flags.empty()) {
    // Flag k as a step between k and k + 0.7, labelled on the y axis.
    const auto [top, height] = stack.place(n - 1);
    body << panel_place(top, height) << stacked_axes(n - 1, n) << "unset ylabel\nset yrange [-0.3:"
         << number(static_cast<double>(c.flags.size()) - 0.1) << "]\nset ytics (";
    for (std::size_t k = 0; k < c.flags.size(); ++k) body << (k ? ", " : "") << quoted(c.flags[k]) << " " << k + 0.35;
    body << ") noenhanced\nset grid noytics\nplot ";
    const std::vector<SeriesStyle> styles = series_styles(c.flags, false);
    for (std::size_t k = 0; k < c.flags.size(); ++k)
      body << (k ? ", \\\n     " : "") << data << " using 1:(column(" << column(c.flags[k]) << ")*0.7+" << k
           << ") with steps " << line_spec(styles[k]) << " notitle";
    body << "\n";
  }
  body << "unset multiplot\n";
  return script_header(out_base, c.data_csv) + stacked_output(out_base, body.str(), stack.height(), c.svg);
}

void render_strip_chart(const StripChart& c, const std::string& out_base) {
  const std::string text = strip_chart_script(c, out_base);  // throws before anything is written
  write_and_run(out_base + ".gp", text);
}

std::string trace_filter_name(const std::string& trace_csv) {
  std::string name = std::filesystem::path(trace_csv).filename().string();
  if (name.size() > 4 && name.compare(name.size() - 4, 4, ".csv") == 0) name.resize(name.size() - 4);
  constexpr std::string_view kTrace = ".trace";
  if (name.size() <= kTrace.size() || name.compare(name.size() - kTrace.size(), kTrace.size(), kTrace) != 0) return name;
  name.resize(name.size() - kTrace.size());
  const std::size_t dot = name.rfind('.');
  return dot == std::string::npos ? name : name.substr(dot + 1);
}

CompareChart trace_compare_chart(const std::vector<std::string>& traces, std::vector<std::string> columns) {
  if (traces.size() < 2) throw Error("a comparison needs two or more traces, got " + std::to_string(traces.size()));
  if (columns.empty()) columns = {"err_total_deg", "err_heading_deg", "err_inclination_deg"};
  CompareChart c;
  c.columns = columns;
  std::vector<std::vector<std::vector<double>>> values(columns.size());  // [panel][trace]
  for (std::size_t i = 0; i < traces.size(); ++i) {
    const TraceTable t = read_trace(traces[i]);
    std::string filter = trace_filter_name(traces[i]);
    // The same filter twice (two runs of it): each named by its file.
    if (std::find(c.filters.begin(), c.filters.end(), filter) != c.filters.end())
      filter = std::filesystem::path(traces[i]).filename().string();
    c.filters.push_back(filter);
    c.data_csvs.push_back(traces[i]);
    c.column_numbers.emplace_back();
    for (std::size_t p = 0; p < columns.size(); ++p) {
      const std::size_t k = t.column(columns[p]);
      if (k == t.header.size())
        throw Error(traces[i] + ": no column '" + columns[p] + "' (a trace of a trial with truth has the errors)");
      c.column_numbers.back().push_back(k + 1);
      values[p].push_back(t.columns[k]);
    }
    c.t_first = i == 0 ? t.columns[0].front() : std::min(c.t_first, t.columns[0].front());
    c.t_last = i == 0 ? t.columns[0].back() : std::max(c.t_last, t.columns[0].back());
    if (i == 0) c.evaluated = evaluated_runs(t);
  }
  for (std::size_t p = 0; p < columns.size(); ++p) c.ranges.push_back(robust_y_range(c.filters, values[p]));
  std::string trial = std::filesystem::path(traces[0]).filename().string();
  // Appended apart: "." + std::string prepends, which GCC 12's -Wrestrict misreads.
  std::string tail(1, '.');
  tail += trace_filter_name(traces[0]);
  tail += ".trace.csv";
  if (trial.size() > tail.size() && trial.compare(trial.size() - tail.size(), tail.size(), tail) == 0)
    trial.resize(trial.size() - tail.size());
  c.title = trial + ": attitude error over time, " + std::to_string(traces.size()) + " filters";
  return c;
}

std::string compare_chart_script(const CompareChart& c, const std::string& out_base) {
  if (c.columns.empty() || c.data_csvs.empty()) throw Error("nothing to compare (no traces or columns)");
  const std::vector<SeriesStyle> styles = series_styles(c.filters);
  Stack stack;
  stack.pixels.assign(c.columns.size(), 270.0);
  std::ostringstream body;
  body << "set datafile separator ','\nset key autotitle columnheader\nset grid\n"
       << x_range(c.t_from, c.t_to, c.t_first, c.t_last) << shading_objects(c.evaluated)
       << note_label(1, c.evaluated.empty() ? "" : kShadeNote, 0.99, 0.012, "right")
       << "set lmargin 12\nset rmargin 22\nset tmargin 0.8\nset multiplot title " << quoted(c.title)
       << " noenhanced\n";
  for (std::size_t p = 0; p < c.columns.size(); ++p) {
    const auto [top, height] = stack.place(p);
    const YRange& r = p < c.ranges.size() ? c.ranges[p] : YRange{};
    body << panel_place(top, height) << stacked_axes(p, c.columns.size()) << "set ylabel "
         << quoted(column_label(c.columns[p])) << " noenhanced\n"
         << "set key outside right top noenhanced\n";
    if (r.lo < r.hi) body << "set yrange [" << number(r.lo) << ":" << number(r.hi) << "]\n";
    else body << "set autoscale y\n";
    const std::string note = off_scale_note(r.off_scale, r.hidden);
    if (note.empty()) body << "unset label 2\n";
    else body << "set label 2 " << quoted(note) << " at graph 0.01, graph 0.92 left front noenhanced boxed\n";
    body << "plot ";
    bool first = true;
    for (std::size_t i : draw_order(styles)) {
      if (std::find(r.hidden.begin(), r.hidden.end(), c.filters[i]) != r.hidden.end()) continue;
      body << (first ? "" : ", \\\n     ") << quoted_file(reference(c.data_csvs[i], out_base)) << " using 1:"
           << c.column_numbers[i][p] << " with lines " << line_spec(styles[i]) << " title " << quoted(c.filters[i])
           << " noenhanced";
      first = false;
    }
    body << (first ? "NaN notitle\n" : "\n");  // every trace hidden: the axes and the note alone
  }
  body << "unset multiplot\n";
  return script_header(out_base, c.data_csvs.front()) + stacked_output(out_base, body.str(), stack.height(), c.svg);
}

void render_compare_chart(const CompareChart& c, const std::string& out_base) {
  const std::string text = compare_chart_script(c, out_base);
  write_and_run(out_base + ".gp", text);
}

}  // namespace afckf::cli
