#include "support.hpp"

#include <glog/logging.h>

#include <algorithm>
#include <cmath>

namespace afckf::identification::detail {

void solve(ceres::Problem& problem, const SolverSettings& settings, const std::string& where, ProblemReport& report) {
  ceres::Solver::Options options;
  options.linear_solver_type = ceres::DENSE_QR;  // a few dozen parameters at most
  options.max_num_iterations = settings.max_iterations;
  options.minimizer_progress_to_stdout = settings.verbose;
  options.logging_type = settings.verbose ? ceres::PER_MINIMIZER_ITERATION : ceres::SILENT;
  options.function_tolerance = 1e-10;
  options.gradient_tolerance = 1e-12;
  options.parameter_tolerance = 1e-12;
  ceres::Solver::Summary summary;
  ceres::Solve(options, &problem, &summary);
  report.brief_reports.push_back(summary.BriefReport());
  if (summary.termination_type == ceres::FAILURE || summary.termination_type == ceres::USER_FAILURE ||
      !summary.IsSolutionUsable())
    throw IdentificationError(where + ": " + report.problem + ": the solver failed: " + summary.message);
  if (!std::isfinite(summary.final_cost))
    throw IdentificationError(where + ": " + report.problem + ": the solver ended on a non-finite cost");
  if (summary.termination_type == ceres::NO_CONVERGENCE)
    report.notes.push_back("solver stopped at its iteration limit (" + std::to_string(settings.max_iterations) +
                           ") before converging: " + summary.message);
}

Eigen::MatrixXd covariance(ceres::Problem& problem, const std::vector<std::pair<double*, int>>& blocks,
                           const std::string& where, const std::string& problem_name,
                           const std::string& what_is_missing) {
  ceres::Covariance::Options options;
  // Dense SVD: exact for these small problems and it detects rank deficiency: Compute()
  // fails when λ_min/λ_max of JᵀJ is below the threshold.
  options.algorithm_type = ceres::DENSE_SVD;
  options.min_reciprocal_condition_number = 1e-12;
  options.null_space_rank = 0;
  ceres::Covariance cov(options);
  std::vector<const double*> pointers;
  int total = 0;
  for (const auto& [p, n] : blocks) {
    pointers.push_back(p);
    total += n;
  }
  // Ceres logs its own rank-deficiency message at ERROR level; ours below says what is
  // missing in the data, so silence glog for the call.
  const int log_level = FLAGS_minloglevel;
  FLAGS_minloglevel = google::GLOG_FATAL;
  const bool computed = cov.Compute(pointers, &problem);
  FLAGS_minloglevel = log_level;
  if (!computed)
    throw IdentificationError(
        where + ": " + problem_name +
        ": the data do not determine the constants (rank-deficient Jacobian): " + what_is_missing);
  Eigen::MatrixXd out(total, total);
  if (!cov.GetCovarianceMatrix(pointers, out.data()))
    throw IdentificationError(where + ": " + problem_name + ": covariance unavailable");
  // Ceres writes row-major; the matrix is symmetric, so the storage order does not matter.
  if (!out.allFinite())
    throw IdentificationError(where + ": " + problem_name + ": covariance is not finite: " + what_is_missing);
  return out;
}

std::vector<double> residuals(ceres::Problem& problem, const std::vector<ceres::ResidualBlockId>& ids) {
  if (ids.empty()) return {};  // Ceres would evaluate every block for an empty list
  ceres::Problem::EvaluateOptions options;
  options.residual_blocks = ids;
  options.apply_loss_function = false;
  double cost = 0.0;
  std::vector<double> values;
  problem.Evaluate(options, &cost, &values, nullptr, nullptr);
  return values;
}

double rms(const std::vector<double>& values) {
  if (values.empty()) return 0.0;
  double s = 0.0;
  for (double v : values) s += v * v;
  return std::sqrt(s / static_cast<double>(values.size()));
}

double robust_scale(const std::vector<double>& values) {
  if (values.empty()) return 1.0;
  std::vector<double> a;
  a.reserve(values.size());
  for (double v : values) a.push_back(std::abs(v));
  const auto mid = a.begin() + static_cast<std::ptrdiff_t>(a.size() / 2);
  std::nth_element(a.begin(), mid, a.end());
  const double s = 1.4826 * *mid;
  return s > 0.0 && std::isfinite(s) ? s : 1.0;
}

void add_constant(ProblemReport& report, const std::string& key, double value, double std, double weak_limit) {
  Constant c;
  c.key = key;
  c.value = value;
  c.std = std;
  c.weak = weak_limit > 0.0 && !(std <= weak_limit);
  report.constants.push_back(c);
}

ceres::LossFunction* make_loss(const SolverSettings& settings) {
  return settings.huber_threshold > 0.0 ? new ceres::HuberLoss(settings.huber_threshold) : nullptr;
}

}  // namespace afckf::identification::detail
