// Figure scripts (experiments/src/common/plot.cpp) for names that hold anything a file name can:
// every title, label, series and file name reaches the script as text, never as a command.
#include <algorithm>
#include <catch2/catch.hpp>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "afckf/core/io.hpp"
#include "afckf/core/output.hpp"
#include "afckf/core/synthetic.hpp"
#include "afckf/core/text.hpp"
#include "common/figure_style.hpp"
#include "common/plot.hpp"
#include "common/plot_script.hpp"
#include "gnuplot_script_check.hpp"
#include "test_support.hpp"

using namespace afckf;
using namespace afckf::cli;
namespace fs = std::filesystem;

namespace {

/// Names a hostile trial could have (no NUL, no '/': a file name holds neither). Each tries
/// to leave its string or comment and run `id`, writing the file INJECTED.
struct Hostile {
  const char* what;
  std::string name;
};
std::vector<Hostile> hostile_names() {
  return {
      {"newline", "t\nsystem(\"id > INJECTED\")\nt"},
      {"carriage return", "t\rsystem(\"id > INJECTED\")\rt"},
      {"other control bytes", std::string("a\x01") + "b\x1b[31mc\x7f" + "d\te\x0b" + "f\x0c"},
      {"quotes", "q'uote\"d''"},
      {"backquotes", "`id > INJECTED`"},
      {"dollar", "$(id > INJECTED)${HOME}$1"},
      {"quote then newline", "x'\nsystem('id > INJECTED')\n'"},
      {"double quote then newline", "x\"\nsystem(\"id > INJECTED\")\n\""},
      {"trailing backslash", "b\\"},
      {"backslash newline", "c\\\nsystem(\"id > INJECTED\")"},
      {"macro and comment", "@x #; system(\"id > INJECTED\")"},
      {"leading dash", "-e system(\"id > INJECTED\")"},
      {"input pipe", "<id > INJECTED"},
      {"output pipe", "|id > INJECTED"},
      {"datablock", "$x"},
      {"pseudo-file", "+"},
  };
}

/// POSIX shell single quoting, for test::run_cli's command line.
std::string sh(const std::string& s) {
  std::string out = "'";
  for (char c : s) out += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return out + "'";
}

/// Files named INJECTED anywhere below `dir`.
bool injected_below(const fs::path& dir) {
  for (const auto& e : fs::recursive_directory_iterator(dir))
    if (e.path().filename() == "INJECTED") return true;
  return false;
}

void write_text(const fs::path& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary);
  out << text;
  REQUIRE(out.good());
}

}  // namespace

TEST_CASE("plot: the script checker rejects what would run a command", "[plot]") {
  using test::gnuplot_script_problem;
  CHECK(gnuplot_script_problem("set title 'a'.\"\\047\".'b'\nplot 'x.csv' using 1:2 with lines title "
                               "'a'.\"\\012\".'b', \\\n     './<x.csv' using 1:3\n") == "");
  CHECK(gnuplot_script_problem("set title 'a''''b'\n") != "");        // gnuplot reads this as two strings
  CHECK(gnuplot_script_problem("plot '<id > x' using 1:2\n") != "");  // runs id
  CHECK(gnuplot_script_problem("set output '|id > x'\n") != "");      // pipes into id
  CHECK(gnuplot_script_problem("plot 'a.csv' using 1:2, '$x' using 1:2\n") != "");
  CHECK(gnuplot_script_problem("# Renders x\nsystem(\"id\")\n") != "");
  CHECK(gnuplot_script_problem("# Renders x \\\nset title 'a'\n") != "");  // a comment continued
  CHECK(gnuplot_script_problem("set title 'a\n") != "");                   // string open at the line's end
  CHECK(gnuplot_script_problem("set title \"`id`\"\n") != "");             // substituted in double quotes
  CHECK(gnuplot_script_problem("set title 'a'; system('id')\n") != "");
  CHECK(gnuplot_script_problem("set title system('id')\n") != "");
  CHECK(gnuplot_script_problem("set title 'a\rb'\n") != "");
  CHECK(gnuplot_script_problem("set title `id`\n") != "");
}

