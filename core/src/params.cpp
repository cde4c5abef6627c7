#include "afckf/core/params.hpp"

#include <charconv>
#include <cmath>
#include <fstream>
#include <sstream>

#include "afckf/core/io.hpp"

namespace afckf {


ParamSet::ParamSet(const std::vector<ParamSpec>& schema) : schema_(schema) {
  for (const auto& s : schema_) values_[s.name] = s.default_value;
}

std::string ParamSet::valid_names() const {
  std::string out;
  for (const auto& s : schema_) out += (out.empty() ? "" : ", ") + s.name;
  return out.empty() ? "(none)" : out;
}

double ParamSet::get(const std::string& name) const {
  auto it = values_.find(name);
  if (it == values_.end())
    throw std::invalid_argument("unknown parameter '" + name + "'; valid: " + valid_names());
  return it->second;
}

void ParamSet::set(const std::string& name, double value) {
  auto it = values_.find(name);
  if (it == values_.end())
    throw std::invalid_argument("unknown parameter '" + name + "'; valid: " + valid_names());
  it->second = value;
}

std::vector<double> ParamSet::values() const {
  std::vector<double> out;
  out.reserve(schema_.size());
  for (const auto& s : schema_) out.push_back(values_.at(s.name));
  return out;
}

std::string ParamSet::check_bounds() const {
  for (const auto& s : schema_) {
    const double v = values_.at(s.name);
    if (!std::isfinite(v)) return s.name + " = " + format_exact(v) + " is not finite";
    if (v < s.lower || v > s.upper)
      return s.name + " = " + format_exact(v) + " is outside [" + format_exact(s.lower) + ", " +
             format_exact(s.upper) + "]";
    if (s.integer && v != std::round(v)) return s.name + " = " + format_exact(v) + " must be a whole number";
  }
  return {};
}

std::string ParamSet::to_ini(const std::string& header_comment) const {
  std::ostringstream os;
  if (!header_comment.empty()) {
    std::istringstream lines(header_comment);
    for (std::string line; std::getline(lines, line);) os << "# " << line << "\n";
  }
  for (const auto& s : schema_) {
    os << "# " << s.meaning << " [" << s.unit << "], default " << format_exact(s.default_value)
       << ", range [" << format_exact(s.lower) << ", " << format_exact(s.upper) << "]\n";
    os << s.name << " = " << format_exact(values_.at(s.name)) << "\n";
  }
  return os.str();
}

void ParamSet::apply_assignment(const std::string& assignment, const std::string& where) {
  const auto eq = assignment.find('=');
  if (eq == std::string::npos)
    throw std::runtime_error(where + ": expected 'name = value', got '" + assignment + "'");
  const std::string name(trim(std::string_view(assignment).substr(0, eq)));
  const std::string value_text(trim(std::string_view(assignment).substr(eq + 1)));
  if (!contains(name))
    throw std::runtime_error(where + ": unknown parameter '" + name + "'; valid: " + valid_names());
  const std::optional<double> value = parse_real(value_text);
  if (!value)
    throw std::runtime_error(where + ": parameter '" + name + "': " + number_error(value_text));
  set(name, *value);
}

void ParamSet::apply_ini(const std::string& text, const std::string& where) {
  std::istringstream in(text);
  std::string line;
  for (int line_no = 1; std::getline(in, line); ++line_no) {
    const std::string t(trim(line));
    if (t.empty() || t[0] == '#' || t[0] == ';') continue;
    if (t.front() == '[' && t.back() == ']') continue;  // sections are allowed and ignored
    apply_assignment(t, where + ":" + std::to_string(line_no));
  }
}

void ParamSet::apply_ini_file(const std::string& path) { apply_ini(read_file(path), path); }

}  // namespace afckf
