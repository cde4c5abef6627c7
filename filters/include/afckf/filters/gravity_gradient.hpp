#pragma once
// The Jacobian of the gravity objective, shared by Madgwick's filter (its eq. 25–26) and the
// AFCKF's gradient step (the paper's eq. 21–22, which is Madgwick's objective with
// ĝ = [0 0 0 1]): one expression, so the two filters cannot drift apart.

#include <Eigen/Core>

#include "afckf/core/rotation.hpp"

namespace afckf {

/// J_g(q) = ∂f_g/∂q (3×4) of f_g(q) = q* ⊗ [0 0 0 1] ⊗ q − â (vector part), q = [w x y z].
inline Eigen::Matrix<double, 3, 4> gravity_objective_jacobian(const Vec4& q) {
  const double w = q[0], x = q[1], y = q[2], z = q[3];
  Eigen::Matrix<double, 3, 4> j;
  j << -2.0 * y, 2.0 * z, -2.0 * w, 2.0 * x,  //
      2.0 * x, 2.0 * w, 2.0 * z, 2.0 * y,     //
      0.0, -4.0 * x, -4.0 * y, 0.0;
  return j;
}

}  // namespace afckf
