#pragma once
// The separable pieces of the Adaptive Fuzzy Complementary Kalman Filter (AFCKF) of
// Solanki & de Visser, "Attitude Estimation of a Quadcopter with one fully damaged rotor
// using on-board MARG Sensors", AIAA SciTech 2022, doi:10.2514/6.2022-0857,
// §III, written as free functions so each can be unit-tested and benchmarked alone.
// The filter itself (afckf.hpp) is these pieces called in order.
//
// Conventions (core/rotation.hpp, README "Conventions"): Hamilton quaternions as 4-vectors
// [w, x, y, z] = the paper's [q1, q2, q3, q4]; q maps body → earth (v_E = q ⊗ v_B ⊗ q*);
// earth frame ENU (z up); Euler angles Z-Y-X. The paper writes its gradient step in the
// form f = q* ⊗ v̂ ⊗ q − ŝ (eq. 16); with our convention q* ⊗ [0, e_z] ⊗ q is exactly the
// body-frame "up" direction, the third row of the rotation matrix R(q) (v_E = R v_B):
//     [2(xz − wy), 2(yz + wx), 1 − 2(x² + y²)]  =  eq. 21's three components + a_cor,
// so eq. 21 and eq. 22 carry over unchanged (component for component) to this project.
//
// Everything here is allocation-free, exception-free and uses fixed-size Eigen types.

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <algorithm>
#include <array>
#include <cmath>

#include "afckf/core/rotation.hpp"
#include "afckf/filters/gravity_gradient.hpp"

namespace afckf::afckf_parts {

using Mat34 = Eigen::Matrix<double, 3, 4>;
using Mat43 = Eigen::Matrix<double, 4, 3>;
using Vec2 = Eigen::Vector2d;

/// Wraps an angle to (−π, π]. Branches for the common case |a| ≤ 3π (sums and differences
/// of wrapped angles), std::remainder otherwise; non-finite input is returned unchanged.
inline double wrap_angle(double a) {
  constexpr double two_pi = 2.0 * kPi;
  if (a > kPi) {
    a -= two_pi;
    if (a > kPi) a = std::remainder(a, two_pi);
  } else if (a <= -kPi) {
    a += two_pi;
    if (a <= -kPi) a = std::remainder(a, two_pi);
  }
  return a <= -kPi ? a + two_pi : a;
}

// =========================================================================================
// A. Correcting the accelerometer readings (eq. 10–15)
// =========================================================================================

/// Eq. 13: the crude centrifugal model a_C = ω_z² · [ω₁, ω₂, 0], m/s².
/// ω₁, ω₂ (m) are calibration constants. For an IMU at lever arm r from the spin axis the
/// accelerometer sees ω × (ω × r) = −ω_z² [r_x, r_y, 0] (for ω = [0, 0, ω_z]), so
/// ω₁ = −r_x and ω₂ = −r_y. `yaw_rate_rad_s` is the bias-corrected gyro z rate.
inline Vec3 centrifugal_acceleration(double yaw_rate_rad_s, double omega_1_m, double omega_2_m) {
  const double w2 = yaw_rate_rad_s * yaw_rate_rad_s;
  return {w2 * omega_1_m, w2 * omega_2_m, 0.0};
}

/// Eq. 14–15: a_cor = (a_measured − a_C) / |g|, dimensionless (1 = one g), with 1/|g| given
/// (the filter divides once, at construction). Not re-normalised to unit length: its norm
/// feeds the gate of eq. 35–36.
inline Vec3 corrected_accelerometer(const Vec3& acc_m_s2, double yaw_rate_rad_s, double omega_1_m, double omega_2_m,
                                    double inv_gravity_m_s2) {
  return (acc_m_s2 - centrifugal_acceleration(yaw_rate_rad_s, omega_1_m, omega_2_m)) * inv_gravity_m_s2;
}

/// A body-frame vector fixed in the earth frame, carried over one step of the body's rotation:
/// R(φ)ᵀ v with φ = ω Δt, to second order, v − φ × v + ½ φ × (φ × v) (error O(|φ|³|v|):
/// 4e-6 of |v| per step at 15.5 rad/s and 512 Hz, and the low-pass below forgets it).
inline Vec3 transport_body_vector(const Vec3& v, const Vec3& rate_rad_s, double dt) {
  const Vec3 phi = rate_rad_s * dt;
  const Vec3 c = phi.cross(v);
  return v - c + 0.5 * phi.cross(c);
}

/// Extension of part A (acc_lowpass_tau_s; not in the paper): â_cor low-passed in the frame
/// the gyro carries, the almost-inertial frame of Laidig & Seel, "VQF", Information Fusion 91
/// (2023), §4.2 (there τ_acc): the state, a body-frame vector, is first carried over the step
/// by the bias-corrected gyro (so a real rotation does not lag), then moved towards the new
/// sample by the first-order factor `gain` = Δt/(τ + Δt) (LowPassGain). Gravity is fixed in the earth frame and
/// passes; accelerations that average out over τ — hand-held translation, a multicopter's
/// manoeuvres, and in a spin about body z the centrifugal term and the rotor vibration, both
/// fixed in the rotating body — are attenuated. Why: eq. 35–36 test only the norm of â_cor,
/// and a horizontal acceleration a changes it by ≈ a²/2g², so accelerations of up to ≈ 0.23 g
/// (α = 3, σ_a = 0.05 m/s²) pass the gate and each accepted sample steps the tilt towards a
/// wrong vertical.
inline Vec3 transported_lowpass_step(const Vec3& state, const Vec3& sample, const Vec3& rate_rad_s, double dt,
                                     double gain) {
  const Vec3 carried = transport_body_vector(state, rate_rad_s, dt);
  return carried + gain * (sample - carried);
}

/// The factor Δt/(τ + Δt) of a first-order low-pass, kept for the last Δt: time steps are
/// almost always the nominal one, so the division is made once instead of every sample.
class LowPassGain {
 public:
  explicit LowPassGain(double tau_s = 0.0) : tau_s_(tau_s) {}
  double operator()(double dt) {
    if (dt != dt_) {
      dt_ = dt;
      gain_ = dt / (tau_s_ + dt);
    }
    return gain_;
  }

 private:
  double tau_s_;
  double dt_ = -1.0;
  double gain_ = 0.0;
};

// =========================================================================================
// B. Attitude from the accelerometer: one gradient-descent step per sample (eq. 16–24)
// =========================================================================================

/// Body-frame up direction predicted by q: q* ⊗ [0, 0, 0, 1] ⊗ q (eq. 16 with eq. 19),
/// for a unit q. (For a non-unit q this is the polynomial of eq. 21 without a_cor.)
inline Vec3 gravity_direction_body(const Vec4& q) {
  const double w = q[0], x = q[1], y = q[2], z = q[3];
  return {2.0 * (x * z - w * y), 2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y)};
}

/// Eq. 21: f_g(q, ĝ, â_cor) = q* ⊗ ĝ ⊗ q − â_cor (vector part), ĝ = [0 0 0 1] (eq. 19).
inline Vec3 gravity_residual(const Vec4& q, const Vec3& a_cor) { return gravity_direction_body(q) - a_cor; }

