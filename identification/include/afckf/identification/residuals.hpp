#pragma once
// Residual functors of the identification problems (identification.hpp), templated on the
// scalar so ceres::Jet flows through (automatic differentiation). Each is a plain struct
// with the data it needs and `bool operator()(const T*... params, T* residual) const`; they
// are exposed so tests can check them at known constants. Every sensor correction inside
// goes through afckf::apply_calibration (core/calibration.hpp): the same function the
// simulator's error model inverts and the readers apply.
//
// Parameter layouts (all plain arrays):
//   matrix9     3×3 calibration matrix M, row-major
//   offset3     offset b (bias / hard iron)
//   upper6      upper-triangular M: [m00, m01, m02, m11, m12, m22]
//   sym6        symmetric S: [s00, s01, s02, s11, s12, s22]
//   rotation3   angle-axis (rad) of a rotation (Ceres' convention, see rotate_angle_axis)
//   field2      earth-field direction [dip, declination] (rad): B̂_E = [cos δ sin ψ, cos δ cos ψ, −sin δ] (ENU)
//   omega2      eq. 13 constants [ω₁, ω₂] (m)
//   lever3      lever arm r (m), body frame
//   bias2/bias1 accelerometer offset, body x/y and z (m/s²)

#include <Eigen/Core>
#include <cmath>
#include <vector>

#include "afckf/core/calibration.hpp"
#include "afckf/core/rotation.hpp"

