#pragma once
// The project's one rotation convention (docs/conventions.md), written once and tested in
// tests/test_rotation.cpp.
//
// - Quaternions are Hamilton, scalar first [w, x, y, z], unit norm. We use
//   Eigen::Quaterniond; beware its constructor order (w, x, y, z) against its storage
//   order (x, y, z, w): always construct with the four-argument constructor or from
//   helpers below, never from raw storage.
// - q rotates body-frame vectors into the earth frame: v_E = q ⊗ [0, v_B] ⊗ q*.
// - Earth frame ENU (x east, y north, z up). Conversions to NED and NWU are below.
// - Euler angles: intrinsic Z-Y-X (yaw ψ, then pitch θ, then roll φ), radians.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cmath>
#include <numbers>

namespace afckf {

using Quat = Eigen::Quaterniond;
using Vec3 = Eigen::Vector3d;
using Vec4 = Eigen::Vector4d;
using Mat3 = Eigen::Matrix3d;
using Mat4 = Eigen::Matrix4d;

inline constexpr double kPi = std::numbers::pi;
inline constexpr double kDegPerRad = 180.0 / std::numbers::pi;
inline constexpr double kRadPerDeg = std::numbers::pi / 180.0;
inline constexpr double kStandardGravity = 9.80665;  // m/s²

/// [w, x, y, z] as a 4-vector (the paper's q1..q4 order).
inline Vec4 to_wxyz(const Quat& q) { return {q.w(), q.x(), q.y(), q.z()}; }
inline Quat from_wxyz(const Vec4& v) { return Quat(v[0], v[1], v[2], v[3]); }

/// Hamilton product p ⊗ r of two [w, x, y, z] 4-vectors (for filters that keep the
/// quaternion as a 4-vector state; same convention as quat_multiply).
inline Vec4 quat_multiply_wxyz(const Vec4& p, const Vec4& r) {
  return {p[0] * r[0] - p[1] * r[1] - p[2] * r[2] - p[3] * r[3], p[0] * r[1] + p[1] * r[0] + p[2] * r[3] - p[3] * r[2],
          p[0] * r[2] - p[1] * r[3] + p[2] * r[0] + p[3] * r[1], p[0] * r[3] + p[1] * r[2] - p[2] * r[1] + p[3] * r[0]};
}

/// Hamilton product p ⊗ r (paper eq. 6 with its first factor read as [p1 p2 p3 p4]).
inline Quat quat_multiply(const Quat& p, const Quat& r) {
  return Quat(p.w() * r.w() - p.x() * r.x() - p.y() * r.y() - p.z() * r.z(),
              p.w() * r.x() + p.x() * r.w() + p.y() * r.z() - p.z() * r.y(),
              p.w() * r.y() - p.x() * r.z() + p.y() * r.w() + p.z() * r.x(),
              p.w() * r.z() + p.x() * r.y() - p.y() * r.x() + p.z() * r.w());
}

inline Quat quat_conjugate(const Quat& q) { return Quat(q.w(), -q.x(), -q.y(), -q.z()); }

/// Pure quaternion [0, v].
inline Quat quat_pure(const Vec3& v) { return Quat(0.0, v.x(), v.y(), v.z()); }

/// v_E = q ⊗ [0, v_B] ⊗ q*  (body to earth).
inline Vec3 rotate_body_to_earth(const Quat& q, const Vec3& v_body) {
  return quat_multiply(quat_multiply(q, quat_pure(v_body)), quat_conjugate(q)).vec();
}
/// v_B = q* ⊗ [0, v_E] ⊗ q  (earth to body).
inline Vec3 rotate_earth_to_body(const Quat& q, const Vec3& v_earth) {
  return quat_multiply(quat_multiply(quat_conjugate(q), quat_pure(v_earth)), q).vec();
}

/// Rotation matrix R with v_E = R v_B.
inline Mat3 to_rotation_matrix(const Quat& q) { return q.normalized().toRotationMatrix(); }
/// Unit quaternion with w >= 0 from a rotation matrix (Shepperd's method via Eigen).
inline Quat from_rotation_matrix(const Mat3& r) {
  Quat q(r);
  q.normalize();
  if (q.w() < 0) q.coeffs() *= -1.0;
  return q;
}

/// Returns q or −q, whichever has w >= 0 (both are the same rotation).
inline Quat canonical(const Quat& q) { return q.w() < 0 ? Quat(-q.w(), -q.x(), -q.y(), -q.z()) : q; }

/// cos(θ/2) and sin(θ/2)/θ of a rotation of angle θ, from θ² and exact to double precision:
/// for a half angle up to 0.1 rad (every step of a gyro below 0.2 rad per sample) from the
/// series of cos x and sin(x)/x to x⁸ (remainder below 3e-17), by Estrin's scheme, without a
/// square root or library call; beyond, from std::sin and std::cos.
inline void half_angle_coefficients(double theta2, double& cos_half, double& sin_half_over_theta) {
  const double h2 = 0.25 * theta2;  // (θ/2)²
  if (h2 < 1e-2) {
    const double h4 = h2 * h2;
    cos_half = (1.0 - h2 * (1.0 / 2)) + h4 * ((1.0 / 24 - h2 * (1.0 / 720)) + h4 * (1.0 / 40320));
    sin_half_over_theta = 0.5 * ((1.0 - h2 * (1.0 / 6)) + h4 * ((1.0 / 120 - h2 * (1.0 / 5040)) + h4 * (1.0 / 362880)));
  } else {
    const double half = std::sqrt(h2);
    cos_half = std::cos(half);
    sin_half_over_theta = 0.5 * std::sin(half) / half;
  }
}

/// Exact exponential map: rotation vector (axis·angle, rad) to unit quaternion.
inline Quat quat_exp(const Vec3& rotvec) {
  double c, k;
  half_angle_coefficients(rotvec.squaredNorm(), c, k);
  return Quat(c, k * rotvec.x(), k * rotvec.y(), k * rotvec.z());
}

/// q / ‖q‖ for a product of unit quaternions, whose norm differs from 1 by rounding only:
/// one Newton step for 1/√(‖q‖²) from 1, (3 − ‖q‖²)/2, exact to second order in that
/// difference, without a square root or division.
inline Quat renormalized(const Quat& q) {
  const double scale = 1.5 - 0.5 * q.squaredNorm();
  return Quat(q.w() * scale, q.x() * scale, q.y() * scale, q.z() * scale);
}

/// Exact logarithm: unit quaternion to rotation vector with angle in [0, π].
/// q and −q give the same result.
inline Vec3 quat_log(const Quat& q_in) {
  const Quat q = canonical(q_in);
  const double vn = q.vec().norm();
  if (vn < 1e-12) return 2.0 * q.vec() / (q.w() > 0 ? q.w() : 1.0);
  const double angle = 2.0 * std::atan2(vn, q.w());
  return q.vec() * (angle / vn);
}

/// Rotation angle of q in [0, π] (rad).
inline double rotation_angle(const Quat& q) { return 2.0 * std::atan2(q.vec().norm(), std::abs(q.w())); }

/// Wraps an angle to (−π, π]: std::remainder(a, 2π), with −π moved to π; non-finite input is
/// returned unchanged. The filters call it several times per sample (the AFCKF's yaw channel)
/// and std::remainder costs ~10 ns, so the common case |a| < 3π (sums and differences of
/// wrapped angles) is one exact addition: a ∓ 2π is exact for π < |a| ≤ 4π (Sterbenz) and is
/// then remainder's result, except for a zero (remainder's has the sign of a: −2π gives −0)
/// and for r = −π, which both go the slow way. Bitwise the same as the slow way for every
/// input (test_rotation.cpp compares them).
inline double wrap_pi(double a) {
  constexpr double two_pi = 2.0 * kPi;
  if (a > -kPi && a <= kPi) return a;
  if (a > kPi) {
    const double r = a - two_pi;
    if (r <= kPi) return r;
  } else if (a <= -kPi) {
    const double r = a + two_pi;
    if (r > -kPi && r != 0.0) return r;
  }
  if (!std::isfinite(a)) return a;
  a = std::remainder(a, two_pi);  // [−π, π]
  return a <= -kPi ? a + two_pi : a;
}

struct EulerZYX {
  double roll = 0.0;   ///< φ, rad, about body x (last applied)
  double pitch = 0.0;  ///< θ, rad, in [−π/2, π/2]
  double yaw = 0.0;    ///< ψ, rad, about earth z (first applied), in (−π, π]
};

/// q = R_z(ψ) R_y(θ) R_x(φ).  (Replaces the paper's eq. 9, whose formulas contradict its eq. 8.)
inline Quat quat_from_euler(double roll, double pitch, double yaw) {
  const double cr = std::cos(0.5 * roll), sr = std::sin(0.5 * roll);
  const double cp = std::cos(0.5 * pitch), sp = std::sin(0.5 * pitch);
  const double cy = std::cos(0.5 * yaw), sy = std::sin(0.5 * yaw);
  return Quat(cy * cp * cr + sy * sp * sr, cy * cp * sr - sy * sp * cr, cy * sp * cr + sy * cp * sr,
              sy * cp * cr - cy * sp * sr);
}
inline Quat quat_from_euler(const EulerZYX& e) { return quat_from_euler(e.roll, e.pitch, e.yaw); }

/// Z-Y-X Euler angles of q. At gimbal lock (|θ| = π/2) roll is set to 0 and the
/// whole rotation about the vertical goes to yaw, so quat_from_euler round-trips.
inline EulerZYX euler_from_quat(const Quat& q_in) {
  const Quat q = q_in.normalized();
  const double w = q.w(), x = q.x(), y = q.y(), z = q.z();
  const double sinp = 2.0 * (w * y - x * z);
  EulerZYX e;
  if (std::abs(sinp) >= 1.0 - 1e-12) {
    e.pitch = std::copysign(kPi / 2, sinp);
    e.roll = 0.0;
    // With θ = ±π/2 only ψ ∓ φ is defined; q = [cos(γ/2), ∓.., .., sin(γ/2)·..].
    e.yaw = wrap_pi(-2.0 * std::copysign(1.0, sinp) * std::atan2(x, w));
    return e;
  }
  e.pitch = std::asin(sinp);
  e.roll = std::atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y));
  e.yaw = std::atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z));
  return e;
}

