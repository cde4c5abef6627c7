#include "afckf/tuning/search_space.hpp"

#include <algorithm>
#include <cmath>

#include "afckf/core/error.hpp"
#include "afckf/core/text.hpp"
#include "format.hpp"

namespace afckf::tuning {

namespace {

const ParamSpec& require_known(const ParamSet& base, const std::string& name, const std::string& option) {
  for (const auto& s : base.schema())
    if (s.name == name) return s;
  throw Error(option + ": unknown parameter '" + name + "'; valid: " + base.valid_names());
}

/// "name=value" → (name, value text); throws naming `option`.
std::pair<std::string, std::string> split_assignment(const std::string& entry, const std::string& option,
                                                     const std::string& expected) {
  const auto eq = entry.find('=');
  if (eq == std::string::npos) throw Error(option + " '" + entry + "': expected " + expected);
  return {std::string(trim(std::string_view(entry).substr(0, eq))),
          std::string(trim(std::string_view(entry).substr(eq + 1)))};
}

bool contains(const std::vector<std::string>& names, const std::string& name) {
  return std::find(names.begin(), names.end(), name) != names.end();
}

}  // namespace

SearchSpace::SearchSpace(const ParamSet& base, const std::vector<std::string>& free_names,
                         const std::vector<std::string>& fixes, const std::vector<std::string>& bounds,
                         const std::vector<std::string>& held)
    : base_(base) {
  for (const auto& name : held) require_known(base_, name, "--set");
  const std::vector<std::string> fixed_names = apply_fixes(fixes, held);
  choose_free(free_names, fixed_names, held);
  apply_bounds(bounds);
  check_dimensions();
}

std::vector<std::string> SearchSpace::apply_fixes(const std::vector<std::string>& fixes,
                                                  const std::vector<std::string>& held) {
  std::vector<std::string> fixed_names;
  for (const auto& entry : fixes) {
    const auto [name, value_text] = split_assignment(entry, "--fix", "name=value");
    const ParamSpec& spec = require_known(base_, name, "--fix");
    // Two values for one held parameter: whichever won, the other was silently dropped.
    if (contains(held, name)) throw Error("parameter '" + name + "' is given by both --set and --fix (give one)");
    const auto value = spec.parse(value_text);
    if (!value) throw Error("--fix " + name + ": " + number_error(value_text));
    base_.set(name, *value, ParamOrigin{ParamSource::kCommandLine, "--fix " + entry});  // checks the bounds
    fixed_names.push_back(name);
  }
  return fixed_names;
}

void SearchSpace::choose_free(const std::vector<std::string>& free_names, const std::vector<std::string>& fixed_names,
                              const std::vector<std::string>& held) {
  std::vector<std::string> wanted;
  for (const auto& name : free_names) {
    require_known(base_, name, "--free");
    if (contains(fixed_names, name)) throw Error("parameter '" + name + "' is both in --fix and --free");
    if (contains(held, name))
      throw Error("parameter '" + name +
                  "' is both in --set (held at its value) and --free; to start a free parameter at a value, give "
                  "it in a --params file");
    if (!contains(wanted, name)) wanted.push_back(name);
  }
  for (const auto& spec : base_.schema()) {
    // Discrete parameters are switches and counts, not gains: searched only when asked for.
    const bool is_free = wanted.empty() ? spec.tunable && !spec.discrete() && !contains(fixed_names, spec.name) &&
                                              !contains(held, spec.name)
                                        : contains(wanted, spec.name);
    if (is_free) dims_.push_back(SearchDimension{spec.name, spec.lower, spec.upper, spec.scale, spec.discrete()});
  }
}

void SearchSpace::apply_bounds(const std::vector<std::string>& bounds) {
  for (const auto& entry : bounds) {
    const auto [name, range] = split_assignment(entry, "--bounds", "name=LO:HI");
    const ParamSpec& spec = require_known(base_, name, "--bounds");
    // Captured by an init-capture: clang before 16 cannot capture a structured binding.
    auto it = std::find_if(dims_.begin(), dims_.end(),
                           [&wanted = name](const SearchDimension& d) { return d.name == wanted; });
    if (it == dims_.end()) throw Error("--bounds " + entry + ": parameter '" + name + "' is not free");
    const auto colon = range.find(':');
    const auto lo = colon == std::string::npos ? std::nullopt : parse_real(std::string_view(range).substr(0, colon));
    const auto hi = colon == std::string::npos ? std::nullopt : parse_real(std::string_view(range).substr(colon + 1));
    if (!lo || !hi) throw Error("--bounds " + entry + ": expected name=LO:HI with finite numbers");
    if (*lo < spec.lower || *hi > spec.upper)
      throw Error("--bounds " + entry + ": outside the schema bounds " + detail::range_text(spec.lower, spec.upper) +
                  " of '" + name + "'");
    it->lower = *lo;
    it->upper = *hi;
  }
}

void SearchSpace::check_dimensions() const {
  for (const auto& d : dims_) {
    const std::string range = detail::range_text(d.lower, d.upper);
    if (!std::isfinite(d.lower) || !std::isfinite(d.upper))
      throw Error("invalid bounds " + range + " of '" + d.name + "': not finite");
    if (!(d.lower < d.upper))
      throw Error("invalid bounds " + range + " of '" + d.name +
                  "': lower must be below upper (fix the parameter instead)");
    if (d.scale == ParamScale::kLog && !(d.lower > 0.0))
      throw Error("invalid bounds " + range + " of log-scale parameter '" + d.name + "': lower must be > 0");
    if (d.discrete && std::ceil(d.lower) > std::floor(d.upper))
      throw Error("invalid bounds " + range + " of integer parameter '" + d.name + "': no whole number inside");
  }
}

double SearchSpace::value_at(std::size_t k, double u) const {
  const SearchDimension& d = dims_.at(k);
  if (!std::isfinite(u)) u = 0.5;
  u = std::clamp(u, 0.0, 1.0);
  double v;
  if (u <= 0.0) v = d.lower;
  else if (u >= 1.0) v = d.upper;
  else if (d.scale == ParamScale::kLog) v = std::exp(std::log(d.lower) + u * (std::log(d.upper) - std::log(d.lower)));
  else v = d.lower + u * (d.upper - d.lower);
  v = std::clamp(v, d.lower, d.upper);
  if (d.discrete) v = std::clamp(std::round(v), std::ceil(d.lower), std::floor(d.upper));
  return v;
}

double SearchSpace::unit_of(std::size_t k, double value) const {
  const SearchDimension& d = dims_.at(k);
  if (!std::isfinite(value)) return 0.5;
  value = std::clamp(value, d.lower, d.upper);
  const double u = d.scale == ParamScale::kLog
                       ? (std::log(value) - std::log(d.lower)) / (std::log(d.upper) - std::log(d.lower))
                       : (value - d.lower) / (d.upper - d.lower);
  return std::clamp(u, 0.0, 1.0);
}

ParamSet SearchSpace::params_at(const std::vector<double>& u) const {
  if (u.size() != dims_.size())
    throw Error("search point has " + std::to_string(u.size()) + " coordinates, space has " +
                std::to_string(dims_.size()));
  ParamSet p = base_;
  for (std::size_t k = 0; k < dims_.size(); ++k)
    p.set(dims_[k].name, value_at(k, u[k]), ParamOrigin{ParamSource::kTuner, "tuner"});
  return p;
}

std::vector<double> SearchSpace::unit_point(const ParamSet& params) const {
  std::vector<double> u(dims_.size());
  for (std::size_t k = 0; k < dims_.size(); ++k) u[k] = unit_of(k, params.get(dims_[k].name));
  return u;
}

double SearchSpace::distance_outside(const std::vector<double>& u) {
  double d = 0.0;
  for (double x : u) {
    if (!std::isfinite(x)) d += 1.0;
    else if (x < 0.0) d += -x;
    else if (x > 1.0) d += x - 1.0;
  }
  return d;
}

}  // namespace afckf::tuning