TEST_CASE("plot: eval --trace --plot with a trial named to break out of the script runs no command", "[plot][cli]") {
  const Hostile h = GENERATE(from_range(hostile_names()));
  INFO(h.what);
  const auto dir = test::scratch_dir("plot_hostile");
  const fs::path trial = dir / (h.name + ".csv");
  SyntheticOptions o;
  o.duration_s = 1;
  write_csv_trial(make_synthetic_trial(o), trial.string());
  const fs::path trace = dir / "tr";
  const auto r = test::run_cli("eval --data " + sh(trial.string()) + " --filter madgwick --threads 1 --trace " +
                               sh(trace.string()) + " --plot");
  if (r.out.find("gnuplot is not installed") != std::string::npos) {
    WARN("gnuplot is absent: eval --plot not tested (the next test checks the scripts)");
    fs::remove_all(dir);
    return;
  }
  INFO(r.out);
  CHECK_FALSE(injected_below(dir));
  CHECK_FALSE(fs::exists("INJECTED"));
  REQUIRE(r.code == 0);
  const fs::path base = trace / (h.name + ".madgwick.trace");
  const std::string script = test::file_text(base.string() + ".gp");
  CHECK(test::gnuplot_script_problem(script) == "");
  CHECK(fs::file_size(base.string() + ".png") > 1000);  // gnuplot found the trace by its exact name
  fs::remove_all(dir);
}

TEST_CASE("plot: hostile titles, labels, series and file names stay text in every kind of figure", "[plot]") {
  const Hostile h = GENERATE(from_range(hostile_names()));
  INFO(h.what);
  const auto dir = test::scratch_dir("plot_hostile_figures");
  const std::string& t = h.name;
  // Data files named after the text too: gnuplot must open them by their exact name.
  const fs::path csv = dir / (t + ".csv");
  write_text(csv, "x,a,b\n0,1,2\n1,2,1\n");
  const fs::path cells = dir / (t + ".cells.dat");
  write_text(cells, "0 0 1\n0 1 5\n\n1 0 30\n1 1 100\n");

  LinePlot line;
  line.title = line.x_label = line.y_label = t;
  line.data_csv = csv.string();
  line.series = {t, t + "2"};
  line.off_scale = {t};
  line.shaded = {{0.0, 0.5}};
  line.x_scale = 100.0;
  line.threshold = 20.0;
  const fs::path groups = dir / (t + ".groups.csv");
  write_text(groups, "index,group,a,a_min,a_max,b,b_min,b_max\n0,g,1,0.5,2,2,1,3\n1,h,3,2,4,1,0.5,1.5\n");
  BarPlot bar;
  bar.title = bar.y_label = bar.x_label = bar.note = t;
  bar.data_csv = groups.string();
  bar.categories = {t, t};
  bar.series = {t, t + "2"};
  HeatMapFigure maps;
  maps.title = maps.x_label = maps.y_label = maps.value_label = t;
  maps.x_ticks = {t, t};
  maps.y_ticks = {t, t};
  maps.threshold = 20.0;
  maps.panels = {HeatMap{t, cells.string(), ""}, HeatMap{t, cells.string(), t}};
  StripChart strip;
  strip.title = t;
  strip.data_csv = csv.string();
  strip.header = {"t", t, t + "2"};
  strip.panels = {{t}, {t, t + "2"}};
  strip.svg = true;

  const std::string base = (dir / (t + ".fig")).string();
  CHECK(test::gnuplot_script_problem(line_plot_script(line, base)) == "");
  CHECK(test::gnuplot_script_problem(bar_plot_script(bar, base)) == "");
  CHECK(test::gnuplot_script_problem(heat_map_script(maps, base)) == "");
  CHECK(test::gnuplot_script_problem(strip_chart_script(strip, base)) == "");
  // A data file in another folder is named by its absolute path, which holds the text too.
  CHECK(test::gnuplot_script_problem(line_plot_script(line, (dir / "sub" / "fig").string())) == "");

  if (!gnuplot_available()) {
    WARN("gnuplot is absent: the figures are not rendered");
  } else {
    CHECK_NOTHROW(render_line_plot(line, base + "-line"));
    CHECK_NOTHROW(render_bar_plot(bar, base + "-bar"));
    CHECK_NOTHROW(render_heat_maps(maps, base + "-maps"));
    CHECK_NOTHROW(render_strip_chart(strip, base + "-strip"));
    CHECK(fs::file_size(base + "-line.png") > 1000);
    CHECK(fs::file_size(base + "-maps.png") > 1000);
    CHECK_FALSE(injected_below(dir));
  }
  fs::remove_all(dir);
}