/// Eq. 22: the 3×4 Jacobian J_g = ∂f_g/∂q of eq. 21 (the paper prints it as "J_gᵀ",
/// docs/afckf.md; the gradient of eq. 18/23 is ∇f = J_gᵀ f_g).
inline Mat34 gravity_jacobian(const Vec4& q) { return gravity_objective_jacobian(q); }

/// Eq. 24 with a floor: μ_t = max(β ‖q̇_ω,t‖, mu_min) · Δt, where ‖q̇_ω,t‖ = ½ ‖ω‖ is the
/// norm of the quaternion rate of eq. 25 for a unit q. `mu_min_per_s` (1/s) is a floor on
/// μ_t/Δt that this project adds: eq. 24 alone gives μ = 0 at rest, so the accelerometer
/// could never correct a stationary filter. Expressing the floor per second keeps it
/// independent of the sampling rate; mu_min_per_s = 0 is the paper's eq. 24 exactly.
inline double gradient_step_size(const Vec3& rate_rad_s, double dt, double beta, double mu_min_per_s) {
  return std::max(beta * 0.5 * rate_rad_s.norm(), mu_min_per_s) * dt;
}

/// One normalised gradient-descent step (eq. 17, 18, 23), evaluated at q_prev = q_{t−1}.
struct GradientStep {
  Vec4 quaternion = Vec4(1, 0, 0, 0);  ///< q_∇,t, re-normalised (eq. 3)
  Mat34 jacobian = Mat34::Zero();      ///< J_g(q_{t−1}) (eq. 22), reused by eq. 33
  double gradient_norm = 0.0;          ///< ‖∇f_g‖
  bool valid = false;                  ///< false when ∇f_g vanishes or is not finite (no direction)
};

/// q_∇,t = q_{t−1} − μ ∇f_g/‖∇f_g‖ with ∇f_g = J_gᵀ(q_{t−1}) f_g(q_{t−1}, â_cor,t) (eq. 23),
/// then re-normalised. When the gradient has no direction, `valid` is false and the
/// quaternion is q_prev.
inline GradientStep gradient_descent_step(const Vec4& q_prev, const Vec3& a_cor, double step) {
  GradientStep out;
  out.quaternion = q_prev;
  out.jacobian = gravity_jacobian(q_prev);
  const Vec4 gradient = out.jacobian.transpose() * gravity_residual(q_prev, a_cor);
  const double gnorm2 = gradient.squaredNorm();
  const double q_dot_g = q_prev.dot(gradient);
  const double gnorm = std::sqrt(gnorm2);
  out.gradient_norm = gnorm;
  if (!(gnorm > 1e-300) || !std::isfinite(gnorm) || !std::isfinite(step)) return out;
  const double s = step / gnorm;
  // ‖q_{t−1} − s ∇f‖² from scalars (q_{t−1}·q_{t−1} for a unit q_prev is not assumed).
  const double qn2 = q_prev.squaredNorm() - 2.0 * s * q_dot_g + step * step;
  if (!(qn2 > 1e-24) || !std::isfinite(qn2)) return out;
  const double inv_qn = 1.0 / std::sqrt(qn2);
  out.quaternion = (q_prev - s * gradient) * inv_qn;
  out.valid = true;
  return out;
}

// =========================================================================================
// C. Roll and pitch from the additive EKF (eq. 25–38 and the AEKF algorithm)
// =========================================================================================

/// Ξ(q) with q ⊗ [0, v] = Ξ(q) v (4×3). For a unit q its columns are orthonormal and
/// orthogonal to q, so Ξ Ξᵀ = I₄ − q qᵀ.
inline Mat43 xi_matrix(const Vec4& q) {
  const double w = q[0], x = q[1], y = q[2], z = q[3];
  Mat43 xi;
  xi << -x, -y, -z,  //
      w, -z, y,      //
      z, w, -x,      //
      -y, x, w;
  return xi;
}

/// Eq. 25: q̇_ω = ½ q ⊗ [0, ω].
inline Vec4 quaternion_rate(const Vec4& q, const Vec3& rate_rad_s) { return 0.5 * (xi_matrix(q) * rate_rad_s); }

/// Eq. 26/31 and the first AEKF step: q_ω,t = q_{t−1} + ½ q_{t−1} ⊗ [0, ω_cor,t] Δt, then
/// normalised. Returns q_prev when the result has no direction.
/// The normalisation is 1/‖q‖ = (1 + x)^(−1/2) with x = ‖q‖² − 1, which for a unit q_prev is
/// (‖ω‖Δt/2)² (the increment is orthogonal to q_prev): for |x| ≤ 1e-3 (‖ω‖Δt ≤ 0.063 rad)
/// the series 1 − x/2 + 3x²/8, whose error 5x³/16 ≤ 3e-10 is far below the 1e-6 the contract
/// allows, and which has no square root or division on the filter's critical path; the exact
/// 1/√ otherwise.
inline Vec4 predict_quaternion(const Vec4& q_prev, const Vec3& rate_rad_s, double dt) {
  const Vec4 q = q_prev + quaternion_rate(q_prev, rate_rad_s) * dt;
  const double x = q.squaredNorm() - 1.0;
  if (std::abs(x) <= 1e-3) return q * (1.0 + x * (-0.5 + 0.375 * x));
  const double n = std::sqrt(x + 1.0);
  if (!(n > 1e-12) || !std::isfinite(n)) return q_prev;
  return q * (1.0 / n);
}

/// Eq. 31, process noise, read as (docs/afckf.md) Q_t = (Δt²/4) Ξ(q) diag(σ_ω²) Ξ(q)ᵀ: the
/// covariance of e_q,ω = ½ q ⊗ [0, e_ω] Δt (eq. 30). With the same σ on all three axes
/// (eq. 27 with σ_x = σ_y = σ_z) this is (Δt² σ²/4)(I₄ − q qᵀ) for a unit q, which is
/// what is computed (tests compare it with the explicit product).
inline Mat4 process_noise(const Vec4& q, double dt, double gyro_sigma_rad_s) {
  const double c = 0.25 * dt * dt * gyro_sigma_rad_s * gyro_sigma_rad_s;
  return c * (Mat4::Identity() - q * q.transpose());
}

/// Eq. 33: R_t = μ_t²/‖∇f_g‖² · J_gᵀ Σ_acc² J_g (4×4), with Σ_acc = σ·I₃ (eq. 34) in units
/// of g because â_cor is (eq. 15). R_t is singular along the direction that rotates q
/// about earth z (the null space of J_g): gravity says nothing about yaw.
inline Mat4 measurement_noise(const Mat34& jacobian, double step, double gradient_norm, double acc_sigma_g) {
  const double scale = step * acc_sigma_g / gradient_norm;
  return (scale * scale) * (jacobian.transpose() * jacobian);
}

