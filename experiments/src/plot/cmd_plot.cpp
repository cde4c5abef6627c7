// afckf plot: renders a trace (afckf eval --trace) as a strip chart with gnuplot, or several
// filters' traces of one trial as one comparison (--compare).
#include <boost/program_options.hpp>
#include <filesystem>
#include <functional>
#include <iostream>

#include "afckf/core/error.hpp"
#include "afckf/core/output.hpp"
#include "afckf/io/trace.hpp"
#include "common/cli_common.hpp"
#include "common/commands.hpp"
#include "common/plot.hpp"
#include "common/usage_error.hpp"

namespace po = boost::program_options;

namespace afckf::cli {

namespace {

/// Renders BASE.png (.svg) with `render` given a staged base: gnuplot writes its files as it
/// goes, so it renders in a staging folder and each finished file is moved into place, and
/// a failed or killed run leaves the old chart whole.
void render_staged(const std::string& base, bool svg, const std::function<void(const std::string&)>& render) {
  if (std::filesystem::path(base).filename().empty()) throw UsageError("--out '" + base + "' names no file");
  std::vector<std::string> extensions = {".gp", ".png"};
  if (svg) extensions.push_back(".svg");
  for (const auto& ext : extensions) check_output_file(base + ext);  // refused before gnuplot runs
  StagingDirectory staging(base);
  const std::string staged = staging.file(std::filesystem::path(base).filename().string());
  try {
    render(staged);
  } catch (const RenderError&) {
    // The script and gnuplot's log are what the message points to: they are kept.
    for (const std::string ext : {".gp", ".gp.log"}) move_file_into_place(staged + ext, base + ext);
    throw;
  }
  for (const auto& ext : extensions) move_file_into_place(staged + ext, base + ext);
  std::cerr << "afckf plot: wrote " << base << ".png" << (svg ? " and .svg\n" : "\n");
}

}  // namespace

int cmd_plot(int argc, char** argv) {
  po::options_description opts(
      "afckf plot: a trace file of 'afckf eval --trace' as a strip chart against time (PNG and SVG, "
      "with gnuplot): the attitude errors on top, then the filter's diagnostic signals, its 0/1 flags as steps at "
      "the bottom, the evaluated phase shaded; with --compare, the errors of several traces of one trial overlaid, "
      "each filter in its style (docs/figures.md)\n\n"
      "usage: afckf plot TRACE.csv [--signals A,B ...] [--from S] [--to S] [--out BASE]\n"
      "       afckf plot A.trace.csv B.trace.csv ... --compare --out BASE [--columns C,D] [--from S] [--to S]\n\n"
      "Options");
  std::vector<std::string> traces, signals, columns;
  std::string out;
  double from = 0.0, to = 0.0;
  bool svg = false, compare = false;
  opts.add_options()("help,h", "show this help")("trace", po::value(&traces)->multitoken(),
                                                 "trace CSV files (also positional)")(
      "signals", po::value(&signals)->multitoken(),
      "panels below the errors: each value one panel, 'a,b' puts a and b in one panel (default: one panel "
      "per signal of the trace; 'afckf filters' lists each filter's signals)")(
      "from", real_value(&from, 0.0), "start of the time window, s")("to", real_value(&to, 0.0),
                                                                     "end of the time window, s (0: to the end)")(
      "svg", po::bool_switch(&svg), "also write BASE.svg (large: one point per sample and panel)")(
      "compare", po::bool_switch(&compare),
      "one figure of all the traces given (two or more, one trial): their errors overlaid, a panel per column; "
      "needs --out")("columns", po::value(&columns)->multitoken(),
                     "with --compare: the columns compared, one panel each (default err_total_deg, err_heading_deg, "
                     "err_inclination_deg)")(
      "out", po::value(&out),
      "output base name: writes BASE.png and the gnuplot script BASE.gp (default: the trace's "
      "path without .csv; only with one trace or --compare)");
  po::positional_options_description positional;
  positional.add("trace", -1);
  po::variables_map vm;
  if (!parse_options(argc, argv, opts, vm, &positional)) return 0;
  if (traces.empty()) throw UsageError("no trace file given (afckf plot TRACE.csv)");
  for (const std::string& trace : traces) require_csv_trace(trace);  // an HDF5 trace: say which form to write
  if (compare && out.empty()) throw UsageError("--compare needs --out BASE (the figure of all the traces)");
  if (compare && traces.size() < 2) throw UsageError("--compare needs two or more traces, got 1");
  if (!compare && !columns.empty()) throw UsageError("--columns is for --compare");
  if (!compare && !out.empty() && traces.size() > 1)
    throw UsageError("--out takes one trace, got " + std::to_string(traces.size()) + " (to overlay them: --compare)");
  if (to > 0.0 && !(from < to)) throw UsageError("--from must be before --to");
  if (!gnuplot_available()) throw Error("gnuplot is not installed (Debian: gnuplot-nox)");
  if (compare) {
    for (const std::string& trace : traces) note_input(trace);
    CompareChart chart = trace_compare_chart(traces, split_list(columns));
    chart.t_from = from;
    chart.t_to = to > 0.0 ? to : (from > 0.0 ? 1e300 : 0.0);
    chart.svg = svg;
    render_staged(out, svg, [&chart](const std::string& staged) { render_compare_chart(chart, staged); });
    return 0;
  }
  for (const std::string& trace : traces) {
    note_input(trace);  // read here and by gnuplot: no output may replace it
    StripChart chart = trace_strip_chart(trace, signals);
    chart.t_from = from;
    chart.svg = svg;
    chart.t_to = to > 0.0 ? to : 0.0;
    if (to <= 0.0 && from > 0.0) chart.t_to = 1e300;  // from a time to the end
    const std::string base = !out.empty() ? out : (std::filesystem::path(trace).replace_extension("")).string();
    render_staged(base, svg, [&chart](const std::string& staged) { render_strip_chart(chart, staged); });
  }
  return 0;
}

}  // namespace afckf::cli