TEST_CASE("plot: gnuplot failing on a script is a RenderError naming the script and its log, which is kept", "[plot]") {
  if (!gnuplot_available()) {
    WARN("gnuplot is absent: its failure is not tested");
    return;
  }
  const fs::path dir = test::scratch_dir("plot_render_error");
  // The data file is never written: gnuplot finds no data and exits with an error.
  LinePlot plot;
  plot.title = "t";
  plot.data_csv = (dir / "absent.csv").string();
  plot.series = {"a"};
  const std::string base = (dir / "fig").string();
  try {
    render_line_plot(plot, base);
    FAIL("no RenderError");
  } catch (const RenderError& e) {
    const std::string what = e.what();
    CHECK_THAT(what, Catch::StartsWith("gnuplot failed on fig.gp: "));
    CHECK_THAT(what, Catch::Contains("absent.csv"));  // gnuplot's first log line names the file
    CHECK_THAT(what, Catch::EndsWith(" (see fig.gp.log)"));
  }
  CHECK(fs::exists(base + ".gp"));
  CHECK(fs::exists(base + ".gp.log"));
  fs::remove_all(dir);
}

// ---- The figure style (figure_style.hpp, docs/figures.md) in the scripts every figure writes.

namespace {

/// The (colour, dash, width) of each series of a script's plot commands, in the order drawn:
/// read back from "lw W lc rgb '#RRGGBB' dt D".
struct DrawnSeries {
  std::string colour;
  int dash = 0;
  double width = 0.0;
  std::string title;
};
std::vector<DrawnSeries> drawn_series(const std::string& script, const std::string& until = "set terminal svg") {
  std::vector<DrawnSeries> out;
  const std::string text = script.substr(0, script.find(until));
  for (std::size_t at = 0; (at = text.find(" lw ", at)) != std::string::npos; ++at) {
    DrawnSeries d;
    std::size_t end = 0;
    d.width = std::stod(text.substr(at + 4), &end);
    const std::size_t lc = text.find("lc rgb '", at);
    if (lc != at + 4 + end + 1) continue;  // a line of the contour or another kind
    d.colour = text.substr(lc + 8, 7);
    const std::size_t dt = text.find("' dt ", lc);
    REQUIRE(dt == lc + 15);
    d.dash = std::stoi(text.substr(dt + 5));
    const std::size_t title = text.find(" title '", dt);
    const std::size_t eol = text.find('\n', dt);
    if (title < eol) d.title = text.substr(title + 8, text.find('\'', title + 8) - title - 8);
    out.push_back(d);
  }
  return out;
}

/// The filters of the project (afckf filters), as the figures see them.
const std::vector<std::string> kBuiltins = {"gyro", "accmag",      "valenti", "roetenberg", "madgwick",
                                            "mahony", "afckf", "afckf_paper", "vqf", "mekf"};

fs::path write_trace_file(const fs::path& path, double offset) {
  // 0..10 s at 10 Hz, evaluated from 2 to 8 s; the errors, a flag, a signal and one that
  // stays 0 (a bias the filter does not estimate: no flag).
  std::string text = "t,eval,q_w,q_x,q_y,q_z,roll_deg,pitch_deg,yaw_deg,err_roll_deg,err_pitch_deg,err_yaw_deg,"
                     "err_total_deg,err_heading_deg,err_inclination_deg,at_rest,gain,bias\n";
  for (int i = 0; i <= 100; ++i) {
    const double t = 0.1 * i;
    const double e = offset + std::sin(t);
    text += format_exact(t) + "," + (t >= 2.0 - 1e-9 && t <= 8.0 + 1e-9 ? "1" : "0") + ",1,0,0,0,0,0,0,0,0,0," +
            format_exact(std::abs(e)) + "," + format_exact(std::abs(e)) + ",0.5," + (i % 20 < 10 ? "1" : "0") + "," +
            format_exact(0.01 * i) + ",0\n";
  }
  write_text(path, text);
  return path;
}

}  // namespace