/// Eq. 37–38, read as the gate width (docs/afckf.md): λ_a = α ‖Σ_a [1 1 1]ᵀ‖ / |g|, a
/// tolerance on |‖â_cor‖ − 1| in units of g. (Printed, eq. 38 has a leading "‖g/‖g‖‖ +",
/// i.e. λ_a ≈ 1 + …, which compared with |ξ| of eq. 36 would almost never gate.) With
/// the same σ on all axes ‖Σ_a [1 1 1]ᵀ‖ = √3 σ.
inline double accelerometer_gate_width(double alpha, double acc_sigma_m_s2, double gravity_m_s2) {
  return alpha * std::sqrt(3.0) * acc_sigma_m_s2 / gravity_m_s2;
}

/// Eq. 35–36: the update is used (R_t finite) when |ξ| = |‖â_cor‖ − 1| ≤ λ_a, skipped
/// (R_t = ∞) otherwise. Evaluated without the square root: |‖â‖ − 1| ≤ λ ⇔
/// (max(1 − λ, 0))² ≤ ‖â‖² ≤ (1 + λ)², bounds computed once (the same test up to rounding at
/// the bounds).
struct AccelerometerGate {
  double lower_squared = 1.0, upper_squared = 1.0;
  explicit AccelerometerGate(double gate_width = 0.0) {
    const double lo = std::max(1.0 - gate_width, 0.0), hi = 1.0 + gate_width;
    lower_squared = lo * lo;
    upper_squared = hi * hi;
  }
  bool open(const Vec3& a_cor) const {
    const double n2 = a_cor.squaredNorm();
    return n2 >= lower_squared && n2 <= upper_squared;
  }
};

/// Innovation covariance floor: S = P + R + ε I with ε = kInnovationFloorRelative ·
/// tr(P + R)/4 + kInnovationFloorAbsolute. P and R are both (nearly) singular along q
/// (no process noise there and, level, no measurement noise), and R alone is singular
/// along yaw; when ‖∇f‖ is tiny R exceeds P by many decades. Without the floor S can then
/// be numerically indefinite and the Cholesky factor meaningless; with it cond(S) ≤ ~10¹²
/// and the gain tends to 0 where R ≫ P, its exact limit. Negligible otherwise.
inline constexpr double kInnovationFloorRelative = 1e-12;
inline constexpr double kInnovationFloorAbsolute = 1e-30;
/// Floor on the diagonal of P after each update (P must stay positive definite).
inline constexpr double kCovarianceFloor = 1e-18;

/// AEKF prediction with Φ = Λ = I, as the paper states: q_ω,t (eq. 31 + normalisation)
/// and P_{t,t−1} = P_{t−1,t−1} + Q_t. Eq. 31 is linear in q with transition matrix
/// I + (Δt/2)Ω(ω), so Φ = I is a first-order simplification: P does not turn with q.
/// In a 15.5 rad/s spin (0.03 rad per sample at 500 Hz) it performs as well as the exact
/// Jacobian once the update ignores the radial direction (see ekf_update), so the paper's
/// choice is kept (test_afckf_accel_correction.cpp runs that spin).
/// Q_t is evaluated at q_{t−1}, as eq. 30–31 define it (e_q,ω = ½ q_{t−1} ⊗ [0, e_ω] Δt).
inline void ekf_predict(Vec4& q, Mat4& covariance, const Vec3& rate_rad_s, double dt, double gyro_sigma_rad_s) {
  covariance += process_noise(q, dt, gyro_sigma_rad_s);
  q = predict_quaternion(q, rate_rad_s, dt);
}

/// The measurement q_∇,t turned about the earth vertical onto the prediction's heading:
/// t ⊗ q_∇ with t the twist about earth z of d = q_ω ⊗ q_∇* (d = swing ⊗ twist), so that
/// q_ω ⊗ (t ⊗ q_∇)* is a pure swing, a rotation about a horizontal axis.
/// Why (H = I, eq. 32): q_∇,t is a step from q_{t−1} (eq. 23), so its yaw is q_{t−1}'s –
/// gravity cannot move it – while q_ω,t's yaw has advanced by the gyro's yaw increment.
/// With H = I that difference (0.0155 per sample at 15.5 rad/s and 500 Hz) would be an
/// innovation; R_t is singular along yaw and P is not isotropic, so the gain leaks part of
/// it into roll and pitch (several degrees in a 15.5 rad/s spin, test_afckf_ekf.cpp).
/// A rotation about earth z leaves the body-frame gravity direction — all that the
/// accelerometer measured — unchanged, so this removes only the spurious yaw innovation.
/// Returns q_meas unchanged when the difference is a half turn about a horizontal axis
/// (no defined twist).
inline Vec4 align_measurement_yaw(const Vec4& q_meas, const Vec4& q_pred) {
  const Vec4 conj(q_meas[0], -q_meas[1], -q_meas[2], -q_meas[3]);
  const Vec4 d = quat_multiply_wxyz(q_pred, conj);
  const double n = std::sqrt(d[0] * d[0] + d[3] * d[3]);
  if (!(n > 1e-9)) return q_meas;
  const double inv = 1.0 / n;
  return quat_multiply_wxyz(Vec4(d[0] * inv, 0.0, 0.0, d[3] * inv), q_meas);
}

/// LDLᵀ factorisation S = L D Lᵀ of a symmetric 4×4 matrix (L unit lower triangular, D
/// diagonal), unrolled: no square roots, and Eigen's LDLT/LLT run their generic dynamic-block
/// loops even for a fixed 4×4 (several times the instructions; docs/afckf.md, "Speed").
/// Writes L below the diagonal of `factor` and D on its diagonal; returns false when S is
/// not numerically positive definite (a pivot ≤ 0 or NaN).
inline bool ldlt_factor(const Mat4& s, Mat4* factor) {
  Mat4& f = *factor;
  const double d0 = s(0, 0);
  if (!(d0 > 0.0)) return false;
  const double i0 = 1.0 / d0;
  const double l10 = s(1, 0) * i0, l20 = s(2, 0) * i0, l30 = s(3, 0) * i0;
  const double d1 = s(1, 1) - l10 * s(1, 0);
  if (!(d1 > 0.0)) return false;
  const double i1 = 1.0 / d1;
  const double e21 = s(2, 1) - l20 * s(1, 0), e31 = s(3, 1) - l30 * s(1, 0);  // L D parts
  const double l21 = e21 * i1, l31 = e31 * i1;
  const double d2 = s(2, 2) - l20 * s(2, 0) - l21 * e21;
  if (!(d2 > 0.0)) return false;
  const double e32 = s(3, 2) - l30 * s(2, 0) - l31 * e21;
  const double l32 = e32 * (1.0 / d2);
  const double d3 = s(3, 3) - l30 * s(3, 0) - l31 * e31 - l32 * e32;
  if (!(d3 > 0.0)) return false;
  f.setZero();
  f(0, 0) = d0;
  f(1, 1) = d1;
  f(2, 2) = d2;
  f(3, 3) = d3;
  f(1, 0) = l10;
  f(2, 0) = l20;
  f(3, 0) = l30;
  f(2, 1) = l21;
  f(3, 1) = l31;
  f(3, 2) = l32;
  return true;
}

