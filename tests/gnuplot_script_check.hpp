#pragma once
// An independent reading of the gnuplot scripts afckf writes (experiments/src/common/plot.cpp),
// for the tests and the fuzz target that feed them hostile names: it does not use the
// generator's quoting, it re-reads the text the way gnuplot does and checks that every line
// is one of the statement forms the generator writes. Shared by tests/test_plot.cpp and
// tests/fuzz/fuzz_script_names.cpp.
//
// gnuplot's rules it relies on: a statement ends at a newline unless the line ends with a
// backslash (also inside a comment); ';' separates statements and '#' starts a comment
// outside strings; a single-quoted string holds any byte but a newline, with '' for a quote,
// and gnuplot substitutes nothing inside it; a double-quoted string knows backslash escapes,
// and gnuplot substitutes `commands` inside it; `...` and @macros outside strings are
// substituted too; '.' joins strings.

#include <algorithm>
#include <cctype>
#include <iterator>
#include <string>
#include <string_view>

namespace afckf::test {

namespace gnuplot_check_detail {

/// Every bare word of the statements plot.cpp writes. A word outside this list (system,
/// load, print, a function call...) is not one of them.
inline bool known_word(std::string_view w) {
  static constexpr std::string_view kWords[] = {
      "set",          "unset",    "plot",       "splot",    "replot",  "terminal",  "pngcairo",  "svg",     "size",
      "enhanced",     "font",     "background", "rgb",      "output",  "datafile",  "separator", "key",     "autotitle",
      "columnheader", "outside",  "right",      "top",      "bottom",  "box",       "opaque",    "grid",    "title",
      "noenhanced",   "notitle",  "xlabel",     "ylabel",   "cblabel", "xrange",    "yrange",    "cbrange", "using",
      "with",         "lines",    "lw",         "lc",       "style",   "data",      "histogram", "cluster", "gap",
      "fill",         "solid",    "border",     "boxwidth", "xtics",   "ytics",     "rotate",    "by",      "xtic",
      "view",         "map",      "surface",    "contour",  "base",    "cntrparam", "linear",    "levels",  "discrete",
      "table",        "logscale", "cb",         "palette",  "defined", "textbox",   "multiplot", "layout",  "label",
      "at",           "graph",    "front",      "boxed",    "image",   "points",    "pt",        "ps",      "every",
      "lmargin",      "rmargin",  "tmargin",    "bmargin",  "dt",      "object",    "rect",      "from",    "to",
      "first",        "behind",   "fc",         "fs",       "noborder", "mytics",   "autoscale", "xfix",    "steps",
      "column",       "yerrorbars", "colorbox", "user",     "origin",  "screen",    "margins",   "spacing", "left",
      "format",       "x",        "y",          "noytics",  "autofreq", "NaN",  "center",  "arrow",  "nohead"};
  return std::find(std::begin(kWords), std::end(kWords), w) != std::end(kWords);
}

inline bool control(unsigned char c) { return c < 0x20 || c == 0x7f; }

}  // namespace gnuplot_check_detail

/// What in `script` is not made only of plot.cpp's statement forms, or "" when nothing:
/// a control character other than the newline ending a line; a comment that is not a whole
/// line of printable text or that a trailing backslash continues; a statement that does not
/// start with set, unset, plot, splot or replot; a word outside the generator's keywords; a
/// string not closed on the line it opens or holding a quote (gnuplot misreads ''''); a
/// double-quoted string holding anything but octal escapes; a file name (of plot, splot, set
/// output, set table) that does not start with a letter, digit, '_', '.' or '/'; ';', '#',
/// '`', '@', '$', '!', '=' or any other operator outside strings.
inline std::string gnuplot_script_problem(std::string_view script) {
  using namespace gnuplot_check_detail;
  if (script.empty() || script.back() != '\n') return "the script does not end with a newline";
  bool continued = false;  // the previous line ended with a backslash
  std::size_t line_no = 0;
  std::string statement;  // its first word
  // The token before: a word, "," or "'" for a string; a view into `script` or a literal (a
  // std::string here trips GCC 12's false -Wrestrict at -O3 on assigning literals).
  std::string_view prev;
  for (std::size_t start = 0; start < script.size();) {
    const std::size_t end = script.find('\n', start);
    const std::string_view line = script.substr(start, end - start);
    start = end + 1;
    ++line_no;
    const std::string at = "line " + std::to_string(line_no) + ": ";
    for (unsigned char c : line)
      if (control(c)) return at + "control character " + std::to_string(c);
    if (!continued && !line.empty() && line.front() == '#') {
      if (line.back() == '\\') return at + "a comment continued onto the next line";
      continue;
    }
    if (continued && (line.empty() || line.front() != ' ')) return at + "a continuation line that is not indented";
    std::size_t i = 0;
    if (!continued) {
      while (i < line.size() && std::islower(static_cast<unsigned char>(line[i]))) ++i;
      const std::string_view word = line.substr(0, i);
      if ((word != "set" && word != "unset" && word != "plot" && word != "splot" && word != "replot") ||
          (i < line.size() && line[i] != ' '))
        return at + "a statement that does not start with set, unset, plot, splot or replot";
      statement = std::string(word);
      prev = word;
    }
    continued = false;
    while (i < line.size()) {
      const char c = line[i];
      if (c == ' ') {
        ++i;
      } else if (c == '\'') {
        // A file name of plot, splot, set output or set table: gnuplot reads "<cmd" as a
        // command to run, "|cmd" as one to pipe into, "$x" as a datablock, "-" and "+" as
        // pseudo-files and '' as the previous file.
        const bool file = ((statement == "plot" || statement == "splot") && (prev == statement || prev == ",")) ||
                          (statement == "set" && (prev == "output" || prev == "table"));
        const std::size_t from = i + 1;
        // gnuplot's '' for a quote inside a single-quoted string fails when two follow each
        // other: the scripts hold none.
        const std::size_t close = line.find('\'', from);
        if (close == std::string_view::npos) return at + "a single-quoted string not closed on its line";
        if (close + 1 < line.size() && line[close + 1] == '\'') return at + "a quote inside a single-quoted string";
        if (file) {
          const char first = close > from ? line[from] : '\0';
          if (!(std::isalnum(static_cast<unsigned char>(first)) || first == '_' || first == '.' || first == '/'))
            return at + "a file name gnuplot gives a meaning: '" + std::string(line.substr(from, close - from)) + "'";
        }
        i = close + 1;
        prev = "'";
      } else if (c == '"') {
        for (++i;; i += 4) {
          if (i >= line.size()) return at + "a double-quoted string not closed on its line";
          if (line[i] == '"') break;
          if (i + 3 >= line.size() || line[i] != '\\' || line[i + 1] < '0' || line[i + 1] > '3' || line[i + 2] < '0' ||
              line[i + 2] > '7' || line[i + 3] < '0' || line[i + 3] > '7')
            return at + "a double-quoted string that holds more than octal escapes";
        }
        ++i;
        prev = "'";
      } else if (std::isalpha(static_cast<unsigned char>(c)) || c == '_') {
        const std::size_t from = i;
        while (i < line.size() && (std::isalnum(static_cast<unsigned char>(line[i])) || line[i] == '_')) ++i;
        const std::string_view word = line.substr(from, i - from);
        if (!known_word(word)) return at + "unexpected word '" + std::string(word) + "'";
        prev = word;
      } else if (std::isdigit(static_cast<unsigned char>(c))) {
        while (i < line.size() && (std::isdigit(static_cast<unsigned char>(line[i])) || line[i] == '.')) ++i;
        if (i < line.size() && (line[i] == 'e' || line[i] == 'E')) {  // exponent of a number
          ++i;
          if (i < line.size() && (line[i] == '+' || line[i] == '-')) ++i;
          if (i >= line.size() || !std::isdigit(static_cast<unsigned char>(line[i]))) return at + "a malformed number";
          while (i < line.size() && std::isdigit(static_cast<unsigned char>(line[i]))) ++i;
        }
        prev = "0";
      } else if (c == '\\' && i + 1 == line.size()) {
        continued = true;
        ++i;
      } else if (std::string_view(",:()[]-+*.").find(c) != std::string_view::npos) {
        if (c != '.' || prev != "'") prev = line.substr(i, 1);  // '.' joins strings: the name goes on
        ++i;
      } else {
        return at + "unexpected character '" + std::string(1, c) + "' outside strings";
      }
    }
  }
  if (continued) return "the last line is continued";
  return "";
}

}  // namespace afckf::test