TEST_CASE("figure style: each built-in filter has its own colour, the emphasised ones thick and solid", "[plot]") {
  const std::vector<SeriesStyle> styles = series_styles(kBuiltins);
  std::vector<std::string> colours;
  for (const SeriesStyle& s : styles) colours.push_back(s.colour);
  std::sort(colours.begin(), colours.end());
  CHECK(std::unique(colours.begin(), colours.end()) == colours.end());  // ten distinct colours
  // The paper's filters and the state of the art: every one wider than every other filter.
  const std::vector<std::string> emphasised = {"valenti", "roetenberg", "madgwick", "afckf", "afckf_paper",
                                               "vqf", "mekf"};
  for (std::size_t i = 0; i < kBuiltins.size(); ++i) {
    INFO(kBuiltins[i]);
    const bool e = std::find(emphasised.begin(), emphasised.end(), kBuiltins[i]) != emphasised.end();
    CHECK(styles[i].emphasised == e);
    CHECK(emphasised_filter(kBuiltins[i]) == e);
    if (e) CHECK(styles[i].dash == 1);
    for (std::size_t j = 0; j < kBuiltins.size(); ++j)
      if (e && !styles[j].emphasised) CHECK(styles[i].width > styles[j].width);
  }
  // The same filter looks the same in any figure, whatever else it shows.
  CHECK(series_styles({"vqf"})[0].colour == series_styles({"accmag", "mahony", "vqf"})[2].colour);
  CHECK(filter_style("my_filter").colour == filter_style("my_filter").colour);
}

TEST_CASE("figure style: unknown filters beside the built-ins still differ in colour or dash", "[plot]") {
  std::vector<std::string> names = kBuiltins;
  for (int i = 0; i < 15; ++i) names.push_back("custom_" + std::to_string(i));
  const std::vector<SeriesStyle> styles = series_styles(names);
  for (std::size_t i = 0; i < styles.size(); ++i)
    for (std::size_t j = i + 1; j < styles.size(); ++j) {
      INFO(names[i] << " and " << names[j]);
      CHECK_FALSE((styles[i].colour == styles[j].colour && styles[i].dash == styles[j].dash));
    }
}