/// Kalman gain K = P S⁻¹ for S = L D Lᵀ (from ldlt_factor) and a symmetric P, by column
/// operations on contiguous 4-vectors: Z = P L⁻ᵀ (Z Lᵀ = P, columns left to right), then
/// W = Z D⁻¹, then K = W L⁻¹ (K L = W, right to left).
inline Mat4 kalman_gain(const Mat4& covariance, const Mat4& ldlt) {
  const Vec4 inv_d = ldlt.diagonal().cwiseInverse();
  Mat4 z;
  for (int j = 0; j < 4; ++j) {
    Vec4 col = covariance.col(j);
    for (int k = 0; k < j; ++k) col -= ldlt(j, k) * z.col(k);
    z.col(j) = col;
  }
  Mat4 k;
  for (int j = 3; j >= 0; --j) {
    Vec4 col = z.col(j) * inv_d[j];
    for (int m = j + 1; m < 4; ++m) col -= ldlt(m, j) * k.col(m);
    k.col(j) = col;
  }
  return k;
}

/// AEKF update with H = I (eq. 32: the measurement is the whole quaternion q_∇,t):
///   K = P (P + R)⁻¹,  q = q_ω + K (q_∇ − q_ω), normalised,  P = (I − K) P.
/// q_∇ is first flipped to q_ω's hemisphere (q and −q are the same attitude; the linear
/// update must not average across). With H = I every component of q_∇ counts as measured,
/// including its yaw, which gravity cannot observe: the caller first aligns that yaw to
/// the prediction (align_measurement_yaw); the output's yaw comes from channel E anyway.
/// Radial direction: the norm of a quaternion carries no attitude information, yet P is
/// (nearly) singular along q_ω (no process noise along q) and R_t is exactly singular along
/// q_{t−1}, where J_g was evaluated (eq. 22 annihilates it). Two hard constraints in
/// directions only ω Δt apart act as a lever that turns second-order radial differences
/// into first-order corrections: at rest with a 1 °/s gyro bias the update cancelled the
/// gyro drift exactly, froze the estimate and starved the bias integral. The measurement
/// is therefore given no weight along q: R_t + tr(P + R_t) q_ω q_ωᵀ replaces R_t.
/// One fixed-size 4×4 LDLᵀ solve; P is kept exactly symmetric and its diagonal floored.
/// Returns false (and changes nothing) when S is not positive definite or the result is
/// not finite.
inline bool ekf_update(Vec4& q, Mat4& covariance, const Vec4& q_measured, const Mat4& r) {
  const Vec4 z = q.dot(q_measured) < 0.0 ? Vec4(-q_measured) : q_measured;
  // No weight along q itself (see the comment above): S = P + R + tr(P + R) q qᵀ + ε I.
  Mat4 s = covariance + r;
  s.noalias() += s.trace() * (q * q.transpose());
  s.diagonal().array() += kInnovationFloorRelative * 0.25 * s.trace() + kInnovationFloorAbsolute;
  Mat4 factor;
  if (!ldlt_factor(s, &factor)) return false;
  const Mat4 k = kalman_gain(covariance, factor);
  const Vec4 innovation = z - q;
  const Vec4 q_new =
      q + k.col(0) * innovation[0] + k.col(1) * innovation[1] + k.col(2) * innovation[2] + k.col(3) * innovation[3];
  const double n = q_new.norm();
  if (!(n > 1e-12) || !std::isfinite(n) || !k.allFinite()) return false;
  // P = (I − K) P, symmetric in exact arithmetic (P S⁻¹ P): its lower triangle is mirrored
  // onto the upper so P is exactly symmetric, and the diagonal is floored.
  Mat4 p_new;
  for (int j = 0; j < 4; ++j)
    p_new.col(j) = covariance.col(j) - (k.col(0) * covariance(0, j) + k.col(1) * covariance(1, j) +
                                        k.col(2) * covariance(2, j) + k.col(3) * covariance(3, j));
  for (int j = 0; j < 4; ++j) {
    p_new(j, j) = std::max(p_new(j, j), kCovarianceFloor);
    for (int i = j + 1; i < 4; ++i) p_new(j, i) = p_new(i, j);
  }
  covariance = p_new;
  q = q_new * (1.0 / n);
  return true;
}

