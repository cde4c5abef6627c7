#pragma once
// The estimator registry (g2o-factory style, explicit registration): name → description,
// reference, parameter schema and factory. Tuning, the command line, benchmarks and the
// conformance tests iterate over it, so a new filter is one file pair and one line in
// filters/src/builtin.cpp.

#include <functional>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "afckf/core/estimator.hpp"
#include "afckf/core/params.hpp"

namespace afckf {

/// One ablation of a filter, for `afckf ablate`: a part of the method, or an extension,
/// switched to its simplest alternative.
struct Ablation {
  std::string label;        ///< short, for a table row, e.g. "C: gate always open"
  std::string description;  ///< what the alternative is, one line
  /// Parameter values over the filter's defaults (each within its schema bounds).
  std::vector<std::pair<std::string, double>> values;
  bool without_magnetometer = false;  ///< run on the trial with its magnetometer removed
};

struct FilterInfo {
  std::string name;         ///< registry key, e.g. "madgwick"
  std::string description;  ///< one line
  std::string reference;    ///< the paper it implements
  bool uses_magnetometer = true;
  std::vector<ParamSpec> schema;
  /// The filter's parts and extensions switched off one at a time (empty: none listed).
  std::vector<Ablation> ablations;
  /// Builds an estimator; throws std::invalid_argument with the validate() message when
  /// the values are invalid. The estimator starts at identity until reset.
  std::function<std::unique_ptr<Estimator>(const ParamSet&, const SensorDescription&)> make;

  ParamSet defaults() const { return ParamSet(schema); }
  /// Empty when `values` is acceptable to the filter (bounds and the filter's own
  /// validate()), else the reason naming the field.
  std::function<std::string(const ParamSet&)> validate;
};

class Registry {
 public:
  /// Throws std::logic_error on a duplicate name.
  void add(FilterInfo info);
  /// Throws std::invalid_argument "unknown filter 'x'; registered: a, b, c".
  const FilterInfo& get(const std::string& name) const;
  bool contains(const std::string& name) const;
  std::vector<std::string> names() const;
  const std::vector<FilterInfo>& all() const { return filters_; }

 private:
  std::vector<FilterInfo> filters_;
};

/// Helper for filters: builds a FilterInfo from a Params struct whose fields are doubles,
/// so the schema default is the struct's own default and nothing is listed twice.
template <class Params>
struct ParamField {
  double Params::*member;
  ParamSpec spec;  ///< default_value is ignored: taken from Params{}
};

template <class Params, class Filter>
FilterInfo make_filter_info(std::string name, std::string description, std::string reference,
                            bool uses_magnetometer, std::vector<ParamField<Params>> fields) {
  FilterInfo info;
  info.name = std::move(name);
  info.description = std::move(description);
  info.reference = std::move(reference);
  info.uses_magnetometer = uses_magnetometer;
  const Params defaults{};
  for (auto& f : fields) {
    f.spec.default_value = defaults.*(f.member);
    info.schema.push_back(f.spec);
  }
  auto to_params = [fields](const ParamSet& set) {
    Params p{};
    for (const auto& f : fields) p.*(f.member) = set.get(f.spec.name);
    return p;
  };
  info.validate = [to_params](const ParamSet& set) -> std::string {
    std::string msg = set.check_bounds();
    if (!msg.empty()) return msg;
    return to_params(set).validate();
  };
  info.make = [to_params, validate = info.validate, filter_name = info.name](
                  const ParamSet& set, const SensorDescription& sensor) -> std::unique_ptr<Estimator> {
    const std::string msg = validate(set);
    if (!msg.empty()) throw std::invalid_argument(filter_name + ": " + msg);
    return std::make_unique<Filter>(to_params(set), sensor);
  };
  return info;
}

}  // namespace afckf
