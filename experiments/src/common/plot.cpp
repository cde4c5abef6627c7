#include "common/plot.hpp"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include "afckf/core/error.hpp"
#include "afckf/core/io.hpp"
#include "afckf/core/output.hpp"
#include "afckf/core/text.hpp"
#include "common/figure_style.hpp"
#include "common/plot_script.hpp"

namespace afckf::cli {

namespace script {

namespace {

/// `file` as a script names it to gnuplot: a relative name that does not start with a
/// letter, digit, '_' or '.' gets "./" in front, since gnuplot gives names of such starts a
/// meaning ("<cmd" plots the output of a shell command, "|cmd" as an output pipes into
/// one, "$name" is a datablock, "-" standard input, "+" a pseudo-file).
std::string file_argument(const std::string& file) {
  const unsigned char c = file.empty() ? 0 : static_cast<unsigned char>(file.front());
  const bool plain =
      c == '/' || c == '_' || c == '.' || (c >= '0' && c <= '9') || (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z');
  return plain ? file : "./" + file;
}

/// POSIX shell single quoting: nothing is special inside but the quote itself (a newline
/// included).
std::string shell_quoted(const std::string& s) {
  std::string out = "'";
  for (char c : s) out += (c == '\'') ? std::string("'\\''") : std::string(1, c);
  return out + "'";
}

/// ": <first line gnuplot wrote to its log>", or "" when it wrote none.
std::string first_log_line(const std::string& log_path) {
  std::ifstream in(log_path);
  std::string line;
  while (std::getline(in, line))
    if (!trim(line).empty()) return ": " + excerpt(trim(line), std::string::npos);
  return "";
}

/// Runs the script in its own folder (its file names are relative to it, see reference()),
/// so that it renders into whichever folder holds it: the staging folder of a command's
/// output, and the final folder when a user runs it again.
void run_gnuplot(const std::string& script_path) {
  const std::filesystem::path script(script_path);
  const std::string folder = script.has_parent_path() ? script.parent_path().string() : ".";
  const std::string name = script.filename().string();
  const std::string cmd =
      // "--" and "./": a folder or script name that starts with '-' is not an option.
      "cd -- " + shell_quoted(folder) + " && gnuplot " + shell_quoted("./" + name) + " 2>" +
      shell_quoted(name + ".log");
  const int rc = std::system(cmd.c_str());
  if (rc != 0)
    throw RenderError("gnuplot failed on " + excerpt(name, std::string::npos) + first_log_line(script_path + ".log") +
                      " (see " + excerpt(name, std::string::npos) + ".log)");
  std::remove((script_path + ".log").c_str());
}

}  // namespace

/// `s` as a gnuplot string expression that reads back as exactly `s` and that nothing in `s`
/// can end early or leave: runs of ordinary bytes single-quoted (gnuplot substitutes no
/// backquoted command and no @macro there), and each control character (which a
/// single-quoted string cannot hold: a newline would end the statement) and each quote
/// (gnuplot 5.4 misreads the doubled '' when two follow each other) as an octal escape in a
/// double-quoted string that holds escapes only (so no backquote), joined with gnuplot's '.'
/// operator: "a\nb" is 'a'."\012".'b'. Every text a script holds (titles, labels, series
/// and file names) goes through this, file names through file_argument first; comments
/// through comment_text.
std::string quoted(const std::string& s) {
  auto escaped = [](unsigned char c) { return c < 0x20 || c == 0x7f || c == '\''; };
  std::string out;
  std::size_t i = 0;
  do {
    if (!out.empty()) out += '.';
    if (i < s.size() && escaped(static_cast<unsigned char>(s[i]))) {
      out += '"';
      for (; i < s.size() && escaped(static_cast<unsigned char>(s[i])); ++i) {
        const unsigned char c = static_cast<unsigned char>(s[i]);
        out += '\\';
        out += static_cast<char>('0' + (c >> 6));
        out += static_cast<char>('0' + ((c >> 3) & 7));
        out += static_cast<char>('0' + (c & 7));
      }
      out += '"';
    } else {
      out += '\'';
      for (; i < s.size() && !escaped(static_cast<unsigned char>(s[i])); ++i) out += s[i];
      out += '\'';
    }
  } while (i < s.size());
  return out;
}

/// A file name as a gnuplot string: quoted(file_argument(file)).
std::string quoted_file(const std::string& file) { return quoted(file_argument(file)); }

/// `s` fit for a comment line of a script: printable, every control character and invalid
/// UTF-8 byte written as \xNN (excerpt, uncut), so that no name ends the comment and
/// becomes a command.
std::string comment_text(const std::string& s) { return excerpt(s, std::string::npos); }

/// How a script written at `out_base` names `file`: by its name when both are in one folder
/// (the script runs there, and the folder stays usable when moved into place), else by its
/// absolute path.
std::string reference(const std::string& file, const std::string& out_base) {
  const std::filesystem::path f = std::filesystem::absolute(file).lexically_normal();
  const std::filesystem::path b = std::filesystem::absolute(out_base).lexically_normal();
  return f.parent_path() == b.parent_path() ? f.filename().string() : f.string();
}

std::string output_name(const std::string& out_base) { return std::filesystem::path(out_base).filename().string(); }

/// The first line of every script: what it draws and how to run it again.
std::string script_header(const std::string& out_base, const std::string& data) {
  const std::string name = output_name(out_base);
  return "# Renders " + comment_text(name) + ".png/.svg from " + comment_text(reference(data, out_base)) +
         "; file names are relative to this script's folder: run it there (gnuplot " + comment_text(name) + ".gp)\n";
}

std::string number(double v) {
  std::ostringstream os;
  os.precision(10);
  os << v;
  return os.str();
}

std::string note_label(int id, const std::string& text, double x, double y, const char* align) {
  if (text.empty()) return "unset label " + std::to_string(id) + "\n";
  return "set label " + std::to_string(id) + " " + quoted(text) + " at screen " + number(x) + ", screen " +
         number(y) + " " + align + " front noenhanced\n";
}

void write_and_run(const std::string& script_path, const std::string& text) {
  write_file_atomic(script_path, text);
  run_gnuplot(script_path);
}

}  // namespace script

using namespace script;

namespace {

/// The plot body once per terminal: PNG, then SVG (a multiplot cannot be replotted).
std::string terminals(const std::string& out_base, const std::string& body, int width, int height) {
  const std::string name = output_name(out_base);
  const std::string size = std::to_string(width) + "," + std::to_string(height);
  return "set terminal pngcairo size " + size + " enhanced font 'sans,11'\nset output " + quoted_file(name + ".png") +
         "\n" + body + "set terminal svg size " + size + " enhanced font 'sans,11' background rgb 'white'\nset output " +
         quoted_file(name + ".svg") + "\n" + body + "unset output\n";
}

/// The notes under a figure, joined: what is shaded, what is off scale, the caller's note.
std::string joined_notes(const std::vector<std::string>& notes) {
  std::string out;
  for (const std::string& n : notes)
    if (!n.empty()) out += (out.empty() ? "" : "; ") + n;
  return out;
}

}  // namespace

bool gnuplot_available() { return std::system("gnuplot --version >/dev/null 2>&1") == 0; }

std::string line_plot_script(const LinePlot& p, const std::string& out_base) {
  const std::vector<SeriesStyle> styles = series_styles(p.series, p.series_are_filters);
  std::ostringstream body;
  body << "set datafile separator ','\nset key autotitle columnheader\nset key outside right top noenhanced\n"
       << "set grid\nset bmargin 5\nset title " << quoted(p.title) << " noenhanced\nset xlabel " << quoted(p.x_label)
       << " noenhanced\nset ylabel " << quoted(p.y_label) << " noenhanced\nset autoscale xfix\n";
  if (p.log_y) body << "set logscale y\nset mytics 10\n";
  if (p.y_min < p.y_max) body << "set yrange [" << number(p.y_min) << ":" << number(p.y_max) << "]\n";
  if (p.threshold > 0.0)
    body << "set arrow 1 from graph 0, first " << number(p.threshold) << " to graph 1, first " << number(p.threshold)
         << " nohead dt 2 lw 1.5 lc rgb 'black' front\n";
  body << shading_objects(p.shaded)
       << note_label(1, joined_notes({p.shaded.empty() ? "" : kShadeNote, p.note, off_scale_note(p.off_scale, p.hidden)}), 0.01,
                     0.025)
       << "plot ";
  bool first = true;
  for (std::size_t i : draw_order(styles)) {
    if (std::find(p.hidden.begin(), p.hidden.end(), p.series[i]) != p.hidden.end()) continue;
    body << (first ? "" : ", \\\n     ") << quoted_file(reference(p.data_csv, out_base)) << " using "
         << (p.x_scale == 1.0 ? std::string("1") : "(column(1)*" + number(p.x_scale) + ")") << ":" << (i + 2)
         << " with lines " << line_spec(styles[i]) << " title " << quoted(p.series[i]) << " noenhanced";
    first = false;
  }
  if (first) body << "NaN notitle";  // every series hidden: the axes and the note alone
  body << "\n";
  return script_header(out_base, p.data_csv) + terminals(out_base, body.str(), 1300, 640);
}

void render_line_plot(const LinePlot& p, const std::string& out_base) {
  write_and_run(out_base + ".gp", line_plot_script(p, out_base));
}

std::string bar_plot_script(const BarPlot& p, const std::string& out_base) {
  const std::vector<SeriesStyle> styles = series_styles(p.series);
  const std::size_t n = p.series.size();
  // The series of a category side by side over 0.7 of a category's width.
  const double step = n > 1 ? 0.7 / static_cast<double>(n - 1) : 0.0;
  std::ostringstream body;
  body << "set datafile separator ','\nset key autotitle columnheader\nset key outside right top noenhanced\n"
       << "set grid ytics mytics\nset xtics rotate by 30 right noenhanced\nset bmargin 9\n";
  if (!p.categories.empty()) {
    body << "set xrange [-0.6:" << number(static_cast<double>(p.categories.size()) - 0.4) << "]\nset xtics (";
    for (std::size_t i = 0; i < p.categories.size(); ++i) body << (i ? ", " : "") << quoted(p.categories[i]) << " " << i;
    body << ")\n";
  }
  body << "set title " << quoted(p.title)
       << " noenhanced\nset xlabel " << quoted(p.x_label) << " noenhanced\nset ylabel " << quoted(p.y_label)
       << " noenhanced\n"
       << (p.log_y ? "set logscale y\nset mytics 10\n" : "set yrange [0:*]\n") << note_label(1, p.note, 0.01, 0.025)
       << "plot ";
  bool first = true;
  for (std::size_t i : draw_order(styles)) {
    const double offset = static_cast<double>(i) * step - 0.35 * (n > 1);
    const std::size_t c = 3 + 3 * i;  // value, low, high
    body << (first ? "" : ", \\\n     ") << quoted_file(reference(p.data_csv, out_base)) << " using (column(1)"
         << (offset < 0 ? "-" : "+") << number(std::abs(offset)) << "):" << c << ":" << c + 1 << ":" << c + 2
         << " with yerrorbars pt " << styles[i].point << " ps 1.3 "
         << line_spec(styles[i]) << " title " << quoted(p.series[i]) << " noenhanced";
    first = false;
  }
  body << "\n";
  return script_header(out_base, p.data_csv) + terminals(out_base, body.str(), 1400, 700);
}

void render_bar_plot(const BarPlot& p, const std::string& out_base) {
  write_and_run(out_base + ".gp", bar_plot_script(p, out_base));
}

namespace {

/// Labels of every k-th cell, as many as fit side by side: about 90 characters across a
/// single map, 40 across a panel of several (at font size 10).
std::string cell_ticks(const char* axis, const std::vector<std::string>& labels, std::size_t label_room) {
  std::size_t chars = 0;
  for (const std::string& l : labels) {
    // A label of two lines is as wide as its longer one.
    const std::size_t nl = std::min(l.find('\n'), l.size());
    chars += std::max(nl, l.size() - std::min(l.size(), nl + 1)) + 2;
  }
  const std::size_t step = std::max<std::size_t>(1, (chars + label_room - 1) / label_room);
  std::string t = std::string("set ") + axis + "tics (";
  for (std::size_t i = 0; i < labels.size(); i += step) t += (i ? ", " : "") + quoted(labels[i]) + " " + std::to_string(i);
  return t + ")\n";
}

/// The threshold's contour of each panel, traced once into a table before plotting.
std::string contour_tables(const HeatMapFigure& f, const std::string& out_base) {
  const std::string name = output_name(out_base);
  std::ostringstream pre;
  pre << "set view map\nunset surface\nset contour base\nset cntrparam linear\nset cntrparam levels discrete "
      << number(f.threshold) << "\n";
  for (std::size_t i = 0; i < f.panels.size(); ++i)
    if (f.panels[i].no_contour_note.empty())
      pre << "set table " << quoted_file(name + ".contour" + std::to_string(i) + ".dat") << "\nsplot "
          << quoted_file(reference(f.panels[i].data_file, out_base)) << " using 1:2:3 with lines notitle\nunset table\n";
  pre << "unset contour\nset surface\n";
  return pre.str();
}

/// Panel i of a figure: its note, its title and its plot command; the last panel of several
/// carries the figure's one colour box (at the right edge of the page) and axis labels.
std::string heat_map_panel(const HeatMapFigure& f, std::size_t i, const std::string& out_base) {
  const std::size_t n = f.panels.size();
  const bool contour = !f.scattered && f.threshold > 0.0;
  const std::string& note = f.panels[i].no_contour_note;
  std::ostringstream body;
  if (n > 1 && i + 1 < n) body << "unset colorbox\n";
  if (n > 1 && i + 1 == n) {
    // The figure's one colour box and axis labels, drawn once, with the last panel.
    body << "set colorbox user origin screen 0.925, screen 0.15 size screen 0.016, screen 0.7\nset label 3 "
         << quoted(f.x_label) << " at screen 0.46, screen 0.02 center front noenhanced\nset label 4 "
         << quoted(f.y_label) << " at screen 0.025, screen 0.5 center rotate by 90 front noenhanced\n";
  }
  if (contour && !note.empty())
    body << "set label 1 " << quoted(note) << " at graph 0.97, graph 0.06 right front noenhanced boxed\n";
  else body << "unset label 1\n";
  body << "set title " << quoted(n > 1 ? f.panels[i].title : f.title) << " noenhanced\nplot "
       << quoted_file(reference(f.panels[i].data_file, out_base));
  if (f.scattered) body << " using 1:2:3 with points pt 7 ps 1.2 palette notitle";
  else body << " using 1:2:3 with image notitle";
  if (contour && note.empty()) {
    // Black on a white casing: visible on the dark and the light end of the colour map.
    const std::string table = quoted_file(output_name(out_base) + ".contour" + std::to_string(i) + ".dat");
    body << ", " << table << " using 1:2 with lines lw 4.5 lc rgb 'white' notitle, " << table
         << " using 1:2 with lines lw 2 lc rgb 'black' title " << quoted(format_exact(f.threshold) + " deg");
  }
  return body.str() + "\n";
}

}  // namespace

std::string heat_map_script(const HeatMapFigure& f, const std::string& out_base) {
  const std::size_t n = f.panels.size();
  const std::size_t columns = std::max<std::size_t>(1, std::min<std::size_t>(n, 4));
  const std::size_t rows = (n + columns - 1) / columns;
  const int width = n == 1 ? 800 : static_cast<int>(columns) * 420 + 170;
  const int height = n == 1 ? 620 : static_cast<int>(rows) * 340 + 120;
  const bool contour = !f.scattered && f.threshold > 0.0;
  std::ostringstream body;
  body << "set logscale cb\nset cbrange [" << number(f.value_min) << ":" << number(f.value_max) << "]\nset cblabel "
       << quoted(f.value_label) << " noenhanced\n"
       << viridis_palette() << "unset label 3\nunset label 4\n";
  // One map: its own axis labels; several: one pair for the figure (heat_map_panel).
  if (n == 1) body << "set xlabel " << quoted(f.x_label) << " noenhanced\nset ylabel " << quoted(f.y_label) << " noenhanced\n";
  else body << "unset xlabel\nunset ylabel\n";
  if (!f.scattered) {
    const std::size_t room = n == 1 ? 90 : 40;
    body << "set xrange [-0.5:" << number(static_cast<double>(f.x_ticks.size()) - 0.5) << "]\nset yrange [-0.5:"
         << number(static_cast<double>(f.y_ticks.size()) - 0.5) << "]\n"
         << cell_ticks("x", f.x_ticks, room) << cell_ticks("y", f.y_ticks, room);
  }
  body << (contour ? "set key bottom right box opaque\n" : "unset key\n") << "set style textbox opaque\n";
  if (n > 1) {
    // Panels fill the page up to the shared colour box at its right edge.
    const double right = 1.0 - 180.0 / width;
    body << "set multiplot layout " << rows << "," << columns << " margins 0.07, " << number(right) << ", "
         << number(70.0 / height) << ", " << number(1.0 - 60.0 / height) << " spacing 0.06, "
         << number(std::min(0.3, 90.0 / height)) << " title " << quoted(f.title) << " noenhanced\n";
  }
  for (std::size_t i = 0; i < n; ++i) body << heat_map_panel(f, i, out_base);
  if (n > 1) body << "unset multiplot\n";
  const std::string name = output_name(out_base);
  std::ostringstream script;
  script << "# Renders " << comment_text(name)
         << ".png/.svg from the .dat files beside it; file names are relative to this script's "
         << "folder: run it there (gnuplot " << comment_text(name) << ".gp)\n"
         << (contour ? contour_tables(f, out_base) : std::string()) << "set terminal pngcairo size " << width << ","
         << height << " enhanced font 'sans,10'\nset output " << quoted_file(name + ".png") << "\n"
         << body.str() << "set terminal svg size " << width << "," << height
         << " enhanced font 'sans,10' background rgb 'white'\nset output " << quoted_file(name + ".svg") << "\n"
         << body.str() << "unset output\n";
  return script.str();
}

void render_heat_maps(const HeatMapFigure& f, const std::string& out_base) {
  write_and_run(out_base + ".gp", heat_map_script(f, out_base));
}

}  // namespace afckf::cli
