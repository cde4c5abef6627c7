#pragma once
// Internal helpers shared by the identification problems: solving with checks, the
// covariance with a rank check, residual statistics.

#include <ceres/ceres.h>

#include <Eigen/Core>
#include <string>
#include <utility>
#include <vector>

#include "afckf/identification/identification.hpp"

namespace afckf::identification::detail {

/// Solves with a dense solver; throws IdentificationError "<where>: <problem>: ..." when
/// Ceres reports a failure or an unusable solution. Appends the BriefReport to `report`
/// and a note when the iteration limit was reached.
void solve(ceres::Problem& problem, const SolverSettings& settings, const std::string& where, ProblemReport& report);

/// Covariance of the given parameter blocks (each with its size), as one dense matrix in
/// block order. Throws IdentificationError with `what_is_missing` when the Jacobian is
/// rank deficient (the data do not determine the constants).
Eigen::MatrixXd covariance(ceres::Problem& problem, const std::vector<std::pair<double*, int>>& blocks,
                           const std::string& where, const std::string& problem_name,
                           const std::string& what_is_missing);

/// Residuals of the listed blocks, without the loss function.
std::vector<double> residuals(ceres::Problem& problem, const std::vector<ceres::ResidualBlockId>& ids);

/// Root mean square of values.
double rms(const std::vector<double>& values);
/// Robust scale of normalised residuals: 1.4826 · median |r| (the sigma of the inliers),
/// used to rescale the data sigma between the two solves.
double robust_scale(const std::vector<double>& values);

/// Adds a constant to the report, flags it weak when std > limit (limit ≤ 0: never).
void add_constant(ProblemReport& report, const std::string& key, double value, double std, double weak_limit);

ceres::LossFunction* make_loss(const SolverSettings& settings);

}  // namespace afckf::identification::detail