namespace afckf::identification {

template <typename T>
using Vector3T = Eigen::Matrix<T, 3, 1>;
template <typename T>
using Matrix3T = Eigen::Matrix<T, 3, 3>;

/// Hamilton quaternion [w, x, y, z] for any scalar.
template <typename T>
struct QuaternionT {
  T w, x, y, z;
};

template <typename T>
QuaternionT<T> multiply(const QuaternionT<T>& p, const QuaternionT<T>& r) {
  return {p.w * r.w - p.x * r.x - p.y * r.y - p.z * r.z, p.w * r.x + p.x * r.w + p.y * r.z - p.z * r.y,
          p.w * r.y - p.x * r.z + p.y * r.w + p.z * r.x, p.w * r.z + p.x * r.y - p.y * r.x + p.z * r.w};
}

template <typename T>
QuaternionT<T> conjugate(const QuaternionT<T>& q) {
  return {q.w, -q.x, -q.y, -q.z};
}

/// Exponential map of a rotation vector (rad); series below 1e-4 rad so a zero rotation
/// keeps finite derivatives.
template <typename T>
QuaternionT<T> rotation_exp(const Vector3T<T>& v) {
  using std::cos;
  using std::sin;
  using std::sqrt;
  const T angle2 = v.squaredNorm();
  if (angle2 < T(1e-8)) {
    const T k = T(0.5) - angle2 / T(48.0);
    return {T(1.0) - angle2 / T(8.0), k * v.x(), k * v.y(), k * v.z()};
  }
  const T angle = sqrt(angle2);
  const T k = sin(T(0.5) * angle) / angle;
  return {cos(T(0.5) * angle), k * v.x(), k * v.y(), k * v.z()};
}

/// Logarithm: rotation vector of q (angle in [0, π]); series near identity.
template <typename T>
Vector3T<T> rotation_log(QuaternionT<T> q) {
  using std::atan2;
  using std::sqrt;
  if (q.w < T(0.0)) q = {-q.w, -q.x, -q.y, -q.z};
  const Vector3T<T> v(q.x, q.y, q.z);
  const T vn2 = v.squaredNorm();
  if (vn2 < T(1e-12)) return (T(2.0) / q.w) * v;
  const T vn = sqrt(vn2);
  return (T(2.0) * atan2(vn, q.w) / vn) * v;
}

/// Rotates p by the angle-axis vector aa (Rodrigues; first order below 1e-8 rad², as
/// ceres::AngleAxisRotatePoint). Written here so this header needs no Ceres (and no glog,
/// whose CHECK would clash with Catch's in the tests).
template <typename T>
Vector3T<T> rotate_angle_axis(const T* aa, const Vector3T<T>& p) {
  using std::cos;
  using std::sin;
  using std::sqrt;
  const Vector3T<T> w(aa[0], aa[1], aa[2]);
  const T theta2 = w.squaredNorm();
  if (theta2 > T(1e-8)) {
    const T theta = sqrt(theta2);
    const Vector3T<T> axis = w / theta;
    const T c = cos(theta), s = sin(theta);
    return p * c + axis.cross(p) * s + axis * (axis.dot(p) * (T(1.0) - c));
  }
  return p + w.cross(p);
}

template <typename T>
Matrix3T<T> matrix_from_row_major(const T* m) {
  Matrix3T<T> out;
  out << m[0], m[1], m[2], m[3], m[4], m[5], m[6], m[7], m[8];
  return out;
}

template <typename T>
Matrix3T<T> matrix_from_upper(const T* u) {
  Matrix3T<T> out;
  out << u[0], u[1], u[2], T(0.0), u[3], u[4], T(0.0), T(0.0), u[5];
  return out;
}

template <typename T>
Matrix3T<T> matrix_from_symmetric(const T* s) {
  Matrix3T<T> out;
  out << s[0], s[1], s[2], s[1], s[3], s[4], s[2], s[4], s[5];
  return out;
}

template <typename T>
Vector3T<T> vector_from(const T* v) {
  return Vector3T<T>(v[0], v[1], v[2]);
}

template <typename T>
Vector3T<T> field_direction(const T* field2) {
  using std::cos;
  using std::sin;
  const T dip = field2[0], declination = field2[1];
  return Vector3T<T>(cos(dip) * sin(declination), cos(dip) * cos(declination), -sin(dip));
}

// ---- Gyroscope --------------------------------------------------------------------------------

/// Rest: the corrected mean rate of a still segment is zero. r = M (ω̄_raw − b) / σ.
struct GyroRestResidual {
  Vec3 mean_raw_rad_s;
  double inv_sigma = 1.0;  ///< 1 / σ of the mean, s/rad
  template <typename T>
  bool operator()(const T* matrix9, const T* offset3, T* residual) const {
    const Vector3T<T> corrected =
        apply_calibration<T>(matrix_from_row_major(matrix9), vector_from(offset3), mean_raw_rad_s.cast<T>());
    for (int i = 0; i < 3; ++i) residual[i] = corrected[i] * T(inv_sigma);
    return true;
  }
};

/// Reference window k..k+N: the rotation integrated from the corrected gyro (trapezoidal
/// rates, q ← q ⊗ exp(½(ω_j + ω_j+1) Δt_j)) against the reference's q_k* ⊗ q_k+N.
/// r = log( (∏ exp(...))* ⊗ Δq_ref ) / σ (rad / rad).
struct GyroWindowResidual {
  std::vector<Vec3> raw_rad_s;  ///< N+1 raw samples k..k+N
  std::vector<double> dt_s;     ///< N steps
  Quat delta_reference;         ///< q_k* ⊗ q_k+N
  double inv_sigma = 1.0;       ///< 1 / σ of the window's rotation error, 1/rad
  template <typename T>
  bool operator()(const T* matrix9, const T* offset3, T* residual) const {
    const Matrix3T<T> m = matrix_from_row_major(matrix9);
    const Vector3T<T> b = vector_from(offset3);
    QuaternionT<T> q{T(1.0), T(0.0), T(0.0), T(0.0)};
    Vector3T<T> previous = apply_calibration<T>(m, b, raw_rad_s[0].cast<T>());
    for (std::size_t j = 0; j < dt_s.size(); ++j) {
      const Vector3T<T> next = apply_calibration<T>(m, b, raw_rad_s[j + 1].cast<T>());
      q = multiply(q, rotation_exp<T>((T(0.5) * T(dt_s[j])) * (previous + next)));
      previous = next;
    }
    const QuaternionT<T> reference{T(delta_reference.w()), T(delta_reference.x()), T(delta_reference.y()),
                                   T(delta_reference.z())};
    const Vector3T<T> error = rotation_log(multiply(conjugate(q), reference));
    for (int i = 0; i < 3; ++i) residual[i] = error[i] * T(inv_sigma);
    return true;
  }
};

/// Weak prior (M − I) / σ on every entry of a 3×3 matrix (9 residuals).
struct MatrixPriorResidual {
  double inv_sigma = 1.0;
  template <typename T>
  bool operator()(const T* matrix9, T* residual) const {
    for (int i = 0; i < 9; ++i) residual[i] = (matrix9[i] - T(i % 4 == 0 ? 1.0 : 0.0)) * T(inv_sigma);
    return true;
  }
};

// ---- Accelerometer at rest --------------------------------------------------------------------

/// ‖M (ā − b)‖ − g for an upper-triangular M, divided by σ (m/s²).
struct AccRestResidual {
  Vec3 mean_raw_m_s2;
  double gravity_m_s2 = kStandardGravity;
  double inv_sigma = 1.0;
  template <typename T>
  bool operator()(const T* upper6, const T* offset3, T* residual) const {
    const Vector3T<T> corrected =
        apply_calibration<T>(matrix_from_upper(upper6), vector_from(offset3), mean_raw_m_s2.cast<T>());
    residual[0] = (corrected.norm() - T(gravity_m_s2)) * T(inv_sigma);
    return true;
  }
};

// ---- Magnetometer -----------------------------------------------------------------------------

/// Ellipsoid: the norm error ‖c‖ − F of c = S (m − b), divided by the gain ‖S ĉ‖ that maps
/// raw noise onto it (a first-order distance in the sensor's own space, where the noise is
/// white: without it a fit would shrink S along a poorly swept axis to shrink its noise),
/// and by σ (µT, raw). F fixed (the scale gauge).
struct MagNormResidual {
  Vec3 raw_uT;
  double field_norm_uT = 1.0;
  double inv_sigma = 1.0;
  template <typename T>
  bool operator()(const T* sym6, const T* offset3, T* residual) const {
    const Matrix3T<T> s = matrix_from_symmetric(sym6);
    const Vector3T<T> corrected = apply_calibration<T>(s, vector_from(offset3), raw_uT.cast<T>());
    const T norm = corrected.norm();
    const T gain = (s * corrected).norm() / norm;
    residual[0] = (norm - T(field_norm_uT)) / gain * T(inv_sigma);
    return true;
  }
};

/// Attitude-aided, in the sensor's space: the raw reading predicted from the reference,
/// m̂ = D B_body + b with D = P·Q (P symmetric, Q a rotation), i.e. the calibration
/// M = D⁻¹ = Qᵀ P⁻¹; residual (m − m̂)/σ (3 residuals, µT raw). B_body is the field at the
/// instant the magnetometer sampled it, a delay τ before the IMU sample that delivers it:
/// B_body = R(q)ᵀ F B̂_E + τ ω × R(q)ᵀ F B̂_E (dB_body/dt = −ω × B_body; first order, ωτ ≪ 1).
/// A 100 Hz magnetometer read out with a 512 Hz IMU lags by 1 ms on average: 0.9° of heading
/// at 15.5 rad/s, which would otherwise bend the fitted M.
struct MagVectorResidual {
  Vec3 raw_uT;
  Mat3 body_from_earth;  ///< R(q)ᵀ of the reference attitude at the sample
  Vec3 rate_rad_s;       ///< body rate at the sample (gyro), for the delay term
  double field_norm_uT = 1.0;
  double inv_sigma = 1.0;
  template <typename T>
  bool operator()(const T* sym6, const T* offset3, const T* rotation3, const T* field2, const T* delay1,
                  T* residual) const {
    const Vector3T<T> field_now = body_from_earth.cast<T>() * (T(field_norm_uT) * field_direction(field2));
    const Vector3T<T> field_body = field_now + delay1[0] * rate_rad_s.cast<T>().cross(field_now);
    const Vector3T<T> predicted = apply_distortion<T>(matrix_from_symmetric(sym6), vector_from(offset3),
                                                      rotate_angle_axis(rotation3, field_body));
    for (int i = 0; i < 3; ++i) residual[i] = (T(raw_uT[i]) - predicted[i]) * T(inv_sigma);
    return true;
  }
};

/// Weak prior on the soft-iron shape: (S_ii − s̄)/(σ s̄) and S_ij/(σ s̄), i < j, with
/// s̄ = trace(S)/3 (scale-free, 6 residuals), and on its scale (s̄ − 1)/σ_scale (1 residual;
/// the sensor's sensitivity in its own unit; inv_sigma_scale 0 switches it off).
struct SoftIronPriorResidual {
  double inv_sigma = 1.0;
  double inv_sigma_scale = 0.0;
  template <typename T>
  bool operator()(const T* sym6, T* residual) const {
    const T mean_scale = (sym6[0] + sym6[3] + sym6[5]) / T(3.0);
    const T k = T(inv_sigma) / mean_scale;
    residual[0] = (sym6[0] - mean_scale) * k;
    residual[1] = (sym6[3] - mean_scale) * k;
    residual[2] = (sym6[5] - mean_scale) * k;
    residual[3] = sym6[1] * k;
    residual[4] = sym6[2] * k;
    residual[5] = sym6[4] * k;
    residual[6] = (mean_scale - T(1.0)) * T(inv_sigma_scale);
    return true;
  }
};

/// Planar sweeps: the column of S along the unswept normal n is not observable (it trades
/// with the hard iron along n); this prior ties it to isotropy, (S n − s̄ n)/(σ s̄) (3 residuals).
struct PlanarNormalPriorResidual {
  Vec3 normal;
  double inv_sigma = 1.0;
  template <typename T>
  bool operator()(const T* sym6, T* residual) const {
    const T mean_scale = (sym6[0] + sym6[3] + sym6[5]) / T(3.0);
    const Vector3T<T> n = normal.cast<T>();
    const Vector3T<T> d = matrix_from_symmetric(sym6) * n - mean_scale * n;
    for (int i = 0; i < 3; ++i) residual[i] = d[i] * T(inv_sigma) / mean_scale;
    return true;
  }
};

// ---- Spinning flight: accelerometer against the rigid-body model ------------------------------

/// ω × (ω × r) + ω̇ × r: acceleration of a body-fixed point at r relative to the CoM
/// (paper eq. 10 without the Coriolis term of a sensor fixed to the body).
template <typename T>
Vector3T<T> lever_arm_acceleration(const Vec3& rate, const Vec3& angular_acceleration, const Vector3T<T>& r) {
  const Vector3T<T> w = rate.cast<T>();
  return w.cross(w.cross(r)) + angular_acceleration.cast<T>().cross(r);
}

/// Eq. 13 with the thrust-axis model: f_xy − ω_z² [ω₁, ω₂] − b_xy, divided by σ (m/s²).
struct CentrifugalResidual {
  Vec3 specific_force_m_s2;  ///< smoothed accelerometer
  double yaw_rate_rad_s = 0.0;
  double inv_sigma = 1.0;
  template <typename T>
  bool operator()(const T* omega2, const T* bias2, T* residual) const {
    const Vector3T<T> bias(bias2[0], bias2[1], T(0.0));
    const Vector3T<T> centre = apply_calibration<T>(Matrix3T<T>::Identity(), bias, specific_force_m_s2.cast<T>());
    const T rate2 = T(yaw_rate_rad_s * yaw_rate_rad_s);
    residual[0] = (centre[0] - rate2 * omega2[0]) * T(inv_sigma);
    residual[1] = (centre[1] - rate2 * omega2[1]) * T(inv_sigma);
    return true;
  }
};

/// Thrust-axis model with the complete rigid-body term: the x/y components of
/// f − b − ω×(ω×r) − ω̇×r vanish (the CoM specific force is along body z), divided by σ.
struct LeverArmResidual {
  Vec3 specific_force_m_s2;
  Vec3 rate_rad_s;
  Vec3 angular_acceleration_rad_s2;
  double inv_sigma = 1.0;
  template <typename T>
  bool operator()(const T* lever3, const T* bias2, T* residual) const {
    const Vector3T<T> bias(bias2[0], bias2[1], T(0.0));
    const Vector3T<T> centre = apply_calibration<T>(Matrix3T<T>::Identity(), bias, specific_force_m_s2.cast<T>()) -
                               lever_arm_acceleration<T>(rate_rad_s, angular_acceleration_rad_s2, vector_from(lever3));
    residual[0] = centre[0] * T(inv_sigma);
    residual[1] = centre[1] * T(inv_sigma);
    return true;
  }
};

/// Reference attitude: over a window the mean earth-frame acceleration of the CoM is
/// Δv/T ≈ 0, i.e. (1/T) Σ Δt_i R_i (f_i − b − ω_i×(ω_i×r) − ω̇_i×r) − (0, 0, g) ≈ 0.
struct MeanAccelerationResidual {
  struct Sample {
    Mat3 earth_from_body;  ///< R(q_i)
    Vec3 specific_force_m_s2;
    Vec3 rate_rad_s;
    Vec3 angular_acceleration_rad_s2;
    double dt_s = 0.0;
  };
  std::vector<Sample> samples;
  double gravity_m_s2 = kStandardGravity;
  double inv_sigma = 1.0;
  template <typename T>
  bool operator()(const T* lever3, const T* bias2, const T* bias1, T* residual) const {
    const Vector3T<T> bias(bias2[0], bias2[1], bias1[0]);
    const Vector3T<T> r = vector_from(lever3);
    Vector3T<T> sum = Vector3T<T>::Zero();
    double duration = 0.0;
    for (const auto& s : samples) {
      const Vector3T<T> centre = apply_calibration<T>(Matrix3T<T>::Identity(), bias, s.specific_force_m_s2.cast<T>()) -
                                 lever_arm_acceleration<T>(s.rate_rad_s, s.angular_acceleration_rad_s2, r);
      sum += (s.earth_from_body.cast<T>() * centre) * T(s.dt_s);
      duration += s.dt_s;
    }
    const Vector3T<T> mean = sum / T(duration);
    residual[0] = mean[0] * T(inv_sigma);
    residual[1] = mean[1] * T(inv_sigma);
    residual[2] = (mean[2] - T(gravity_m_s2)) * T(inv_sigma);
    return true;
  }
};

}  // namespace afckf::identification
