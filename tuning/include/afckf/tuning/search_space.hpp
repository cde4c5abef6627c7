#pragma once
// The search space of a tuning run: the registry schema of the filter (bounds, linear/log
// scale, discreteness). By default every `tunable`, non-discrete parameter is free and the
// others keep their value; `fix` and `free` narrow it, `bounds` narrows a range. A discrete
// parameter (a whole number or a flag) is searched only when named in `free`, and then its
// values are rounded to whole numbers inside its bounds.
//
// The optimiser works in normalised coordinates u ∈ [0, 1] per free parameter:
//   linear  x = lo + u (hi − lo)
//   log     x = lo (hi/lo)^u
// and a discrete parameter's x is rounded (and clamped into the bounds).

#include <string>
#include <vector>

#include "afckf/core/params.hpp"

namespace afckf::tuning {

/// One free dimension of the search.
struct SearchDimension {
  std::string name;
  double lower = 0.0;
  double upper = 1.0;
  ParamScale scale = ParamScale::kLinear;
  bool discrete = false;  ///< ParamSpec::discrete() of its spec: values are rounded
};

/// The free parameters (in schema order) and the values of all the others.
class SearchSpace {
 public:
  /// Builds the space from the filter's schema, starting from `base` (its values are those
  /// of the fixed parameters and the start point of the free ones):
  ///  - free: every `tunable`, non-discrete parameter, or exactly the names in
  ///    `free_names` when given (which may include non-tunable and discrete ones);
  ///  - `fixes` ("name=value") set a value and remove the name from the free set;
  ///  - `bounds` ("name=LO:HI") narrow a free parameter's range within its schema bounds;
  ///  - `held` (names) keep base's value and leave the free set, as a fix does: the command
  ///    line's --set, whose values `base` already holds.
  /// Throws afckf::Error with a clear message on an unknown name (listing the valid ones),
  /// a name both fixed (or held) and freed, a name both held and fixed, a malformed entry, a
  /// fixed value outside the schema bounds, or invalid bounds (non-finite, lo ≥ hi, log scale
  /// with lo ≤ 0, outside the schema's, a discrete range with no whole number).
  SearchSpace(const ParamSet& base, const std::vector<std::string>& free_names, const std::vector<std::string>& fixes,
              const std::vector<std::string>& bounds, const std::vector<std::string>& held = {});

  std::size_t size() const { return dims_.size(); }
  const std::vector<SearchDimension>& dimensions() const { return dims_; }
  /// `base` with the fixes applied (the values of every non-free parameter).
  const ParamSet& base() const { return base_; }

  /// Parameter value of dimension k at normalised coordinate u (clamped to [0, 1]).
  double value_at(std::size_t k, double u) const;
  /// Normalised coordinate of a value (clamped to [0, 1]).
  double unit_of(std::size_t k, double value) const;
  /// Complete parameter set at normalised point u (size() entries).
  ParamSet params_at(const std::vector<double>& u) const;
  /// Normalised coordinates of the free parameters of `params`.
  std::vector<double> unit_point(const ParamSet& params) const;
  /// Σ over free parameters of how far u lies outside [0, 1] (0 inside the box).
  static double distance_outside(const std::vector<double>& u);

 private:
  // The steps of the constructor, in order.
  std::vector<std::string> apply_fixes(const std::vector<std::string>& fixes, const std::vector<std::string>& held);
  void choose_free(const std::vector<std::string>& free_names, const std::vector<std::string>& fixed_names,
                   const std::vector<std::string>& held);
  void apply_bounds(const std::vector<std::string>& bounds);
  void check_dimensions() const;

  ParamSet base_;
  std::vector<SearchDimension> dims_;
};

}  // namespace afckf::tuning
