// Fuzz target: the gnuplot script generators of experiments/src/common/plot.cpp (line_plot_script,
// bar_plot_script, heat_map_script, strip_chart_script) with arbitrary bytes as the trial,
// file, series and column names, titles, labels, tick labels and notes they write. The input
// is up to eight such texts separated by NUL bytes (a text itself may hold anything else).
// Property: every generated script reads, under an independent reading of gnuplot's
// quoting (tests/gnuplot_script_check.hpp), as the generator's own statements only: no
// text ends a comment or a string, or reaches gnuplot's command substitution.
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <string>
#include <vector>

#include "../gnuplot_script_check.hpp"
#include "common/plot.hpp"
#include "fuzz_support.hpp"

namespace {

void check(const std::string& script, const char* generator) {
  const std::string problem = afckf::test::gnuplot_script_problem(script);
  if (problem.empty()) return;
  std::fprintf(stderr, "fuzz: %s: %s in\n%s\n", generator, problem.c_str(), script.c_str());
  afckf::fuzz::broken("a name broke out of its place in a generated script");
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace afckf::cli;
  const std::string input = afckf::fuzz::as_text(data, size);
  std::vector<std::string> t;
  for (std::size_t from = 0; t.size() < 8;) {
    const std::size_t nul = input.find('\0', from);
    t.push_back(input.substr(from, nul == std::string::npos ? std::string::npos : nul - from));
    if (nul == std::string::npos) break;
    from = nul + 1;
  }
  t.resize(8);  // missing texts are empty
  // A file name beside the script (named by its name) and the same one in another folder
  // (by its absolute path); the script's own name from a text too.
  const std::string folder = "/fuzz/out/";
  const std::string base = folder + t[0] + ".fig";
  const std::string beside = folder + t[1] + ".csv";
  const std::string elsewhere = "/fuzz/data/" + t[1] + ".csv";

  afckf::fuzz::run_refusing_documented([&] {
    for (const std::string& csv : {beside, elsewhere}) {
      LinePlot line;
      line.title = t[2];
      line.x_label = t[3];
      line.y_label = t[4];
      line.data_csv = csv;
      line.series = {t[5], t[6]};
      line.y_max = 1.0;
      line.off_scale = {t[6], t[7]};
      line.hidden = {t[5]};
      line.shaded = {{0.0, 1.0}};
      check(line_plot_script(line, base), "line_plot_script");
      BarPlot bar;
      bar.title = t[2];
      bar.y_label = t[4];
      bar.x_label = t[3];
      bar.note = t[7];
      bar.data_csv = csv;
      bar.series = {t[5], t[6], t[7]};
      check(bar_plot_script(bar, base), "bar_plot_script");
      StripChart strip;
      strip.title = t[2];
      strip.data_csv = csv;
      strip.header = {"t", t[5], t[6]};
      strip.panels = {{t[5]}, {t[5], t[6]}};
      strip.flags = {t[6]};
      strip.evaluated = {{0.0, 1.0}};
      strip.svg = true;
      check(strip_chart_script(strip, base), "strip_chart_script");
      CompareChart compare;
      compare.title = t[2];
      compare.filters = {t[5], t[6]};
      compare.data_csvs = {csv, beside};
      compare.columns = {t[7]};
      compare.column_numbers = {{2}, {3}};
      compare.ranges = {YRange{0.0, 1.0, {t[6]}, {t[7]}}};
      check(compare_chart_script(compare, base), "compare_chart_script");
    }
    HeatMapFigure maps;
    maps.title = t[2];
    maps.x_label = t[3];
    maps.y_label = t[4];
    maps.value_label = t[7];
    maps.x_ticks = {t[5], t[6]};
    maps.y_ticks = {t[6], t[7], t[5]};
    maps.threshold = 20.0;
    maps.panels = {afckf::cli::HeatMap{t[5], beside, ""}, afckf::cli::HeatMap{t[6], elsewhere, t[7]}};
    check(heat_map_script(maps, base), "heat_map_script");
    maps.scattered = true;
    maps.panels.resize(1);
    check(heat_map_script(maps, base), "heat_map_script (scattered)");
  });
  return 0;
}