TEST_CASE("figure style: the y range follows the emphasised filters and names those it clips", "[plot]") {
  // madgwick and vqf within +-2 (a sine and a cosine), mekf within +-1.5 but 3 % of it at 5,
  // accmag at +-70, afckf diverging to -40: neither accmag nor afckf may set the range.
  std::vector<double> a, b, c, d, e;
  for (int i = 0; i < 1000; ++i) {
    a.push_back(2.0 * std::sin(0.01 * i));
    b.push_back(1.0 * std::cos(0.013 * i));
    c.push_back(70.0 * std::sin(0.02 * i));
    d.push_back(-0.04 * i);
    e.push_back(i % 100 < 3 ? 5.0 : 1.5 * std::sin(0.03 * i));
  }
  const YRange r = robust_y_range({"madgwick", "vqf", "accmag", "afckf", "mekf"}, {a, b, c, d, e});
  // From the 0.5th to the 99.5th percentile of +-2 (mekf's 3 % at 5 above its 99.5th are
  // not: it is 5), padded by 10 % of the span: mekf's 5 sets the top, madgwick's -2 the bottom.
  CHECK(r.lo < -2.0);
  CHECK(r.lo > -3.0);
  CHECK(r.hi > 5.0);
  CHECK(r.hi < 6.0);
  // afckf (emphasised) stays drawn, named; accmag (mostly outside) is not drawn, named.
  CHECK(r.off_scale == std::vector<std::string>{"afckf"});
  CHECK(r.hidden == std::vector<std::string>{"accmag"});
  CHECK(off_scale_note(r.off_scale, r.hidden) == "off scale: afckf; off scale, not drawn: accmag");
  // No emphasised filter: every series sets it, and none is off scale.
  const YRange all = robust_y_range({"gyro", "accmag"}, {a, c});
  // +-70 padded by 10 % of its span of 140: 84.
  CHECK(all.hi > 83.0);
  CHECK(all.hi < 85.0);
  CHECK(all.off_scale.empty());
  CHECK(all.hidden.empty());

  LinePlot p;
  p.title = "Fig. 2";
  p.x_label = "time (s)";
  p.y_label = "yaw error (deg)";
  p.data_csv = "fig.csv";
  p.series = {"madgwick", "vqf", "accmag", "gyro"};
  p.y_min = r.lo;
  p.y_max = r.hi;
  p.off_scale = {"gyro"};
  p.hidden = r.hidden;
  p.shaded = {{1.0, 9.0}};
  const std::string script = line_plot_script(p, "fig");
  CHECK(test::gnuplot_script_problem(script) == "");
  CHECK_THAT(script, Catch::Contains("'shaded: evaluated phase; off scale: gyro; off scale, not drawn: accmag'"));
  CHECK_THAT(script, Catch::Contains("set object 1 rect from first 1, graph 0 to first 9, graph 1 behind"));
  CHECK_THAT(script, Catch::Contains("set yrange [" + script::number(r.lo) + ":" + script::number(r.hi) + "]"));
  // Drawn thin first (gyro), then the emphasised on top; each in its filter's style; accmag not.
  const std::vector<DrawnSeries> drawn = drawn_series(script);
  REQUIRE(drawn.size() == 3);
  CHECK(drawn[0].title == "gyro");
  CHECK(drawn[0].colour == filter_style("gyro").colour);
  CHECK(drawn[1].colour == filter_style("madgwick").colour);
  CHECK(drawn[2].colour == filter_style("vqf").colour);
  CHECK(drawn[2].width > drawn[0].width);
}

TEST_CASE("figure style: a line plot of every built-in filter has no two series alike", "[plot]") {
  LinePlot p;
  p.data_csv = "fig.csv";
  p.series = kBuiltins;
  const std::vector<DrawnSeries> drawn = drawn_series(line_plot_script(p, "fig"));
  REQUIRE(drawn.size() == kBuiltins.size());
  for (std::size_t i = 0; i < drawn.size(); ++i)
    for (std::size_t j = i + 1; j < drawn.size(); ++j) CHECK(drawn[i].colour != drawn[j].colour);
}

TEST_CASE("figure style: the group chart is points with their spread on a log axis, one style per filter",
          "[plot]") {
  BarPlot p;
  p.title = "BROAD";
  p.y_label = "total RMSE (deg)";
  p.data_csv = "chart.csv";
  p.series = {"vqf", "afckf", "gyro"};
  p.categories = {"all (22)", "slow (7)", "fast (5)", "tapping (2)"};
  p.note = "not drawn: mahony";
  const std::string script = bar_plot_script(p, "chart");
  CHECK(test::gnuplot_script_problem(script) == "");
  CHECK_THAT(script, Catch::Contains("set logscale y"));
  CHECK_THAT(script, Catch::Contains("set xrange [-0.6:3.6]\nset xtics ('all (22)' 0, 'slow (7)' 1, 'fast (5)' 2, 'tapping (2)' 3)"));
  CHECK_THAT(script, Catch::Contains("'not drawn: mahony'"));
  // vqf's value, low and high are columns 3-5, afckf's 6-8, gyro's 9-11.
  CHECK_THAT(script, Catch::Contains("using (column(1)-0.35):3:4:5"));
  CHECK_THAT(script, Catch::Contains("using (column(1)+0.35):9:10:11"));
  const std::vector<DrawnSeries> drawn = drawn_series(script);
  REQUIRE(drawn.size() == 3);
  CHECK(drawn[0].title == "gyro");  // thin first
  CHECK(drawn[1].colour == filter_style("vqf").colour);
  CHECK(drawn[2].colour == filter_style("afckf").colour);
}