// ---- Frames -----------------------------------------------------------------------------
// Earth frames: ENU (project), NED (aerospace), NWU (Madgwick's papers). For a vector,
// NED = (N, E, −U), NWU = (N, −E, U). For an attitude q_X (body → frame X), the attitude
// in frame Y is q_YX ⊗ q_X with q_YX the rotation taking X coordinates to Y coordinates.
// (The body frame itself is unchanged; only the earth frame is re-labelled.)

inline Vec3 enu_to_ned(const Vec3& v) { return {v.y(), v.x(), -v.z()}; }
inline Vec3 ned_to_enu(const Vec3& v) { return {v.y(), v.x(), -v.z()}; }
inline Vec3 enu_to_nwu(const Vec3& v) { return {v.y(), -v.x(), v.z()}; }
inline Vec3 nwu_to_enu(const Vec3& v) { return {-v.y(), v.x(), v.z()}; }

/// Rotation taking ENU coordinates to NWU coordinates: a −90° turn about up.
inline Quat q_nwu_from_enu() { return Quat(std::sqrt(0.5), 0.0, 0.0, -std::sqrt(0.5)); }
/// Rotation taking ENU coordinates to NED coordinates: 180° about the (1,1,0)/√2 axis.
inline Quat q_ned_from_enu() { return Quat(0.0, std::sqrt(0.5), std::sqrt(0.5), 0.0); }

inline Quat attitude_enu_to_nwu(const Quat& q_enu) { return quat_multiply(q_nwu_from_enu(), q_enu); }
inline Quat attitude_nwu_to_enu(const Quat& q_nwu) { return quat_multiply(quat_conjugate(q_nwu_from_enu()), q_nwu); }
inline Quat attitude_enu_to_ned(const Quat& q_enu) { return quat_multiply(q_ned_from_enu(), q_enu); }
inline Quat attitude_ned_to_enu(const Quat& q_ned) { return quat_multiply(quat_conjugate(q_ned_from_enu()), q_ned); }

/// True when every component of v is finite.
inline bool all_finite(const Vec3& v) { return v.allFinite(); }

}  // namespace afckf