/// Extension of part C (AfckfParams::tilt_only_update; ekf_update is eq. 32–33 as printed):
/// the update of the AEKF in the two directions gravity informs, B = [e_x, e_y], the tangents
/// of q_ω for rotations about the earth's x and y axes ([0, 1, 0, 0] ⊗ q and [0, 0, 1, 0] ⊗ q,
/// orthonormal and orthogonal to q):
///   ν = Bᵀ (q_∇ − q_ω),  S = Bᵀ P B + Bᵀ R B + ε I₂,  K = P B S⁻¹,
///   q = normalise(q_ω + K ν less its component along e_h = [0, 0, 0, 1] ⊗ q_ω),
///   P = P − K Bᵀ P,  then  P = P − P e_h e_hᵀ P / (e_hᵀ P e_h + tr(P + R)).
/// R = (μ σ_a / ‖∇f‖)² J_gᵀ J_g of eq. 33 enters as `jacobian` and `r_scale` = μ σ_a / ‖∇f‖:
/// Bᵀ R B = r_scale² (J_g B)ᵀ (J_g B), without forming R.
/// Why: eq. 33's R_t is zero along the heading direction e_h (J_g annihilates it), so the update
/// as printed treats the heading as perfectly measured and collapses P along e_h; with Φ = I P
/// does not turn with q, and once the body has rotated part of that collapsed direction is tilt:
/// the filter then believes it knows the tilt and stops correcting it (BROAD's fast-rotation
/// trials). Here gravity informs only the tilt; the heading correction is removed, which makes
/// the update a swing to first order (part E owns the heading); and the heading direction gets
/// a zero-innovation pseudo-measurement of variance tr(P + R), large against the tilt
/// variances, so no heading information enters but P's heading variance stays of the order of
/// the rest of P instead of growing without bound, which Φ = I would turn into tilt variance
/// when the body rotates (docs/afckf.md).
/// A 2×2 solve instead of 4×4, and q_∇ needs no yaw alignment (Bᵀ drops its heading).
/// Returns false (and changes nothing) when S is not positive definite or the result is not
/// finite.
inline bool ekf_update_tilt(Vec4& q, Mat4& covariance, const Vec4& q_measured, const Mat34& jacobian, double r_scale) {
  const double w = q[0], x = q[1], y = q[2], z = q[3];
  const Vec4 e_x(-x, w, -z, y), e_y(-y, z, w, -x), e_heading(-z, -y, x, w);
  const Vec4 meas = q.dot(q_measured) < 0.0 ? Vec4(-q_measured) : q_measured;
  const Vec4 d = meas - q;
  const double nu_x = e_x.dot(d), nu_y = e_y.dot(d);
  const Vec4 p_x = covariance * e_x, p_y = covariance * e_y;  // P B
  const Vec3 j_x = jacobian * e_x, j_y = jacobian * e_y;      // J_g B
  const double r2 = r_scale * r_scale;
  double s_xx = e_x.dot(p_x) + r2 * j_x.squaredNorm();
  double s_yy = e_y.dot(p_y) + r2 * j_y.squaredNorm();
  const double s_xy = 0.5 * (e_x.dot(p_y) + e_y.dot(p_x)) + r2 * j_x.dot(j_y);
  const double floor = kInnovationFloorRelative * 0.5 * (s_xx + s_yy) + kInnovationFloorAbsolute;
  s_xx += floor;
  s_yy += floor;
  const double det = s_xx * s_yy - s_xy * s_xy;
  if (!(s_xx > 0.0) || !(det > 0.0) || !std::isfinite(det)) return false;
  const double inv_det = 1.0 / det;
  // S⁻¹ = [s_yy, −s_xy; −s_xy, s_xx] / det; K = [p_x p_y] S⁻¹.
  const Vec4 k_x = (s_yy * p_x - s_xy * p_y) * inv_det;
  const Vec4 k_y = (s_xx * p_y - s_xy * p_x) * inv_det;
  Vec4 dq = k_x * nu_x + k_y * nu_y;
  dq -= e_heading.dot(dq) * e_heading;
  const Vec4 q_new = q + dq;
  const double n = q_new.norm();
  if (!(n > 1e-12) || !std::isfinite(n) || !k_x.allFinite() || !k_y.allFinite()) return false;
  // P₁ = P − K Bᵀ P = P − k_x p_xᵀ − k_y p_yᵀ (symmetric: P B S⁻¹ Bᵀ P), then the heading
  // pseudo-measurement P₁ − h hᵀ / (e_hᵀ h + v_h) with h = P₁ e_h = p_h − k_x (p_x·e_h) −
  // k_y (p_y·e_h), in one pass; v_h = tr(P + R) of the P before the update. The lower
  // triangle is computed and mirrored, the diagonal floored.
  const double heading_variance = covariance.trace() + r2 * (j_x.squaredNorm() + j_y.squaredNorm());
  const Vec4 p_h = covariance * e_heading;
  const Vec4 h = p_h - k_x * p_x.dot(e_heading) - k_y * p_y.dot(e_heading);
  const double g_h = 1.0 / (e_heading.dot(h) + heading_variance);
  const Vec4 g_h_h = g_h * h;
  for (int j = 0; j < 4; ++j)
    for (int i = j; i < 4; ++i) {
      double v = covariance(i, j) - k_x[i] * p_x[j] - k_y[i] * p_y[j] - g_h_h[i] * h[j];
      if (i == j) v = std::max(v, kCovarianceFloor);
      covariance(i, j) = v;
      covariance(j, i) = v;
    }
  q = q_new * (1.0 / n);
  return true;
}

// =========================================================================================
// D. Gyroscope bias drift correction by integral feedback (eq. 39–42)
// =========================================================================================

/// Eq. 42: ρ = √(3/4) ω_d (eq. 41 with the same drift rate ω_d on each axis).
inline double bias_integral_gain(double omega_d) { return std::sqrt(0.75) * omega_d; }

/// Eq. 40: ω_e,t = â_cor × (q_{t−1}* ⊗ [0, ĝ] ⊗ q_{t−1}), measured × predicted up direction
/// in the body frame (Mahony's ω_mes). Zero along gravity: yaw bias is not observable.
inline Vec3 gravity_error(const Vec3& a_cor, const Vec4& q_prev) { return a_cor.cross(gravity_direction_body(q_prev)); }

/// Angle between two non-zero vectors, rad (atan2 of |a × b| and a·b: accurate near 0 and π).
inline double tilt_angle(const Vec3& a, const Vec3& b) { return std::atan2(a.cross(b).norm(), a.dot(b)); }

/// Anti-windup (added by this project): ω_e with its norm clipped at `limit`. The integral
/// is meant to learn a slowly drifting bias, which shows as a small steady gravity error;
/// a large error is an attitude error (a wrong initial attitude, or drift accumulated while
/// the gate was closed) that the gradient step removes within seconds, and integrating it
/// winds up a false bias that is slow to unwind (docs/afckf.md has the size measured after
/// a wrong start). The filter clips at λ_a, the angle accelerometer noise explains.
inline Vec3 clip_gravity_error(const Vec3& omega_e, double limit) {
  const double n = omega_e.norm();
  return n > limit ? Vec3(omega_e * (limit / n)) : omega_e;
}

/// Eq. 40 integrated one step: b_t = b_{t−1} − ρ ω_e,t Δt.
/// Sign: eq. 40 is printed b = +ρ Σ ω_e Δt with ω_cor = ω_gyro − b (eq. 39), which
/// diverges: a positive x bias tilts the estimate by +ε about x, the predicted up
/// direction becomes [0, sin ε, cos ε] and â × ĝ = [−sin ε, 0, 0], so "+" would push the
/// bias estimate away from the truth. The integral converges with the minus sign (as in
/// Mahony's ḃ = −k_I ω_mes); tests/test_afckf_bias.cpp pins it.
inline Vec3 bias_integral_step(const Vec3& bias_rad_s, const Vec3& omega_e, double rho, double dt) {
  return bias_rad_s - (rho * dt) * omega_e;
}

/// Extension of part D (heading_bias_gain; not in the paper): integral feedback of the yaw
/// channel's innovation e = wrap(ψ_m − ψ_ω) into the bias along the body's up direction g_B,
///     b ← b − ρ_ψ w e Δt_m g_B,
/// with w ∈ [0, 1] the trust in the field (1 − y of eq. 47) and Δt_m the time since the last
/// fresh magnetometer sample. Why: eq. 40 learns the bias from gravity only, which cannot see
/// the component along the vertical; part E then integrates that component into the heading
/// forever, and the magnetometer gain has to be large enough to pull it back. Sign: a bias
/// along up that is too small makes ψ_ω run ahead of ψ_m (e < 0), which raises b along up.
inline Vec3 heading_bias_step(const Vec3& bias_rad_s, double yaw_innovation_rad, double weight, double gain,
                              double dt_mag, const Vec3& up_body) {
  return bias_rad_s - (gain * weight * yaw_innovation_rad * dt_mag) * up_body;
}

/// Thresholds of RestDetector, SI units.
struct RestThresholds {
  double gyro_rad_s = 0.0;  ///< on |ω_f − ω_lp| and on |ω_lp − b|
  double acc_m_s2 = 0.0;    ///< on |a_f − a_lp|
  double min_time_s = 0.0;  ///< how long both must hold
};

/// Extension of part D (rest_bias_tau_s; not in the paper): rest detection as in Laidig &
/// Seel, "VQF" (2023), §4.4 — rest when the readings stay within thresholds of their low-pass
/// values for a minimum time, and the low-passed gyro is then the bias. Unlike VQF the test
/// compares a short low-pass (kVibrationTau, against rotor vibration at ≈ 150 Hz, which is not
/// motion) with the reference low-pass (kReferenceTau, VQF's 0.5 s), so a hovering multicopter
/// counts as still. Why: eq. 40 learns a bias only through the tilt error it has already
/// caused, over tens of seconds; at rest the gyro reads the bias itself.
class RestDetector {
 public:
  static constexpr double kVibrationTau = 0.05;  ///< s
  static constexpr double kReferenceTau = 0.5;   ///< s

