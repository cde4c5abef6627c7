#pragma once
// Figures with gnuplot: the data go to a CSV beside the figure, a .gp script that reads
// it, and the script is run to write PNG and SVG. Without gnuplot the CSV and script are
// still written and the call throws RenderError (a caller that draws figures beside its
// results catches it and says so in its index). The script
// names the files beside it by name alone and is run in its folder: it renders into the
// staging folder of an output (output.hpp) and still works once that is moved into place.
// A data file in another folder is named by its absolute path.
//
// Every figure takes its look from figure_style.hpp (docs/figures.md): a filter has the same
// colour, dash and width in every figure, the emphasised filters drawn thick and solid.

#include <string>
#include <utility>
#include <vector>

#include "afckf/core/error.hpp"
#include "common/figure_style.hpp"

namespace afckf::cli {

/// gnuplot is missing or failed on a script: "gnuplot failed on NAME.gp: <its first log
/// line> (see NAME.gp.log)". An afckf::Error, apart so that a command can go on without the
/// figure (the script and data are written) while every other error still stops it.
class RenderError : public Error {
 public:
  using Error::Error;
};

/// Series against x, each in its filter's style (series_are_filters), over an x axis that
/// ends at the data's ends.
struct LinePlot {
  std::string title;
  std::string x_label;
  std::string y_label;
  std::string data_csv;             ///< path of the CSV: header line, first column x, then one per series
  std::vector<std::string> series;  ///< column headers of the series, in order
  double y_min = 0.0, y_max = 0.0;  ///< fixed range when y_min < y_max (robust_y_range), else automatic
  std::vector<std::string> off_scale;               ///< series the range clips: named under the plot
  std::vector<std::string> hidden;                  ///< series not drawn (off scale): named under the plot
  std::vector<std::pair<double, double>> shaded;    ///< x intervals shaded (the evaluated phase)
  std::string note;                                 ///< shown under the plot
  bool log_y = false;
  bool series_are_filters = true;  ///< false: palette order instead of filter_style
  double x_scale = 1.0;            ///< x drawn as the first column times this (a fraction in %)
  double threshold = 0.0;          ///< a dashed line across the plot at this y (a failure threshold); none when <= 0
};

/// A dot chart of categories: per category one point per series (a filter) at its value with
/// a bar from low to high (the spread), the series of a category side by side.
struct BarPlot {
  std::string title;
  std::string y_label;
  /// Header line, then per category: its index (0, 1, ...), its label, then value, low,
  /// high of each series.
  std::string data_csv;
  std::vector<std::string> series;
  std::vector<std::string> categories;  ///< their labels, the ticks at 0, 1, ...
  std::string x_label;
  std::string note;  ///< shown under the chart ("not drawn: ...")
  bool log_y = true;
};

/// One panel of a HeatMapFigure: a filter's statistic over two axes.
struct HeatMap {
  std::string title;
  /// Path of the data: lines "x y value" (value NaN where there is none). On a grid, x and
  /// y are cell indexes (the figure's ticks label them) in blocks of constant x separated by
  /// a blank line; scattered, they are the coordinates.
  std::string data_file;
  /// When the threshold is crossed nowhere inside the panel ("above 20 deg everywhere"):
  /// shown in place of its contour, which gnuplot would find empty.
  std::string no_contour_note;
};

/// Heat maps on one logarithmic colour scale, side by side, with the contour of a threshold
/// (grids only): where a filter's error crosses it.
struct HeatMapFigure {
  std::string title;
  std::string x_label, y_label, value_label;
  std::vector<std::string> x_ticks, y_ticks;  ///< grid: label of each cell index
  bool scattered = false;                     ///< points at their coordinates, no contour
  double value_min = 0.1, value_max = 180.0;  ///< colour range (logarithmic)
  double threshold = 0.0;                     ///< contour level; none when ≤ 0
  std::vector<HeatMap> panels;
};

/// Writes <out_base>.gp and renders <out_base>.png and <out_base>.svg: one panel, or a grid
/// of panels (at most 4 a row). Throws RenderError when gnuplot is missing or fails.
void render_heat_maps(const HeatMapFigure& figure, const std::string& out_base);

/// A strip chart of a trace CSV (afckf eval --trace): panels stacked over a shared time
/// axis, each plotting some of the file's columns against its first column (t); the 0/1
/// flags as steps in one thin panel at the bottom; the evaluated phase shaded.
struct StripChart {
  std::string title;
  std::string data_csv;                          ///< path of the trace: header line of column names, then rows
  std::vector<std::string> header;               ///< its column names, in order
  std::vector<std::vector<std::string>> panels;  ///< column names per panel, top to bottom
  std::vector<std::string> flags;                ///< 0/1 columns, drawn as steps in the flag panel
  std::vector<double> y_steps;                   ///< per panel: its y tic step, 0 (or none) for gnuplot's
  double t_from = 0.0, t_to = 0.0;               ///< time window when t_from < t_to, else all
  double t_first = 0.0, t_last = 0.0;            ///< the trace's first and last time (the x axis)
  std::vector<std::pair<double, double>> evaluated;  ///< runs of the eval column's 1s, shaded
  /// Also write an SVG. Off by default: a trace has a point per sample per panel, and the
  /// SVG of a three-minute trial is tens of MB.
  bool svg = false;
};

/// The strip chart of a trace file: reads it; the first panel holds the error columns
/// (err_total_deg, err_heading_deg, err_inclination_deg) when it has them, then one panel
/// per item of `panels` ("a,b" puts a and b in one panel), or, when `panels` is empty, one
/// panel per diagnostic signal (every column after the fixed ones of format_trace_csv); a
/// signal holding only 0 and 1, and 1 somewhere, goes to the flag panel instead. Throws afckf::InputError when
/// the file cannot be read, has no header or a malformed row, afckf::Error for a column it
/// does not have.
StripChart trace_strip_chart(const std::string& trace_csv, const std::vector<std::string>& panels);

/// Several filters' traces of one trial in one figure: a panel per error column, each
/// trace in its filter's style, the y range robust_y_range's (the clipped filters named),
/// the evaluated phase (of the first trace) shaded.
struct CompareChart {
  std::string title;
  std::vector<std::string> filters;    ///< per trace: the filter (trace_filter_name)
  std::vector<std::string> data_csvs;  ///< per trace: its path
  std::vector<std::string> columns;    ///< one panel each
  std::vector<std::vector<std::size_t>> column_numbers;  ///< [trace][panel]: gnuplot's column number
  std::vector<YRange> ranges;                           ///< per panel
  double t_from = 0.0, t_to = 0.0;                      ///< time window when t_from < t_to, else all
  double t_first = 0.0, t_last = 0.0;
  std::vector<std::pair<double, double>> evaluated;
  bool svg = false;
};

/// The filter of a trace named "<trial>.<filter>.trace.csv" (afckf eval --trace), else the
/// file's name without .csv.
std::string trace_filter_name(const std::string& trace_csv);

/// The comparison of `traces` (two or more, the same trial) over `columns` (default: the
/// total, heading and inclination errors). Throws afckf::InputError for a file that cannot
/// be read, afckf::Error for a trace without one of the columns or two traces of one filter.
CompareChart trace_compare_chart(const std::vector<std::string>& traces, std::vector<std::string> columns = {});

/// Writes <out_base>.gp and renders <out_base>.png (and .svg with `svg`). Throws RenderError
/// when gnuplot is missing or fails.
void render_compare_chart(const CompareChart& chart, const std::string& out_base);

/// Writes <out_base>.gp and renders <out_base>.png (and <out_base>.svg) of the strip chart.
/// Throws afckf::Error when a panel names a column the header does not have
/// (listing those it has), before anything is written; RenderError when gnuplot is missing or
/// fails.
void render_strip_chart(const StripChart& chart, const std::string& out_base);

/// Writes <out_base>.gp and renders <out_base>.png and <out_base>.svg. Throws RenderError
/// when gnuplot is missing or fails.
void render_line_plot(const LinePlot& plot, const std::string& out_base);
void render_bar_plot(const BarPlot& plot, const std::string& out_base);

/// The text of the script render_line_plot, render_bar_plot, render_heat_maps,
/// render_strip_chart and render_compare_chart write at <out_base>.gp, without writing or running it. Whatever the
/// titles, labels, series and file names hold, each is one gnuplot string expression on the
/// line of its statement (control characters as escapes, no substitution), and comments hold
/// printable text only: a name cannot end a line and become a command.
std::string line_plot_script(const LinePlot& plot, const std::string& out_base);
std::string bar_plot_script(const BarPlot& plot, const std::string& out_base);
std::string heat_map_script(const HeatMapFigure& figure, const std::string& out_base);
std::string strip_chart_script(const StripChart& chart, const std::string& out_base);
std::string compare_chart_script(const CompareChart& chart, const std::string& out_base);

/// True when `gnuplot` can be run.
bool gnuplot_available();

}  // namespace afckf::cli
