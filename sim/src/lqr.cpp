#include "afckf/sim/lqr.hpp"

#include <cmath>

#include <Eigen/LU>

namespace afckf::sim {

void discretize_zoh(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b, double dt, Eigen::MatrixXd* a_d,
                    Eigen::MatrixXd* b_d) {
  const Eigen::Index n = a.rows(), m = b.cols();
  Eigen::MatrixXd augmented = Eigen::MatrixXd::Zero(n + m, n + m);
  augmented.topLeftCorner(n, n) = a * dt;
  augmented.topRightCorner(n, m) = b * dt;
  // Scale so the norm is below 0.5, Taylor to 12 terms, square back.
  const double norm = augmented.cwiseAbs().rowwise().sum().maxCoeff();
  int squarings = 0;
  while (norm / std::ldexp(1.0, squarings) > 0.5) ++squarings;
  const Eigen::MatrixXd scaled = augmented / std::ldexp(1.0, squarings);
  Eigen::MatrixXd result = Eigen::MatrixXd::Identity(n + m, n + m);
  Eigen::MatrixXd term = Eigen::MatrixXd::Identity(n + m, n + m);
  for (int k = 1; k <= 12; ++k) {
    term = term * scaled / static_cast<double>(k);
    result += term;
  }
  for (int i = 0; i < squarings; ++i) result = result * result;
  *a_d = result.topLeftCorner(n, n);
  *b_d = result.topRightCorner(n, m);
}

bool solve_dare(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b, const Eigen::MatrixXd& q, const Eigen::MatrixXd& r,
                Eigen::MatrixXd* p) {
  const Eigen::Index n = a.rows();
  const Eigen::MatrixXd identity = Eigen::MatrixXd::Identity(n, n);
  Eigen::MatrixXd a_k = a;
  Eigen::MatrixXd g_k = b * r.fullPivLu().solve(b.transpose());
  Eigen::MatrixXd h_k = q;
  for (int iteration = 0; iteration < 200; ++iteration) {
    const Eigen::FullPivLU<Eigen::MatrixXd> w(identity + g_k * h_k);
    if (!w.isInvertible()) return false;
    const Eigen::MatrixXd w_inv_a = w.solve(a_k);
    const Eigen::MatrixXd w_inv_g = w.solve(g_k);
    const Eigen::MatrixXd h_next = h_k + a_k.transpose() * h_k * w_inv_a;
    const Eigen::MatrixXd g_next = g_k + a_k * w_inv_g * a_k.transpose();
    const Eigen::MatrixXd a_next = a_k * w_inv_a;
    const double change = (h_next - h_k).norm();
    h_k = 0.5 * (h_next + h_next.transpose());
    g_k = 0.5 * (g_next + g_next.transpose());
    a_k = a_next;
    if (!h_k.allFinite()) return false;
    if (change <= 1e-12 * std::max(1.0, h_k.norm())) {
      *p = h_k;
      return true;
    }
  }
  return false;
}

Eigen::MatrixXd discrete_lqr_gain(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b, const Eigen::MatrixXd& q,
                                  const Eigen::MatrixXd& r) {
  Eigen::MatrixXd p;
  if (!solve_dare(a, b, q, r, &p)) return {};
  return (r + b.transpose() * p * b).fullPivLu().solve(b.transpose() * p * a);
}

}  // namespace afckf::sim
