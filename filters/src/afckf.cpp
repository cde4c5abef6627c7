#include "afckf/filters/afckf.hpp"

#include <algorithm>
#include <cmath>
#include <iterator>

namespace afckf {

namespace parts = afckf_parts;

std::string AfckfParams::validate() const {
  auto positive = [](double v) { return std::isfinite(v) && v > 0.0; };
  if (!std::isfinite(beta) || beta < 1.0) return "beta must be >= 1 (eq. 24: beta > 1)";
  if (!std::isfinite(mu_min) || mu_min < 0.0) return "mu_min must be finite and >= 0";
  if (!positive(alpha_acc)) return "alpha_acc must be > 0";
  if (!std::isfinite(gate_hold_s) || gate_hold_s < 0.0) return "gate_hold_s must be finite and >= 0";
  if (!positive(acc_sigma_m_s2)) return "acc_sigma_m_s2 must be > 0";
  if (!positive(gyro_sigma_rad_s)) return "gyro_sigma_rad_s must be > 0";
  if (!positive(p0)) return "p0 must be > 0 (P0 must be positive definite)";
  if (!std::isfinite(omega_d) || omega_d < 0.0) return "omega_d must be finite and >= 0";
  if (!std::isfinite(omega_1_m)) return "omega_1_m must be finite";
  if (!std::isfinite(omega_2_m)) return "omega_2_m must be finite";
  if (!std::isfinite(declination_rad)) return "declination_rad must be finite";
  if (!positive(mag_sigma_uT)) return "mag_sigma_uT must be > 0";
  if (!positive(alpha_mag)) return "alpha_mag must be > 0";
  if (!positive(vartheta_mag)) return "vartheta_mag must be > 0";
  if (!positive(vartheta_rate)) return "vartheta_rate must be > 0";
  if (!positive(gyro_saturation_rad_s)) return "gyro_saturation_rad_s must be > 0";
  for (auto [name, k] : {std::pair{"kappa_1", kappa_1}, std::pair{"kappa_2", kappa_2},
                         std::pair{"kappa_3", kappa_3}, std::pair{"kappa_4", kappa_4}})
    if (!std::isfinite(k) || k < 0.0 || k > 1.0) return std::string(name) + " must be in [0, 1]";
  if (!std::isfinite(window_scale_s) || window_scale_s < 0.0)
    return "window_scale_s must be finite and >= 0";
  return {};
}

Afckf::Afckf(const AfckfParams& params, const SensorDescription& sensor)
    : params_(params),
      nominal_dt_(nominal_step_seconds(sensor)),
      gravity_m_s2_(sensor.gravity_m_s2 > 0.0 && std::isfinite(sensor.gravity_m_s2)
                        ? sensor.gravity_m_s2
                        : kStandardGravity),
      acc_sigma_g_(params.acc_sigma_m_s2 / gravity_m_s2_),
      gate_width_(parts::accelerometer_gate_width(params.alpha_acc, params.acc_sigma_m_s2,
                                                  gravity_m_s2_)),
      rho_(parts::bias_integral_gain(params.omega_d)),
      // Eq. 49: λ_m = α_m ‖Σ_m [1 1 1]ᵀ‖ = α_m √3 σ_m (same σ on every axis).
      field_error_limit_(params.alpha_mag * std::sqrt(3.0) * params.mag_sigma_uT),
      inv_field_error_limit_(1.0 / field_error_limit_),
      inv_gyro_saturation_(1.0 / params.gyro_saturation_rad_s),
      sensor_field_norm_(sensor.field_norm > 0.0 && std::isfinite(sensor.field_norm)
                             ? sensor.field_norm
                             : 0.0),
      use_magnetometer_(sensor.has_mag),
      window_(params.window_scale_s / nominal_dt_),
      field_membership_(params.vartheta_mag),
      rate_membership_(params.vartheta_rate),
      rule_gains_{params.kappa_1, params.kappa_2, params.kappa_3, params.kappa_4} {
  reset(Quat::Identity());
}

void Afckf::reset(const Quat& q0) {
  state_ = AfckfState{};
  const Quat q = safe_normalized(q0, Quat::Identity());
  state_.q = to_wxyz(q);
  state_.covariance = params_.p0 * Mat4::Identity();  // AEKF: P₀ "large"
  state_.field_norm = sensor_field_norm_;
  state_.attitude = q;
}

void Afckf::update(const MargSample& sample) {
  const double dt = step_seconds(sample.t, state_.t_prev, nominal_dt_);
  state_.t_prev = sample.t;
  AfckfStepSignals& last = state_.last;
  last = AfckfStepSignals{};

  const Vec4 q_prev = state_.q;  // q_{t−1}
  last.q_previous = q_prev;
  // An unusable (non-finite) gyro sample is skipped: zero rate, the attitude is held.
  const bool gyro_usable = sample.gyr.allFinite();
  const Vec3 gyro = gyro_usable ? sample.gyr : Vec3::Zero();
  Vec3 rate = gyro_usable ? Vec3(gyro - state_.gyro_bias_rad_s) : Vec3::Zero();

  // ---- A. accelerometer correction (eq. 13–15), with the bias-corrected z rate ----
  Vec3 a_cor = Vec3::Zero();
  bool use_acc = false;
  if (usable_vector(sample.acc)) {
    a_cor = parts::corrected_accelerometer(sample.acc, rate.z(), params_.omega_1_m,
                                           params_.omega_2_m, gravity_m_s2_);
    // Gate of eq. 35–36 (width: eq. 38 as read in DESIGN §5). A rejected sample gets
    // R = ∞: no EKF update and, below, no bias integration.
    use_acc = a_cor.allFinite() && parts::accelerometer_gate_open(a_cor, gate_width_);
    last.acc_corrected = a_cor;  // ξ and the tilt error are derived from it when read
  }
  last.norm_test_passed = use_acc;
  // Hold time (gate_hold_s): the gate opens once the norm test has held that long.
  state_.gate_open_s = use_acc ? state_.gate_open_s + dt : 0.0;
  use_acc = use_acc && state_.gate_open_s >= params_.gate_hold_s;

  // ---- D. bias drift (eq. 39–42) ----
  // ω_e,t uses q_{t−1} and this sample's â_cor; b_t includes it (eq. 40), then
  // ω_cor,t = ω_gyro,t − b_t (eq. 39). Integration is frozen while the gate is closed:
  // an externally accelerated â_cor would integrate its error into the bias. ω_e is
  // clipped at λ_a against windup after large attitude errors (clip_gravity_error).
  if (use_acc) {
    const Vec3 omega_e = parts::clip_gravity_error(parts::gravity_error(a_cor, q_prev), gate_width_);
    state_.gyro_bias_rad_s =
        parts::bias_integral_step(state_.gyro_bias_rad_s, omega_e, rho_, dt);
    if (gyro_usable) rate = gyro - state_.gyro_bias_rad_s;
  }

  // ---- C. AEKF prediction (eq. 25–31, Φ = Λ = I) ----
  parts::ekf_predict(state_.q, state_.covariance, rate, dt, params_.gyro_sigma_rad_s);

  // ---- B. gradient step (eq. 19–24) and C. AEKF update (eq. 32–35) ----
  // μ_t = 0 (the first sample after reset, where Δt = 0, or exact rest with mu_min = 0)
  // makes q_∇ = q_{t−1} with R_t = 0: the "measurement" is the previous estimate itself.
  // The paper's K = I would then return q_{t−1} (= q_ω at rest) and collapse P to 0; we
  // skip the update instead, which gives the same attitude and keeps P meaningful.
  const double mu = parts::gradient_step_size(rate, dt, params_.beta, params_.mu_min);
  last.step_size = mu;
  if (use_acc && mu > 0.0) {
    const parts::GradientStep step = parts::gradient_descent_step(q_prev, a_cor, mu);
    if (step.valid) {
      const Mat4 r = parts::measurement_noise(step.jacobian, mu, step.gradient_norm,
                                              acc_sigma_g_);
      // H = I: q_∇ keeps q_{t−1}'s yaw; turn it onto q_ω's (see align_measurement_yaw).
      const Vec4 measured = parts::align_measurement_yaw(step.quaternion, state_.q);
      if (r.allFinite())
        last.accelerometer_used =
            parts::ekf_update(state_.q, state_.covariance, measured, r);
    }
  }

  // ---- E. yaw channel (eq. 43–53) ----
  // Written relative to C: the state is δ = ψ − ψ_C, the yaw of E minus the Z-Y-X yaw of
  // C's quaternion q_C, and the output is R_z(δ) ⊗ q_C = quat_from_euler(φ_C, θ_C, ψ).
  //
  // Eq. 43, ψ_ω,t = ψ_{t−1} + ψ̇_t Δt with ψ̇ = (ω_y sin φ + ω_z cos φ)/cos θ, is integrated
  // exactly by taking ψ_ω,t = ψ_C,t + δ_{t−1}: q_C is the gyro integration of eq. 31, and its
  // update is a swing with no twist about the vertical (the measurement's yaw is aligned to
  // the prediction), so the heading of q_C moves with the gyro only. (A tilt correction
  // still shifts the Z-Y-X yaw of q_C by a second-order amount — 0.6° for an 11° correction
  // in a test — exactly as it would shift ψ through φ, θ in eq. 43.) The first-order sum
  // of eq. 43 agrees to O(Δt²) away from θ = ±90°, where ψ̇ is singular and the sum would
  // jump (BROAD trials pass through it).
  // What is propagated is the blended yaw of eq. 46 (δ_{t−1}), NOT the moving average of
  // eq. 52: fed back, the average's lag would be re-integrated every step and slow the
  // gyro yaw down (by a factor ≈ (i + 1)/2 for a window of i samples). The moving average
  // only smooths the output.
  const Vec4& q_c = state_.q;
  if (use_magnetometer_ && sample.mag_fresh && usable_vector(sample.mag)) {
    const double mag_norm = sample.mag.norm();
    // ‖b_e‖ (eq. 50): the sensor description's field norm, else the first fresh sample's.
    if (!(state_.field_norm > 0.0) && std::isfinite(mag_norm)) state_.field_norm = mag_norm;
    double mag_offset = 0.0;  // ψ_m − ψ_C (eq. 44–45 via magnetometer_heading_offset)
    if (std::isfinite(mag_norm) &&
        parts::magnetometer_heading_offset(sample.mag, q_c, params_.declination_rad, &mag_offset)) {
      // Eq. 50 (DESIGN §5): ρ_|m| = |‖m_t‖ − ‖b_e‖| clipped at λ_m; eq. 47 membership.
      const double field_error = std::abs(mag_norm - state_.field_norm);
      const double y_field = field_membership_(field_error * inv_field_error_limit_);
      // Eq. 48: |ω_ψ| is the gyro's z reading (what saturates), clipped at saturation.
      const double y_rate = rate_membership_(std::abs(gyro.z()) * inv_gyro_saturation_);
      const double kappa = parts::fuzzy_gain(y_field, y_rate, rule_gains_);  // eq. 51
      last.magnetometer_used = true;
      last.field_error = field_error;
      last.field_membership = y_field;
      last.rate_membership = y_rate;
      last.yaw_innovation_rad = parts::wrap_angle(mag_offset - state_.yaw_offset_rad);
      // Eq. 46 on the circle, ψ = ψ_ω + κ wrap(ψ_m − ψ_ω), minus ψ_C on both sides.
      state_.yaw_offset_rad = parts::blend_yaw(state_.yaw_offset_rad, mag_offset, kappa);
      state_.yaw_offset_dir = parts::Vec2(std::cos(state_.yaw_offset_rad),
                                          std::sin(state_.yaw_offset_rad));
      last.yaw_gain = kappa;
    }
  }

  // Eq. 52–53: adaptive-window circular moving average, over i = t e^{−|ψ̇|} samples (ψ̇
  // the Euler yaw rate of eq. 43 from the bias-corrected gyro and C's roll and pitch).
  // Eq. 52 averages ψ_i = ψ_C,i + δ_i; we average δ_i and add the current ψ_C,t. The noise
  // the average is meant to remove is in δ (the magnetometer blend; ψ_C is the smooth gyro
  // integration), so this smooths the same noise without the lag that averaging ψ adds
  // and that eq. 53's shrinking window exists to limit (kept as printed). It also stays
  // valid through θ = ±90°, where the Z-Y-X yaw ψ_C itself jumps and an average of yaws
  // from both sides would be meaningless (it produced 136° single-sample glitches).
  state_.yaw_window.push_direction(state_.yaw_offset_dir);
  const double yaw_rate = parts::euler_yaw_rate_from_gravity(rate, parts::gravity_direction_body(q_c));
  const int window = window_(yaw_rate);
  last.yaw_rate_rad_s = yaw_rate;
  last.window = window;
  const parts::Vec2 mean_offset_dir = state_.yaw_window.mean_direction(window);

  // Output: roll/pitch from C with the yaw of E, quat_from_euler(φ_C, θ_C, ψ_C + δ̄) =
  // R_z(δ̄) ⊗ q_C, kept in the previous output's hemisphere so it is continuous.
  Vec4 out = parts::turn_about_vertical(q_c, mean_offset_dir);
  if (out.dot(to_wxyz(state_.attitude)) < 0.0) out = -out;
  state_.attitude = from_wxyz(out);
}

namespace {

constexpr DiagnosticSignal kAfckfSignals[] = {
    {"norm_test_passed", "1", "1 when |xi| <= lambda_a (eq. 35-36) at this sample"},
    {"accelerometer_used", "1", "1 when the EKF update (eq. 32-35) was made at this sample"},
    {"norm_error", "g", "xi = |a_cor| - 1 (eq. 36)"},
    {"tilt_error_rad", "rad", "angle between a_cor and the up direction of q_{t-1}"},
    {"step_size", "1", "mu_t of eq. 24 (with the mu_min floor)"},
    {"gyro_bias_x_rad_s", "rad/s", "b_omega of eq. 40, body x"},
    {"gyro_bias_y_rad_s", "rad/s", "b_omega of eq. 40, body y"},
    {"gyro_bias_z_rad_s", "rad/s", "b_omega of eq. 40, body z"},
    {"covariance_trace", "1", "trace of the AEKF covariance P"},
    {"magnetometer_used", "1", "1 when a fresh magnetometer sample entered eq. 46"},
    {"field_error", "mag unit", "| |m_t| - |b_e| | of eq. 50 before the clip at lambda_m"},
    {"field_membership", "1", "y(rho_m) of eq. 47"},
    {"rate_membership", "1", "y(omega_psi) of eq. 48"},
    {"kappa", "1", "fuzzy yaw gain of eq. 51 (0 without a magnetometer update)"},
    {"yaw_innovation_rad", "rad", "wrap(psi_m - psi_omega) entering eq. 46"},
    {"delta_rad", "rad", "delta = psi - psi_C: yaw of E minus the yaw of C's quaternion"},
    {"yaw_rate_rad_s", "rad/s", "Euler yaw rate psi_dot of eq. 43 and 53"},
    {"window", "samples", "moving-average window i of eq. 53"},
};

}  // namespace

std::span<const DiagnosticSignal> Afckf::diagnostic_signals() const { return kAfckfSignals; }

void Afckf::read_diagnostics(std::span<double> out) const {
  const AfckfStepSignals& s = state_.last;
  const bool have_acc = s.acc_corrected.allFinite() && s.acc_corrected.squaredNorm() > 0.0;
  const double values[] = {
      s.norm_test_passed ? 1.0 : 0.0, s.accelerometer_used ? 1.0 : 0.0,
      have_acc ? s.acc_corrected.norm() - 1.0 : 0.0,
      have_acc ? parts::tilt_angle(s.acc_corrected, parts::gravity_direction_body(s.q_previous)) : 0.0,
      s.step_size, state_.gyro_bias_rad_s.x(), state_.gyro_bias_rad_s.y(),
      state_.gyro_bias_rad_s.z(), state_.covariance.trace(), s.magnetometer_used ? 1.0 : 0.0,
      s.field_error, s.field_membership, s.rate_membership, s.yaw_gain, s.yaw_innovation_rad,
      state_.yaw_offset_rad, s.yaw_rate_rad_s, static_cast<double>(s.window)};
  static_assert(std::size(values) == std::size(kAfckfSignals));
  std::copy_n(values, std::min(out.size(), std::size(values)), out.begin());
}

FilterInfo afckf_info() {
  using P = AfckfParams;
  using S = ParamScale;
  auto spec = [](const char* name, double lower, double upper, S scale, const char* unit,
                 const char* meaning, bool tunable = true) {
    return ParamSpec{name, 0.0, lower, upper, scale, unit, meaning, false, tunable};
  };
  return make_filter_info<P, Afckf>(
      "afckf",
      "Adaptive Fuzzy Complementary Kalman Filter: gradient-step EKF roll/pitch, fuzzy "
      "complementary yaw",
      "Solanki & de Visser, AIAA SciTech 2022, doi:10.2514/6.2022-0857", true,
      {
          {&P::beta, spec("beta", 1.0, 20.0, S::kLog, "1",
                          "eq. 24 gradient step scale: mu = beta |q_dot| dt")},
          {&P::mu_min, spec("mu_min", 0.0, 2.0, S::kLinear, "1/s",
                            "floor on mu/dt so the accelerometer corrects at rest (0: paper)")},
          {&P::alpha_acc, spec("alpha_acc", 0.5, 50.0, S::kLog, "1",
                               "eq. 38 accelerometer gate width in sigmas")},
          {&P::gate_hold_s, spec("gate_hold_s", 0.0, 2.0, S::kLinear, "s",
                                 "time the eq. 35-36 norm test must hold before the gate opens (0: paper)")},
          {&P::acc_sigma_m_s2, spec("acc_sigma_m_s2", 1e-3, 2.0, S::kLog, "m/s^2",
                                    "accelerometer noise sigma per axis (eq. 12, 33, 38)")},
          {&P::gyro_sigma_rad_s, spec("gyro_sigma_rad_s", 1e-5, 0.5, S::kLog, "rad/s",
                                      "gyro noise sigma per axis (eq. 27, 31)")},
          {&P::p0, spec("p0", 1e-8, 10.0, S::kLog, "1",
                        "initial EKF covariance P0 = p0 I (AEKF: large)")},
          {&P::omega_d, spec("omega_d", 1e-5, 1.0, S::kLog, "rad/s^2",
                             "eq. 41-42 bias drift rate; integral gain rho = sqrt(3/4) omega_d")},
          {&P::omega_1_m, spec("omega_1_m", -0.1, 0.1, S::kLinear, "m",
                               "eq. 13 centrifugal constant x (= -lever arm x)", false)},
          {&P::omega_2_m, spec("omega_2_m", -0.1, 0.1, S::kLinear, "m",
                               "eq. 13 centrifugal constant y (= -lever arm y)", false)},
          {&P::declination_rad, spec("declination_rad", -kPi, kPi, S::kLinear, "rad",
                                     "eq. 45 magnetic declination, east positive", false)},
          {&P::mag_sigma_uT, spec("mag_sigma_uT", 1e-3, 20.0, S::kLog, "uT",
                                  "magnetometer noise sigma per axis (eq. 49)")},
          {&P::alpha_mag, spec("alpha_mag", 0.5, 100.0, S::kLog, "1",
                               "eq. 49 field-norm error limit lambda_m in sigmas")},
          {&P::vartheta_mag, spec("vartheta_mag", 1e-3, 1e3, S::kLog, "1",
                                  "eq. 47 field-error membership curvature")},
          {&P::vartheta_rate, spec("vartheta_rate", 1e-3, 1e3, S::kLog, "1",
                                   "eq. 48 yaw-rate membership curvature")},
          {&P::gyro_saturation_rad_s, spec("gyro_saturation_rad_s", 1.0, 100.0, S::kLog, "rad/s",
                                           "eq. 48 gyro saturation rate", false)},
          {&P::kappa_1, spec("kappa_1", 1e-5, 1.0, S::kLog, "1",
                             "eq. 51 yaw gain: field norm off, gyro near saturation")},
          {&P::kappa_2, spec("kappa_2", 1e-5, 1.0, S::kLog, "1",
                             "eq. 51 yaw gain: field norm off, gyro rate low")},
          {&P::kappa_3, spec("kappa_3", 1e-5, 1.0, S::kLog, "1",
                             "eq. 51 yaw gain: field norm good, gyro near saturation")},
          {&P::kappa_4, spec("kappa_4", 1e-5, 1.0, S::kLog, "1",
                             "eq. 51 yaw gain: field norm good, gyro rate low")},
          {&P::window_scale_s, spec("window_scale_s", 1e-3, 1.0, S::kLog, "s",
                                    "eq. 53 moving-average window scale t (x IMU rate)")},
      });
}

}  // namespace afckf
