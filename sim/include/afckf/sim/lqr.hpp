#pragma once
// Discrete-time linear-quadratic regulator design, used once per controller at
// construction (the fault-tolerant controller's gain schedule): zero-order-hold
// discretisation and the discrete algebraic Riccati equation (DARE) solved by the
// structure-preserving doubling algorithm (Chu, Fan, Lin, Wang 2004), which converges
// quadratically.

#include <Eigen/Core>

namespace afckf::sim {

/// Zero-order-hold discretisation of ẋ = A x + B u over dt: (exp(A dt), ∫₀^dt exp(A s) ds B),
/// from the exponential of the augmented matrix [[A, B], [0, 0]] (scaling and squaring
/// with a Taylor series).
void discretize_zoh(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b, double dt, Eigen::MatrixXd* a_d,
                    Eigen::MatrixXd* b_d);

/// Stabilising solution P of P = Aᵀ P A − Aᵀ P B (R + Bᵀ P B)⁻¹ Bᵀ P A + Q. Returns false
/// if the iteration did not converge (e.g. (A, B) not stabilisable).
bool solve_dare(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b, const Eigen::MatrixXd& q, const Eigen::MatrixXd& r,
                Eigen::MatrixXd* p);

/// K of u = −K x minimising Σ xᵀQx + uᵀRu for x_{k+1} = A x_k + B u_k; empty on failure.
Eigen::MatrixXd discrete_lqr_gain(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b, const Eigen::MatrixXd& q,
                                  const Eigen::MatrixXd& r);

}  // namespace afckf::sim
