#pragma once
// The paper's tables (rows yaw/pitch/roll, one column per filter) in Markdown, CSV and
// LaTeX (booktabs), with the paper's published numbers beside ours.

#include <array>
#include <map>
#include <optional>
#include <string>
#include <vector>

namespace afckf::cli {

/// A statistic over seeds: mean with min–max spread.
struct Spread {
  double mean = 0.0, min = 0.0, max = 0.0;
  int n = 0;
  int failed = 0;  ///< values that are NaN (failed runs, metrics.hpp): then mean, min, max are NaN
};
Spread spread_of(const std::vector<double>& values);

/// A table's numbers: NaN, a failed run or a mean over one (metrics.hpp), is the word
/// "failed" in every format (Markdown and LaTeX via table_number, CSV via csv_number),
/// never a number and never left out.
std::string csv_number(double v);

/// One of the paper's Tables I–IV: rows yaw, pitch, roll (in that order, as printed).
struct AxisTable {
  std::string id;       ///< "I", "II", ...
  std::string caption;  ///< e.g. "RMS error (deg) [case: damaged rotor]"
  std::vector<std::string> filters;
  std::array<std::vector<Spread>, 3> rows;  ///< [0] yaw, [1] pitch, [2] roll; one per filter
};
inline constexpr std::array<const char*, 3> kAxisRowNames = {"Yaw (ψ°)", "Pitch (θ°)", "Roll (ϕ°)"};

/// The paper's published numbers for one table: filter label → {yaw, pitch, roll}.
struct PaperTable {
  std::string id;
  std::vector<std::pair<std::string, std::array<double, 3>>> columns;
};
/// Tables I–IV of Solanki & de Visser 2022 (real Bebop 2 flights). Throws std::logic_error
/// on other ids (the ids are the program's own, never a user's).
const PaperTable& paper_table(const std::string& id);
/// The paper's labels for our registry names (madgwick → Madgwick, valenti →
/// Complementary, roetenberg → Kalman), and for the two AFCKFs ("AFCKF as printed" for
/// afckf_paper, "AFCKF, extended" for afckf, this project's defaults); empty for others.
std::string paper_label(const std::string& filter);

std::string table_markdown(const AxisTable& table, int digits);
std::string paper_table_markdown(const PaperTable& paper, const std::string& caption);
std::string table_csv(const AxisTable& table);
std::string table_latex(const AxisTable& table, int digits);

/// Table V: time per step.
struct TimingRow {
  std::string filter;
  double ns_per_sample = 0.0;
};
std::string timing_markdown(const std::vector<TimingRow>& rows);
std::string timing_csv(const std::vector<TimingRow>& rows);
std::string timing_latex(const std::vector<TimingRow>& rows);

/// A simple table of labelled rows (used by `afckf broad`): header, rows of numbers.
struct NumberTable {
  std::string caption;
  std::vector<std::string> columns;  ///< first column is the row label
  std::vector<std::pair<std::string, std::vector<double>>> rows;
  /// For a program reading the CSV: when not empty, one per row, the row's name and the
  /// number of trials it summarises (none: an empty cell, e.g. the worst group, which differs
  /// per column). CSV then starts each row with `key_column` and n_trials instead of the
  /// label, which may carry the count for a reader ("slow_rotation (2)") in Markdown and LaTeX.
  std::vector<std::pair<std::string, std::optional<std::size_t>>> keys = {};
  std::string key_column = "group";
};
std::string number_table_markdown(const NumberTable& t, int digits);
/// CSV: labels and column names holding a comma, quote or line break are quoted (csv_field).
std::string number_table_csv(const NumberTable& t);
/// `s` as one CSV field: as is, or in double quotes (inner quotes doubled) when it holds a
/// comma, quote or line break (RFC 4180).
std::string csv_field(const std::string& s);
std::string number_table_latex(const NumberTable& t, int digits);

std::string latex_escape(const std::string& s);

}  // namespace afckf::cli
