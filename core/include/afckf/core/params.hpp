#pragma once
// Parameter schema and values: every tunable constant of a filter is a named
// double with default, bounds, scale, unit and meaning. Values are read and written as
// INI `name = value` lines; what tuning writes, `eval --params` reads back.

#include <map>
#include <stdexcept>
#include <string>
#include <vector>

#include "afckf/core/text.hpp"

namespace afckf {

enum class ParamScale { kLinear, kLog };

struct ParamSpec {
  std::string name;        ///< identifier, [a-z0-9_]+
  double default_value = 0.0;
  double lower = 0.0;      ///< inclusive bound, for validation and tuning
  double upper = 0.0;      ///< inclusive bound
  ParamScale scale = ParamScale::kLinear;  ///< how tuning explores [lower, upper]
  std::string unit;        ///< e.g. "rad/s", "1" for unitless
  std::string meaning;     ///< one line, why it exists
  bool integer = false;    ///< only whole numbers (window lengths, flags)
  bool tunable = true;     ///< false for constants that describe the sensor, not the filter
};

/// A complete set of values for a schema, in schema order.
class ParamSet {
 public:
  ParamSet() = default;
  /// All defaults of `schema`.
  explicit ParamSet(const std::vector<ParamSpec>& schema);

  /// Throws std::invalid_argument naming the parameter and listing the valid names.
  double get(const std::string& name) const;
  void set(const std::string& name, double value);
  bool contains(const std::string& name) const { return values_.count(name) != 0; }
  const std::vector<ParamSpec>& schema() const { return schema_; }
  /// Values in schema order.
  std::vector<double> values() const;

  /// Empty when every value is finite, within bounds and integral where required;
  /// otherwise a message naming the first offending parameter.
  std::string check_bounds() const;

  /// `name = value` lines, one per parameter, with unit and meaning as comments.
  std::string to_ini(const std::string& header_comment = "") const;
  /// Applies `name = value` lines (comments with # or ;, blank lines, an optional
  /// `[section]` line are allowed). Throws std::runtime_error "<where>:<line>: ..." on an
  /// unknown name (listing the valid ones), a malformed line or a non-numeric value.
  void apply_ini(const std::string& text, const std::string& where);
  void apply_ini_file(const std::string& path);
  /// Applies "name=value" (command-line form).
  void apply_assignment(const std::string& assignment, const std::string& where);

  std::string valid_names() const;

 private:
  std::vector<ParamSpec> schema_;
  std::map<std::string, double> values_;
};

}  // namespace afckf
