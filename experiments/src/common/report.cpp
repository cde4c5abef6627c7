#include "common/report.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>
#include <stdexcept>

#include "afckf/core/params.hpp"
#include "common/cli_common.hpp"

namespace afckf::cli {

std::string csv_number(double v) { return std::isnan(v) ? std::string("failed") : format_exact(v); }

Spread spread_of(const std::vector<double>& values) {
  Spread s;
  if (values.empty()) return s;
  s.n = static_cast<int>(values.size());
  // A failed run's metric is NaN (metrics.hpp); min/max would drop it or not by position.
  for (double v : values) s.failed += std::isnan(v) ? 1 : 0;
  if (s.failed > 0) {
    s.mean = s.min = s.max = std::numeric_limits<double>::quiet_NaN();
    return s;
  }
  s.min = *std::min_element(values.begin(), values.end());
  s.max = *std::max_element(values.begin(), values.end());
  double sum = 0.0;
  for (double v : values) sum += v;  // fixed order: deterministic
  s.mean = sum / static_cast<double>(values.size());
  return s;
}

const PaperTable& paper_table(const std::string& id) {
  // Solanki & de Visser 2022, Tables I–IV (rows yaw, pitch, roll), real Bebop 2 flights.
  static const std::vector<PaperTable> tables = {
      {"I",
       {{"Madgwick", {143.5094, 2.7121, 3.2761}},
        {"Complementary", {164.8690, 2.0417, 2.7165}},
        {"Kalman", {150.4092, 2.4125, 3.0184}},
        {"AFCKF", {9.8865, 1.5717, 1.4599}}}},
      {"II",
       {{"Madgwick", {20591.4895, 6.9058, 6.9263}},
        {"Complementary", {27182.5512, 4.0811, 3.4681}},
        {"Kalman", {22415.3247, 5.5746, 5.5789}},
        {"AFCKF", {97.7493, 1.8775, 1.7705}}}},
      {"III",
       {{"Madgwick", {1.8073, 1.6893, 1.3670}},
        {"Complementary", {2.6526, 8.2690, 3.0333}},
        {"Kalman", {2.6571, 1.8590, 2.9042}},
        {"AFCKF", {2.4921, 2.0445, 2.0558}}}},
      {"IV",
       {{"Madgwick", {3.1942, 1.4312, 0.5101}},
        {"Complementary", {3.0433, 7.8106, 0.8680}},
        {"Kalman", {3.3033, 0.5657, 0.1548}},
        {"AFCKF", {2.2183, 1.3689, 1.1665}}}},
  };
  for (const auto& t : tables)
    if (t.id == id) return t;
  throw std::logic_error("no paper table '" + id + "'");
}

std::string paper_label(const std::string& filter) {
  if (filter == "madgwick") return "Madgwick";
  if (filter == "valenti") return "Complementary";
  if (filter == "roetenberg") return "Kalman";
  if (filter == "afckf") return "AFCKF, extended";
  if (filter == "afckf_paper") return "AFCKF as printed";
  return {};
}

namespace {
std::string cell(const Spread& s, int digits) {
  if (s.failed > 0)
    return s.n <= 1 ? "failed" : "failed (" + std::to_string(s.failed) + " of " + std::to_string(s.n) + " seeds)";
  if (s.n <= 1) return fixed(s.mean, digits);
  return fixed(s.mean, digits) + " [" + fixed(s.min, digits) + "–" + fixed(s.max, digits) + "]";
}
std::string header_label(const std::string& filter) {
  const std::string p = paper_label(filter);
  return p.empty() ? filter : filter + " (" + p + ")";
}
}  // namespace

std::string table_markdown(const AxisTable& t, int digits) {
  std::ostringstream os;
  int n = 0;
  for (const auto& r : t.rows)
    for (const auto& c : r) n = std::max(n, c.n);
  os << "**Table " << t.id << " — " << t.caption << ". Our simulation";
  if (n > 1) os << ": mean over " << n << " seeds [min–max]";
  os << ".**\n\n|  |";
  for (const auto& f : t.filters) os << " " << header_label(f) << " |";
  os << "\n|---|";
  for (std::size_t i = 0; i < t.filters.size(); ++i) os << "---:|";
  os << "\n";
  for (int r = 0; r < 3; ++r) {
    os << "| " << kAxisRowNames[r] << " |";
    for (const auto& c : t.rows[r]) os << " " << cell(c, digits) << " |";
    os << "\n";
  }
  return os.str();
}

std::string paper_table_markdown(const PaperTable& p, const std::string& caption) {
  std::ostringstream os;
  os << "*Table " << p.id << " as published — " << caption
     << ". The paper's real Bebop 2 flight (OptiTrack reference), not our simulation.*\n\n|  |";
  for (const auto& [label, v] : p.columns) os << " " << label << " |";
  os << "\n|---|";
  for (std::size_t i = 0; i < p.columns.size(); ++i) os << "---:|";
  os << "\n";
  for (int r = 0; r < 3; ++r) {
    os << "| " << kAxisRowNames[r] << " |";
    for (const auto& [label, v] : p.columns) os << " " << fixed(v[r], 4) << " |";
    os << "\n";
  }
  return os.str();
}

std::string table_csv(const AxisTable& t) {
  std::ostringstream os;
  os << "axis";
  for (const auto& f : t.filters) os << "," << f << "_mean," << f << "_min," << f << "_max";
  os << "\n";
  const char* axes[3] = {"yaw", "pitch", "roll"};
  for (int r = 0; r < 3; ++r) {
    os << axes[r];
    for (const auto& c : t.rows[r])
      os << "," << csv_number(c.mean) << "," << csv_number(c.min) << "," << csv_number(c.max);
    os << "\n";
  }
  return os.str();
}

std::string latex_escape(const std::string& s) {
  std::string out;
  for (char c : s) {
    if (c == '_' || c == '%' || c == '&' || c == '#' || c == '$') out += '\\';
    out += c;
  }
  return out;
}

std::string table_latex(const AxisTable& t, int digits) {
  std::ostringstream os;
  const char* axes[3] = {"Yaw ($\\psi^\\circ$)", "Pitch ($\\theta^\\circ$)", "Roll ($\\phi^\\circ$)"};
  os << "% Table " << t.id << ": " << t.caption << " (simulation; mean over seeds, min--max below)\n";
  os << "\\begin{table}[t]\n\\centering\n\\caption{" << latex_escape(t.caption) << " (simulation)}\n";
  os << "\\begin{tabular}{l" << std::string(t.filters.size(), 'r') << "}\n\\toprule\n";
  for (const auto& f : t.filters) os << " & " << latex_escape(f);
  os << " \\\\\n\\midrule\n";
  for (int r = 0; r < 3; ++r) {
    os << axes[r];
    for (const auto& c : t.rows[r]) os << " & " << table_number(c.mean, digits);
    os << " \\\\\n";
    if (!t.rows[r].empty() && t.rows[r][0].n > 1) {
      for (const auto& c : t.rows[r])
        os << " & {\\scriptsize "
           << (c.failed > 0 ? std::to_string(c.failed) + " of " + std::to_string(c.n) + " failed"
                            : fixed(c.min, digits) + "--" + fixed(c.max, digits))
           << "}";
      os << " \\\\\n";
    }
  }
  os << "\\bottomrule\n\\end{tabular}\n\\end{table}\n";
  return os.str();
}

namespace {
double madgwick_ns(const std::vector<TimingRow>& rows) {
  for (const auto& r : rows)
    if (r.filter == "madgwick") return r.ns_per_sample;
  return 0.0;
}
// Table V of the paper, seconds per step.
double paper_time_s(const std::string& filter) {
  if (filter == "madgwick") return 0.7080e-4;
  if (filter == "valenti") return 5.973e-4;
  if (filter == "roetenberg") return 4.862e-4;
  if (filter == "afckf" || filter == "afckf_paper") return 1.110e-4;
  return 0.0;
}
}  // namespace

std::string timing_markdown(const std::vector<TimingRow>& rows) {
  std::ostringstream os;
  const double m = madgwick_ns(rows);
  os << "**Table V — execution time per step. Ours: median of repeated timed passes over the simulated damaged-rotor "
        "flight, this machine.**\n\n";
  os << "| filter | ns / step | × Madgwick | paper (s / step) | paper × Madgwick |\n|---|---:|---:|---:|---:|\n";
  for (const auto& r : rows) {
    const double p = paper_time_s(r.filter);
    os << "| " << header_label(r.filter) << " | " << fixed(r.ns_per_sample, 1) << " | "
       << (m > 0 ? fixed(r.ns_per_sample / m, 2) : std::string("–")) << " | ";
    if (p > 0) {
      char buf[32];
      std::snprintf(buf, sizeof buf, "%.4g", p);
      os << buf << " | " << fixed(p / paper_time_s("madgwick"), 2) << " |\n";
    } else {
      os << "– | – |\n";
    }
  }
  return os.str();
}

std::string timing_csv(const std::vector<TimingRow>& rows) {
  std::ostringstream os;
  const double m = madgwick_ns(rows);
  os << "filter,ns_per_step,ratio_to_madgwick,paper_s_per_step\n";
  for (const auto& r : rows)
    os << r.filter << "," << format_exact(r.ns_per_sample) << "," << (m > 0 ? format_exact(r.ns_per_sample / m) : "")
       << "," << (paper_time_s(r.filter) > 0 ? format_exact(paper_time_s(r.filter)) : "") << "\n";
  return os.str();
}

std::string timing_latex(const std::vector<TimingRow>& rows) {
  std::ostringstream os;
  const double m = madgwick_ns(rows);
  os << "\\begin{table}[t]\n\\centering\n\\caption{Execution time per step}\n\\begin{tabular}{lrr}\n\\toprule\n";
  os << "Filter & ns/step & $\\times$ Madgwick \\\\\n\\midrule\n";
  for (const auto& r : rows)
    os << latex_escape(r.filter) << " & " << fixed(r.ns_per_sample, 1) << " & "
       << (m > 0 ? fixed(r.ns_per_sample / m, 2) : "--") << " \\\\\n";
  os << "\\bottomrule\n\\end{tabular}\n\\end{table}\n";
  return os.str();
}

std::string number_table_markdown(const NumberTable& t, int digits) {
  std::ostringstream os;
  if (!t.caption.empty()) os << "**" << t.caption << "**\n\n";
  os << "|";
  for (const auto& c : t.columns) os << " " << c << " |";
  os << "\n|---|";
  for (std::size_t i = 1; i < t.columns.size(); ++i) os << "---:|";
  os << "\n";
  for (const auto& [label, values] : t.rows) {
    os << "| " << label << " |";
    for (double v : values) os << " " << table_number(v, digits) << " |";
    os << "\n";
  }
  return os.str();
}

std::string csv_field(const std::string& s) {
  if (s.find_first_of(",\"\r\n") == std::string::npos) return s;
  std::string out = "\"";
  for (char c : s) out += c == '"' ? std::string("\"\"") : std::string(1, c);
  return out + "\"";
}

std::string number_table_csv(const NumberTable& t) {
  std::ostringstream os;
  // A label such as the ablation "E: fixed gain, no fuzzy logic" is one field, not two.
  const bool keyed = !t.keys.empty();
  if (keyed && t.keys.size() != t.rows.size()) throw std::logic_error("number_table_csv: not one key per row");
  if (keyed) os << csv_field(t.key_column) << ",n_trials";
  for (std::size_t i = keyed ? 1 : 0; i < t.columns.size(); ++i) os << (i ? "," : "") << csv_field(t.columns[i]);
  os << "\n";
  for (std::size_t r = 0; r < t.rows.size(); ++r) {
    if (keyed) os << csv_field(t.keys[r].first) << "," << (t.keys[r].second ? std::to_string(*t.keys[r].second) : "");
    else os << csv_field(t.rows[r].first);
    for (double v : t.rows[r].second) os << "," << csv_number(v);
    os << "\n";
  }
  return os.str();
}

std::string number_table_latex(const NumberTable& t, int digits) {
  std::ostringstream os;
  os << "\\begin{table}[t]\n\\centering\n\\caption{" << latex_escape(t.caption) << "}\n\\begin{tabular}{l"
     << std::string(t.columns.size() > 0 ? t.columns.size() - 1 : 0, 'r') << "}\n\\toprule\n";
  for (std::size_t i = 0; i < t.columns.size(); ++i) os << (i ? " & " : "") << latex_escape(t.columns[i]);
  os << " \\\\\n\\midrule\n";
  for (const auto& [label, values] : t.rows) {
    os << latex_escape(label);
    for (double v : values) os << " & " << table_number(v, digits);
    os << " \\\\\n";
  }
  os << "\\bottomrule\n\\end{tabular}\n\\end{table}\n";
  return os.str();
}

}  // namespace afckf::cli