  /// Feeds one usable sample (gyro rad/s, accelerometer m/s²) of step dt > 0, judged against
  /// the current bias estimate; returns true while at rest for at least min_time_s.
  bool update(const Vec3& gyro, const Vec3& acc, const Vec3& bias, double dt, const RestThresholds& th) {
    if (!initialised_) {
      gyro_fast_ = gyro_ref_ = gyro;
      acc_fast_ = acc_ref_ = acc;
      initialised_ = true;
    }
    const double k_fast = fast_gain_(dt), k_ref = reference_gain_(dt);
    gyro_fast_ += k_fast * (gyro - gyro_fast_);
    acc_fast_ += k_fast * (acc - acc_fast_);
    gyro_ref_ += k_ref * (gyro_fast_ - gyro_ref_);
    acc_ref_ += k_ref * (acc_fast_ - acc_ref_);
    const double g2 = th.gyro_rad_s * th.gyro_rad_s;
    const bool still = (gyro_fast_ - gyro_ref_).squaredNorm() < g2 && (gyro_ref_ - bias).squaredNorm() < g2 &&
                       (acc_fast_ - acc_ref_).squaredNorm() < th.acc_m_s2 * th.acc_m_s2;
    still_s_ = still ? still_s_ + dt : 0.0;
    return still_s_ >= th.min_time_s;
  }
  /// The reference low-pass of the gyro: the bias estimate while at rest, rad/s.
  const Vec3& gyro_lowpass() const { return gyro_ref_; }
  /// How long the readings have been still, s.
  double still_seconds() const { return still_s_; }

 private:
  Vec3 gyro_fast_ = Vec3::Zero(), gyro_ref_ = Vec3::Zero();
  Vec3 acc_fast_ = Vec3::Zero(), acc_ref_ = Vec3::Zero();
  double still_s_ = 0.0;
  bool initialised_ = false;
  LowPassGain fast_gain_{kVibrationTau}, reference_gain_{kReferenceTau};
};

// =========================================================================================
// E. Yaw channel (eq. 43–53)
// =========================================================================================

/// Smallest |cos θ| used in the Euler-rate kinematics: they are singular at θ = ±90°.
inline constexpr double kMinCosPitch = 1e-6;

/// Eq. 43's rate ψ̇ = (ω_y sin φ + ω_z cos φ) / cos θ (Z-Y-X Euler kinematics, rad/s) as
/// numerator / denominator (denominator > 0), for callers that only compare the rate
/// (MovingAverageWindow) and so need not divide.
struct YawRateFraction {
  double numerator = 0.0, denominator = 1.0;
  double value() const { return numerator / denominator; }
};
/// Computed from the body-frame up direction g = [−sin θ, sin φ cos θ, cos φ cos θ] without
/// the angles: ψ̇ = (ω_y g_y + ω_z g_z)/(g_y² + g_z²), |cos θ| floored at kMinCosPitch.
inline YawRateFraction euler_yaw_rate_fraction(const Vec3& rate_rad_s, const Vec3& up_body) {
  return {rate_rad_s.y() * up_body.y() + rate_rad_s.z() * up_body.z(),
          std::max(up_body.y() * up_body.y() + up_body.z() * up_body.z(), kMinCosPitch * kMinCosPitch)};
}

/// Eq. 44–45, ψ_m − ψ(q): the magnetometer's yaw minus the Z-Y-X yaw of the attitude q whose
/// roll and pitch level the reading.
/// Eq. 44, corrected (the printed matrix is garbled, docs/afckf.md): the levelled reading is
/// m_h = R_y(θ) R_x(φ) m_B, the field in the frame that has the body's yaw but no tilt, i.e.
/// m_h = R_z(−ψ) m_E. Eq. 45 for ENU: a local field whose horizontal part points at magnetic
/// north, ν east of true north (declination ν, east positive), is m_E = [B_h sin ν, B_h cos ν,
/// B_z]; m_h then has azimuth atan2(m_hy, m_hx) = π/2 − ν − ψ, so ψ_m = atan2(m_hx, m_hy) − ν.
/// (The paper's "arctan(m_y/m_x) + ν" is the NED heading, clockwise from north; in ENU yaw,
/// counter-clockwise from east, the declination enters with the opposite sign.)
/// Evaluated in the earth frame without Euler angles: with m_E = q ⊗ m ⊗ q* = R_z(ψ(q)) m_h,
///     ψ_m − ψ(q) = atan2(m_E,x, m_E,y) − ν,
/// which stays defined at θ = ±90°, where roll and yaw are not (gimbal lock: the printed Euler
/// form makes the yaw channel jump there, and BROAD's hand-held trials pass through it;
/// docs/afckf.md has the jump measured). tests/test_afckf_yaw.cpp checks it against the Euler
/// form of eq. 44–45 written out there.
/// False when the field has no horizontal part in the earth frame.
inline bool magnetometer_heading_offset(const Vec3& mag, const Vec4& q, double declination_rad, double* offset_rad) {
  const double w = q[0], x = q[1], y = q[2], z = q[3];
  // First two rows of R(q) (v_E = R v_B).
  const double m_ex =
      (1.0 - 2.0 * (y * y + z * z)) * mag.x() + 2.0 * (x * y - w * z) * mag.y() + 2.0 * (x * z + w * y) * mag.z();
  const double m_ey =
      2.0 * (x * y + w * z) * mag.x() + (1.0 - 2.0 * (x * x + z * z)) * mag.y() + 2.0 * (y * z - w * x) * mag.z();
  const double h2 = m_ex * m_ex + m_ey * m_ey;
  if (!(h2 > 1e-12 * mag.squaredNorm()) || !std::isfinite(h2)) return false;
  *offset_rad = wrap_angle(std::atan2(m_ex, m_ey) - declination_rad);
  return true;
}