TEST_CASE("figure style: heat maps use viridis and one colour box for the figure", "[plot]") {
  HeatMapFigure f;
  f.title = "Study a (damaged-rotor)";
  f.x_label = "x (%)";
  f.y_label = "y (Hz)";
  f.value_label = "median over seeds of total RMSE (deg)";
  f.x_ticks = {"0", "1"};
  f.y_ticks = {"0", "1"};
  f.panels = {HeatMap{"a", "a.dat", ""}, HeatMap{"b", "b.dat", ""}, HeatMap{"c", "c.dat", ""},
              HeatMap{"d", "d.dat", ""}, HeatMap{"e", "e.dat", ""}};
  const std::string script = heat_map_script(f, "maps");
  CHECK(test::gnuplot_script_problem(script) == "");
  CHECK_THAT(script, Catch::Contains(viridis_palette()));
  CHECK_THAT(script, Catch::Contains("'#440154'"));  // viridis' ends
  CHECK_THAT(script, Catch::Contains("'#FDE725'"));
  const std::string png = script.substr(0, script.find("set terminal svg"));
  auto count = [&png](const std::string& what) {
    std::size_t n = 0;
    for (std::size_t at = 0; (at = png.find(what, at)) != std::string::npos; ++at) ++n;
    return n;
  };
  CHECK(count("set colorbox user") == 1);  // the last panel carries the figure's one box
  CHECK(count("unset colorbox") == 4);
  // One pair of axis labels for the figure, not one per panel.
  CHECK(count("\nset xlabel") == 0);
  CHECK(count("\nset ylabel") == 0);
  CHECK(count("set label 3 'x (%)' at screen") == 1);
  CHECK(count("set label 4 'y (Hz)' at screen 0.025, screen 0.5 center rotate by 90") == 1);
}

TEST_CASE("plot: a trace's strip chart ends at its last time, shades its evaluated phase, steps its flags",
          "[plot]") {
  const auto dir = test::scratch_dir("plot_strip_style");
  const fs::path trace = write_trace_file(dir / "trial.vqf.trace.csv", 0.0);
  const StripChart c = trace_strip_chart(trace.string(), {});
  CHECK(c.t_first == 0.0);
  CHECK(c.t_last == Approx(10.0).margin(1e-12));
  REQUIRE(c.evaluated.size() == 1);
  CHECK(c.evaluated[0].first == Approx(2.0).margin(1e-12));
  CHECK(c.evaluated[0].second == Approx(8.0).margin(1e-12));
  CHECK(c.flags == std::vector<std::string>{"at_rest"});
  REQUIRE(c.panels.size() == 3);  // the errors, then gain and bias
  CHECK(c.panels[1] == std::vector<std::string>{"gain"});
  CHECK(c.panels[2] == std::vector<std::string>{"bias"});
  const std::string script = strip_chart_script(c, (dir / "trial.vqf.trace").string());
  CHECK(test::gnuplot_script_problem(script) == "");
  CHECK_THAT(script, Catch::Contains("set xrange [0:10]"));
  CHECK_THAT(script, Catch::Contains("set object 1 rect from first 2, graph 0 to first 8, graph 1"));
  CHECK_THAT(script, Catch::Contains("using 1:(column(16)*0.7+0) with steps"));  // at_rest is column 16
  CHECK_THAT(script, Catch::Contains("set ytics ('at_rest' 0.35)"));
  if (gnuplot_available()) {
    render_strip_chart(c, (dir / "trial.vqf.trace").string());
    CHECK(fs::file_size(dir / "trial.vqf.trace.png") > 1000);
  }
  fs::remove_all(dir);
}

