#pragma once
// Shared by every part of the AFCKF (afckf_parts.hpp): the paper, the conventions and the
// small fixed-size types. The Adaptive Fuzzy Complementary Kalman Filter (AFCKF) of
// Solanki & de Visser, "Attitude Estimation of a Quadcopter with one fully damaged rotor
// using on-board MARG Sensors", AIAA SciTech 2022, doi:10.2514/6.2022-0857, §III; the
// equation numbers in afckf_parts/ are that paper's.
//
// Conventions (core/rotation.hpp, docs/conventions.md): Hamilton quaternions as 4-vectors
// [w, x, y, z] = the paper's [q1, q2, q3, q4]; q maps body → earth (v_E = q ⊗ v_B ⊗ q*);
// earth frame ENU (z up); Euler angles Z-Y-X. The paper writes its gradient step in the
// form f = q* ⊗ v̂ ⊗ q − ŝ (eq. 16); with our convention q* ⊗ [0, e_z] ⊗ q is exactly the
// body-frame "up" direction, the third row of the rotation matrix R(q) (v_E = R v_B):
//     [2(xz − wy), 2(yz + wx), 1 − 2(x² + y²)]  =  eq. 21's three components + a_cor,
// so eq. 21 and eq. 22 carry over unchanged (component for component) to this project.
//
// Everything in afckf_parts/ is allocation-free, exception-free and uses fixed-size Eigen types.

#include <Eigen/Core>

#include "afckf/core/rotation.hpp"

namespace afckf::afckf_parts {

using Mat34 = Eigen::Matrix<double, 3, 4>;
using Mat43 = Eigen::Matrix<double, 4, 3>;
using Vec2 = Eigen::Vector2d;

}  // namespace afckf::afckf_parts