/// Extension of eq. 50 (not in the paper): the reference ‖b_e‖ learnt from the readings, used
/// only when the sensor description gives no field norm. The paper leaves ‖b_e‖ to be known;
/// taking the first fresh sample's norm for the whole recording (this project's previous
/// reading) made a start next to a magnet a disturbance of the fuzzy field test forever: the
/// clean field then read as off by the magnet's share and eq. 51 distrusted it.
///
/// The rule is the field-norm half of VQF's magnetic reference (Laidig & Seel, "VQF: Highly
/// accurate IMU orientation estimation with bias estimation and magnetic disturbance
/// rejection", Information Fusion 91, 2023, Sec. 4.3, and its reference implementation's
/// magNewTime, magNewFirstTime and magNewMinGyr; filters/src/vqf.cpp has the whole of it, with
/// the dip):
///   - a candidate norm follows the readings: a reading within the tolerance of it updates
///     it (the mean of the stretch so far, forgetting over kNewAcceptanceTime), one outside
///     starts a new candidate at that reading;
///   - the time the readings have matched the candidate counts while the body turns at
///     kMinAcceptanceRate or more (a field carried with the body — the vehicle's own, a
///     magnet attached — changes its norm as the body turns; a steady norm under rotation is
///     the field of the place);
///   - once it reaches kFirstAcceptanceTime (no reference accepted yet) or kNewAcceptanceTime
///     (one accepted), the candidate becomes the reference, and follows it while it stays.
/// Unlike VQF, until the first acceptance the first fresh sample's norm is the reference
/// rather than none, so eq. 50 tests the field from the first sample as before; at rest
/// nothing is accepted and that reading stays the reference, as it was. The tolerance is λ_m
/// of eq. 49, the field error at which eq. 47 counts the field as fully disturbed (VQF: 10 %
/// of the norm; λ_m is 9 % of 49 µT at the defaults).
/// The state is a few numbers (no allocation); non-finite or non-positive norms are ignored.
class FieldNormReference {
 public:
  static constexpr double kFirstAcceptanceTime = 5.0;              ///< s, VQF's magNewFirstTime
  static constexpr double kNewAcceptanceTime = 20.0;               ///< s, VQF's magNewTime
  static constexpr double kMinAcceptanceRate = 20.0 * kRadPerDeg;  ///< rad/s, VQF's magNewMinGyr

  /// Feeds one fresh magnetometer sample: its norm, the body's rate norm |ω| (rad/s), the
  /// tolerance (λ_m, mag unit) and the time since the previous fresh sample (s, the time
  /// this one counts for; the filter's magnetometer_gap_seconds). Returns the reference, 0
  /// until a usable norm was seen.
  double update(double norm, double rate_rad_s, double tolerance, double sample_period_s) {
    if (!(norm > 0.0) || !std::isfinite(norm)) return reference_;
    if (!(reference_ > 0.0)) {
      reference_ = norm;  // provisional: the first reading's, until a candidate is accepted
      start_candidate(norm);
      return reference_;
    }
    if (std::abs(norm - candidate_) <= tolerance) {
      const double forgetting = sample_period_s / kNewAcceptanceTime;
      const double gain = std::max(1.0 / samples_, forgetting);
      if (1.0 / samples_ > forgetting) samples_ += 1.0;
      candidate_ += gain * (norm - candidate_);
      if (rate_rad_s >= kMinAcceptanceRate) matched_s_ += sample_period_s;
      if (matched_s_ >= (accepted_ ? kNewAcceptanceTime : kFirstAcceptanceTime)) {
        reference_ = candidate_;
        accepted_ = true;
      }
    } else {
      start_candidate(norm);
    }
    return reference_;
  }
  double reference() const { return reference_; }
  /// True once a candidate has been accepted (the reference is no longer the first reading's).
  bool accepted() const { return accepted_; }

 private:
  void start_candidate(double norm) {
    candidate_ = norm;
    samples_ = 2.0;  // the next matching reading gets weight 1/2: the mean of the two
    matched_s_ = 0.0;
  }
  double reference_ = 0.0;  ///< ‖b_e‖ in use; 0 until a usable norm was seen
  double candidate_ = 0.0;  ///< the candidate norm
  double samples_ = 2.0;    ///< 1 + the readings in the candidate's mean (while it is a mean)
  double matched_s_ = 0.0;  ///< time in motion the readings have matched the candidate, s
  bool accepted_ = false;
};

/// Eq. 47/48 membership y(u) = (ϑ^u − 1)/(ϑ − 1) of the normalised input
/// u = ρ_|m|/λ_m or |ω_ψ|/ω_ψ,sat, clipped to [0, 1]; y' = 1 − y. ϑ sets the curvature
/// (ϑ > 1: convex, small inputs barely count; ϑ < 1: concave); ϑ = 1 is the linear limit.
/// Written with expm1 so it is accurate near ϑ = 1.
class FuzzyMembership {
 public:
  explicit FuzzyMembership(double vartheta = 10.0) {
    ln_vartheta_ = std::log(vartheta);
    linear_ = std::abs(ln_vartheta_) < 1e-9;
    inv_denominator_ = linear_ ? 1.0 : 1.0 / std::expm1(ln_vartheta_);
  }
  double operator()(double u) const {
    // Eq. 50 clips ρ at λ_m; |ω_ψ| is clipped at saturation; NaN counts as the worst case.
    if (!(u < 1.0)) return 1.0;
    if (!(u > 0.0)) return 0.0;
    return linear_ ? u : std::expm1(ln_vartheta_ * u) * inv_denominator_;
  }

 private:
  double ln_vartheta_ = 0.0;
  double inv_denominator_ = 1.0;
  bool linear_ = true;
};

/// The four rule gains κ₁..κ₄ of the inference step (paper: "ideal gain values (κ_i) for
/// the four extreme case sets"). Rule i fires with the min of two memberships:
///   κ₁: field-norm error high (y_m) and yaw rate near saturation (y_ω)
///   κ₂: field-norm error high (y_m) and yaw rate low (y'_ω)
///   κ₃: field-norm error low (y'_m) and yaw rate near saturation (y_ω)
///   κ₄: field-norm error low (y'_m) and yaw rate low (y'_ω)
/// As intended: trust the magnetometer less when its norm is off (κ₂ < κ₄, κ₁ < κ₃) and
/// more when the gyro nears saturation (κ₃ > κ₄, κ₁ > κ₂).
struct FuzzyRuleGains {
  double kappa_1 = 0.0, kappa_2 = 0.0, kappa_3 = 0.0, kappa_4 = 0.0;
};

/// Extension of eq. 46 (kappa_reference_rate_hz; not in the paper): a gain κ meant per sample
/// of a magnetometer at `reference_rate_hz`, for one at `rate_hz`: 1 − (1 − κ)^(f_ref/f), the
/// per-sample gain with the same time constant. Why: eq. 46 applies κ per magnetometer sample,
/// so the heading time constant 1/(κ f) depends on the rate (κ = 0.002 is 5 s at the Bebop's
/// 100 Hz and 1.7 s at BROAD's 286 Hz). Returns κ unchanged when either rate is not positive.
inline double rate_normalised_gain(double kappa, double reference_rate_hz, double rate_hz) {
  if (!(reference_rate_hz > 0.0) || !(rate_hz > 0.0)) return kappa;
  return -std::expm1(std::log1p(-kappa) * (reference_rate_hz / rate_hz));
}

/// Min inference over the four rules and centre-of-gravity defuzzification (eq. 51):
/// κ = Σ w_i κ_i / Σ w_i, w_i = min(·,·). Σ w_i ≥ ½ for memberships in [0, 1].
inline double fuzzy_gain(double y_field, double y_rate, const FuzzyRuleGains& g) {
  const double yf = y_field, nf = 1.0 - y_field, yr = y_rate, nr = 1.0 - y_rate;
  const double w1 = std::min(yf, yr), w2 = std::min(yf, nr);
  const double w3 = std::min(nf, yr), w4 = std::min(nf, nr);
  return (w1 * g.kappa_1 + w2 * g.kappa_2 + w3 * g.kappa_3 + w4 * g.kappa_4) / (w1 + w2 + w3 + w4);
}

