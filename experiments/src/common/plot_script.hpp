#pragma once
// The pieces every gnuplot script of plot.cpp and trace_chart.cpp is written with: the
// quoting that keeps each name one string expression, file references, the header comment
// and the gnuplot run. Internal to the figure code; plot.hpp is the interface.

#include <string>
#include <utility>
#include <vector>

namespace afckf::cli::script {

/// `s` as a gnuplot string expression that reads back as exactly `s` and that nothing in `s`
/// can end early or leave (see plot.cpp).
std::string quoted(const std::string& s);
/// A file name as a gnuplot string: a relative name gnuplot would give a meaning ("<cmd",
/// "|cmd", "$x", "-", "+") gets "./" in front.
std::string quoted_file(const std::string& file);
/// `s` fit for a comment line: printable, control characters and invalid UTF-8 as \xNN.
std::string comment_text(const std::string& s);
/// How a script written at `out_base` names `file`: by name in the same folder, else absolute.
std::string reference(const std::string& file, const std::string& out_base);
std::string output_name(const std::string& out_base);
/// The first line of every script: what it draws and how to run it again.
std::string script_header(const std::string& out_base, const std::string& data);
/// A number as a script writes it (10 significant digits).
std::string number(double v);
/// "set label N 'text' at screen X, screen Y ..." of a note, or "unset label N" when empty.
std::string note_label(int id, const std::string& text, double x, double y, const char* align = "left");
/// Writes the script and runs gnuplot on it in its folder; throws RenderError on failure.
void write_and_run(const std::string& script_path, const std::string& text);

}  // namespace afckf::cli::script