TEST_CASE("plot: afckf plot --compare overlays several filters' errors, each in its style", "[plot][cli]") {
  const auto dir = test::scratch_dir("plot_compare");
  const fs::path a = write_trace_file(dir / "trial.vqf.trace.csv", 0.0);
  const fs::path b = write_trace_file(dir / "trial.afckf.trace.csv", 0.2);
  const fs::path c = write_trace_file(dir / "trial.accmag.trace.csv", 60.0);
  CHECK(trace_filter_name(a.string()) == "vqf");
  CHECK(trace_filter_name((dir / "plain.csv").string()) == "plain");
  const CompareChart chart = trace_compare_chart({a.string(), b.string(), c.string()});
  CHECK(chart.filters == std::vector<std::string>{"vqf", "afckf", "accmag"});
  CHECK(chart.title == "trial: attitude error over time, 3 filters");
  REQUIRE(chart.ranges.size() == 3);
  CHECK(chart.ranges[0].hidden == std::vector<std::string>{"accmag"});  // 59-61 deg against 0-1.2
  CHECK(chart.ranges[0].off_scale.empty());
  CHECK(chart.ranges[0].hi < 2.0);
  CHECK(chart.ranges[2].off_scale.empty());  // inclination 0.5 for all three
  CHECK(chart.ranges[2].hidden.empty());
  const std::string script = compare_chart_script(chart, (dir / "cmp").string());
  CHECK(test::gnuplot_script_problem(script) == "");
  CHECK_THAT(script, Catch::Contains("'off scale, not drawn: accmag'"));
  const std::vector<DrawnSeries> drawn = drawn_series(script);
  REQUIRE(drawn.size() == 2 + 2 + 3);  // accmag hidden in the total and heading panels
  CHECK(drawn[0].colour == filter_style("vqf").colour);
  CHECK(drawn[1].colour == filter_style("afckf").colour);
  CHECK(drawn[4].colour == filter_style("accmag").colour);
  CHECK_THROWS_AS(trace_compare_chart({a.string()}), Error);

  const auto r = test::run_cli("plot " + sh(a.string()) + " " + sh(b.string()) + " --compare --out " +
                               sh((dir / "cmp").string()));
  if (r.out.find("gnuplot is not installed") == std::string::npos) {
    INFO(r.out);
    CHECK(r.code == 0);
    CHECK(fs::file_size(dir / "cmp.png") > 1000);
  }
  const auto no_out = test::run_cli("plot " + sh(a.string()) + " " + sh(b.string()) + " --compare");
  CHECK(no_out.code != 0);
  CHECK_THAT(no_out.out, Catch::Contains("--compare needs --out"));
  fs::remove_all(dir);
}

TEST_CASE("plot: eval --trace --plot with several filters writes each trial's comparison", "[plot][cli]") {
  if (!gnuplot_available()) {
    WARN("gnuplot is absent: eval --plot not tested");
    return;
  }
  const auto dir = test::scratch_dir("plot_eval_compare");
  SyntheticOptions o;
  o.name = "demo";
  o.duration_s = 2;
  write_csv_trial(make_synthetic_trial(o), (dir / "demo.csv").string());
  const auto r = test::run_cli("eval --data " + sh((dir / "demo.csv").string()) +
                               " --filter vqf,madgwick --threads 1 --trace " + sh((dir / "tr").string()) + " --plot");
  INFO(r.out);
  REQUIRE(r.code == 0);
  CHECK(fs::file_size(dir / "tr" / "demo.compare.png") > 1000);
  const std::string script = test::file_text(dir / "tr" / "demo.compare.gp");
  CHECK(test::gnuplot_script_problem(script) == "");
  CHECK_THAT(script, Catch::Contains("lc rgb '" + filter_style("vqf").colour + "'"));
  CHECK_THAT(script, Catch::Contains("lc rgb '" + filter_style("madgwick").colour + "'"));
  fs::remove_all(dir);
}

TEST_CASE("figure style: a sweep profile is on a log axis with its failure threshold dashed across", "[plot]") {
  LinePlot p;
  p.data_csv = "profile.csv";
  p.series = {"vqf", "afckf"};
  p.log_y = true;
  p.threshold = 20.0;
  p.x_scale = 100.0;  // a fraction shown in %
  const std::string script = line_plot_script(p, "profile");
  CHECK(test::gnuplot_script_problem(script) == "");
  CHECK_THAT(script, Catch::Contains("set logscale y\n"));
  CHECK_THAT(script, Catch::Contains("set arrow 1 from graph 0, first 20 to graph 1, first 20 nohead dt 2"));
  CHECK_THAT(script, Catch::Contains("'profile.csv' using (column(1)*100):2 with lines"));
}