/// Eq. 46 on the circle: ψ = ψ_ω + κ · wrap(ψ_m − ψ_ω), wrapped. Equal to the printed
/// (1 − κ) ψ_ω + κ ψ_m whenever the two are on the same side of the ±180° seam, and never
/// blends across it.
inline double blend_yaw(double gyro_yaw_rad, double mag_yaw_rad, double kappa) {
  return wrap_angle(gyro_yaw_rad + kappa * wrap_angle(mag_yaw_rad - gyro_yaw_rad));
}

/// Largest moving-average window (samples): the ring buffer's fixed size.
inline constexpr int kMaxYawWindow = 64;

/// Eq. 53: window i = t e^{−|ψ̇|} samples, rounded half up and clamped to [1, kMaxYawWindow]
/// (t in samples, ψ̇ in rad/s: the window shrinks as the yaw rate grows), evaluated without
/// exp() from thresholds computed once for the scale t: i ≥ k exactly when t e^{−|ψ̇|} ≥ k − ½,
/// i.e. when |ψ̇| ≤ ln(t/(k − ½)); the window is 1 plus the number of those thresholds |ψ̇| is
/// below (the same as rounding t e^{−|ψ̇|} except within rounding of a threshold; tested
/// against the formula).
class MovingAverageWindow {
 public:
  explicit MovingAverageWindow(double scale_samples = 0.0) {
    for (int k = 2; k <= kMaxYawWindow; ++k) {
      const double ratio = scale_samples / (k - 0.5);
      threshold_[k - 2] = ratio >= 1.0 ? std::log(ratio) : -1.0;  // −1: never reached
    }
  }
  /// The window for the rate |numerator| / denominator (denominator > 0), without dividing:
  /// r ≤ threshold ⇔ |numerator| ≤ threshold · denominator. NaN gives 1.
  int operator()(const YawRateFraction& rate) const {
    const double n = std::abs(rate.numerator), d = rate.denominator;
    if (!(n <= threshold_[0] * d)) return 1;  // also NaN
    // Thresholds fall with k: binary search for the last k with r ≤ threshold.
    int lo = 0, hi = kMaxYawWindow - 2;  // threshold_[lo] ≥ r
    while (lo < hi) {
      const int mid = (lo + hi + 1) / 2;
      if (n <= threshold_[mid] * d) lo = mid;
      else hi = mid - 1;
    }
    return lo + 2;
  }

 private:
  std::array<double, kMaxYawWindow - 1> threshold_{};
};

/// Eq. 52 on the circle: the circular mean of the last i yaw values (the mean of their unit
/// vectors), from a fixed-size ring buffer.
class CircularYawAverage {
 public:
  /// Pushes the yaw given by its unit vector (cos ψ, sin ψ).
  void push_direction(const Vec2& yaw_dir) {
    head_ = (head_ + 1) % kMaxYawWindow;
    cos_[head_] = yaw_dir.x();
    sin_[head_] = yaw_dir.y();
    if (count_ < kMaxYawWindow) ++count_;
  }
  int size() const { return count_; }
  /// Unit vector (cos ψ̄, sin ψ̄) of the mean of the last min(window, size()) entries;
  /// (1, 0) when empty, and the newest entry when the mean has no direction.
  Vec2 mean_direction(int window) const {
    const int n = std::clamp(window, 0, count_);
    if (n == 0) return {1.0, 0.0};
    if (n == 1) return {cos_[head_], sin_[head_]};  // already a unit vector
    double c0 = 0.0, s0 = 0.0, c1 = 0.0, s1 = 0.0;  // two accumulators: shorter chains
    int idx = head_;
    int k = 0;
    for (; k + 1 < n; k += 2) {
      const int idx1 = idx == 0 ? kMaxYawWindow - 1 : idx - 1;
      c0 += cos_[idx];
      s0 += sin_[idx];
      c1 += cos_[idx1];
      s1 += sin_[idx1];
      idx = idx1 == 0 ? kMaxYawWindow - 1 : idx1 - 1;
    }
    if (k < n) {
      c0 += cos_[idx];
      s0 += sin_[idx];
    }
    const double c = c0 + c1, s = s0 + s1;
    const double r = std::sqrt(c * c + s * s);
    if (!(r > 1e-9 * n)) return {cos_[head_], sin_[head_]};
    const double inv = 1.0 / r;
    return {c * inv, s * inv};
  }

 private:
  std::array<double, kMaxYawWindow> cos_{};
  std::array<double, kMaxYawWindow> sin_{};
  int head_ = kMaxYawWindow - 1;
  int count_ = 0;
};

/// (cos δ/2, sin δ/2) of the turn δ about the earth vertical given by its unit vector
/// (cos δ, sin δ), with cos(δ/2) ≥ 0, without trigonometric calls; (1, 0) when the vector
/// has no direction.
inline Vec2 half_turn(const Vec2& turn_dir) {
  const double c = turn_dir.x(), s = turn_dir.y();
  // (cos δ/2, sin δ/2) ∝ (1 + c, s), or, away from c = −1, ∝ (|s|, sgn(s)(1 − c)).
  double hc, hs;
  if (c >= 0.0) {
    hc = 1.0 + c;
    hs = s;
  } else {
    hc = std::abs(s);
    hs = s >= 0.0 ? 1.0 - c : c - 1.0;
  }
  const double hn = std::sqrt(hc * hc + hs * hs);
  if (!(hn > 0.0)) return {1.0, 0.0};
  const double inv = 1.0 / hn;
  return {hc * inv, hs * inv};
}

/// The output of part E: R_z(δ) ⊗ q = [cos δ/2, 0, 0, sin δ/2] ⊗ q for the half angle of
/// half_turn, which changes only the Z-Y-X yaw of q, by δ (quat_from_euler(φ, θ, ψ + δ) for
/// q = quat_from_euler(φ, θ, ψ)), with the sign that keeps it in the hemisphere of `previous`
/// (q and −q are one attitude; the output stays continuous). Unit to rounding when q is (the
/// filter rebuilds its output from the normalised q_C every step, so rounding cannot
/// accumulate). Written in scalars: built as a vector, its components went through separate
/// stores that the dot product's wide loads could not forward from.
inline Quat apply_half_turn(const Vec4& q, const Vec2& half, const Quat& previous) {
  const double hc = half.x(), hs = half.y();
  const double w = q[0], x = q[1], y = q[2], z = q[3];
  const double ow = hc * w - hs * z, ox = hc * x - hs * y, oy = hc * y + hs * x, oz = hc * z + hs * w;
  const double sign = ow * previous.w() + ox * previous.x() + oy * previous.y() + oz * previous.z() < 0.0 ? -1.0 : 1.0;
  return Quat(sign * ow, sign * ox, sign * oy, sign * oz);
}

}  // namespace afckf::afckf_parts
