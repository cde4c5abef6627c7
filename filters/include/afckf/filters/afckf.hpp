#pragma once
// `afckf`: the Adaptive Fuzzy Complementary Kalman Filter of Solanki & de Visser,
// AIAA SciTech 2022 (§III). Five parts per sample:
//
//   A. accelerometer corrected for a crude centrifugal model (eq. 13–15);
//   B. one normalised gradient-descent step towards the accelerometer's tilt (eq. 16–24);
//   C. an additive EKF on the quaternion: gyro prediction (eq. 25–31), the gradient-step
//      quaternion as measurement with R from eq. 33, gated by the accelerometer norm
//      (eq. 35–38); it provides roll and pitch;
//   D. gyro bias drift by integral feedback of the gravity error (eq. 39–42);
//   E. a separate yaw channel: Euler-rate gyro yaw (eq. 43), tilt-compensated
//      magnetometer yaw (eq. 44–45), blended with a fuzzy gain (eq. 46–51) and smoothed by
//      an adaptive-window circular moving average (eq. 52–53).
//
// The output is quat_from_euler(φ_C, θ_C, ψ_E). The pieces are free functions in
// afckf_parts.hpp; the readings of the paper's garbled equations are documented there and
// in afckf.cpp next to the code, and pinned by tests/test_afckf_*.cpp.

#include <limits>
#include <span>
#include <string>

#include "afckf/core/registry.hpp"
#include "afckf/filters/afckf_parts.hpp"

namespace afckf {

/// Every constant of the paper, with unit, default and why. Defaults target a consumer
/// MEMS MARG unit (MPU-6050/AK8963 class, as on the paper's Parrot Bebop 2) sampled at
/// 100–1000 Hz with the magnetometer at up to a few hundred Hz.
struct AfckfParams {
  // ---- B: gradient step (eq. 24) ----
  /// β (1), eq. 24 step scale, β > 1 (paper). Default 1.5: the step exceeds the gyro's
  /// attitude change per sample by half, so one step per sample keeps up with motion
  /// without the overshoot of larger values (the gradient step always moves by μ).
  double beta = 1.5;
  /// Floor on μ_t/Δt (1/s), added by this project: eq. 24 gives μ = 0 at rest, so a
  /// stationary filter could never correct its tilt. 0 reproduces the paper. Default
  /// 0.2/s: the gradient quaternion may move up to 0.2 per second (≈ 0.4 rad/s of tilt,
  /// the step of a 0.27 rad/s motion at β = 1.5), so a 10° error at rest is gone in a few
  /// seconds, before the bias integral (ω_d) winds up; the noise at rest does not grow
  /// with it because R_t ∝ μ_t² (eq. 33).
  double mu_min = 0.2;

  // ---- C: EKF and accelerometer gate (eq. 31–38) ----
  /// α (1), eq. 37–38 gate width in accelerometer sigmas: updates are skipped when
  /// |‖a‖ − 1| > α √3 σ_a/|g|, a the vector B and D use (â_cor, or its low-pass with
  /// acc_lowpass_tau_s > 0: the gate then keeps out the low-pass's residual acceleration). Default 3 (the paper's α = 1, 2, …, n; 3σ keeps noise
  /// from closing the gate while rejecting accelerations above ≈ 2.6 % of g).
  double alpha_acc = 3.0;
  /// Hold time of the gate (s), added by this project: an accelerometer sample is used only
  /// once |‖â_cor‖ − 1| ≤ λ_a has held for this long without a break. Eq. 35–36 decide per
  /// sample, and with R_t of eq. 33 every accepted sample moves the tilt by up to μ_t
  /// towards the accelerometer; under sustained manoeuvres ‖a‖ crosses 1 g now and then, and
  /// those crossings are as disturbed as their neighbours. 0 reproduces the paper.
  double gate_hold_s = 0.0;
  /// σ_a (m/s²), accelerometer white noise per axis (eq. 12/34; the same on every axis); the
  /// sensor description's acc_noise_m_s2 where it gives one.
  /// Default 0.05: MPU-6050 class, 400 µg/√Hz over 50–250 Hz bandwidth ≈ 0.03–0.06 m/s².
  double acc_sigma_m_s2 = 0.05;
  /// σ_ω (rad/s), gyro white noise per axis (eq. 27; the same on every axis), for Q_t of
  /// eq. 31; the sensor description's gyro_noise_rad_s where it gives one. Default 0.002:
  /// 0.005–0.01 °/s/√Hz over 50–250 Hz ≈ 0.001 rad/s, doubled to cover scale and
  /// residual-bias errors that the process model ignores.
  double gyro_sigma_rad_s = 0.002;
  /// Initial EKF covariance P₀ = p0 (I₄ − q₀q₀ᵀ) (quaternion-component variance in the
  /// tangent space of the initial q₀, like Q_t of eq. 31: a radial variance carries no
  /// attitude and would leak into the tilt once q turns; docs/afckf.md, "Two fixes to our
  /// reading"). The paper says "large" (P₀ = ∞); default 1, as large as a unit quaternion's
  /// components can be wrong. For an estimated start (`--init first`); a given start
  /// (`--init truth`) is known: P₀ = 0.
  double p0 = 1.0;

  // ---- D: bias drift (eq. 40–42) ----
  /// ω_d (rad/s²), eq. 41–42 estimated rate of change of the gyro bias; ρ = √(3/4) ω_d is
  /// the integral gain (rad/s² per unit gravity error). Default 0.002: with the gate testing
  /// the low-pass (acc_lowpass_tau_s) the integral runs through motion too, where the
  /// low-pass's acceleration residual (≈ 0.03 rad for seconds) is indistinguishable from a
  /// tilt error caused by a bias; at 0.002 such a residual held for 10 s winds up 0.03 °/s of
  /// false bias (0.75 °/s at the previous 0.05). A bias at rest is learnt by the rest detector
  /// (rest_bias_tau_s) within seconds, so the integral only has to follow slow drift in
  /// motion. Of 0.05, 0.01 and 0.002, BROAD's motion classes held out one at a time chose
  /// 0.002 on the other seven every time (docs/afckf.md).
  double omega_d = 0.002;

  // ---- A: centrifugal model (eq. 13) ----
  /// ω₁ (m), eq. 13 x constant: a_C = ω_z² [ω₁, ω₂, 0]. For an IMU at lever arm r from the
  /// spin axis ω₁ = −r_x. Default 0 (no correction until identified by calibration).
  double omega_1_m = 0.0;
  /// ω₂ (m), eq. 13 y constant, ω₂ = −r_y. Default 0.
  double omega_2_m = 0.0;

  // ---- E: yaw channel (eq. 43–53) ----
  /// ν (rad), magnetic declination, east positive (eq. 45). Default 0 (location unknown).
  double declination_rad = 0.0;
  /// σ_m (µT, or the trial's magnetometer unit), magnetometer noise per axis (eq. 49); the
  /// sensor description's mag_noise where it gives one.
  /// Default 0.5: AK8963 class (0.15 µT/LSB, a few LSB of noise).
  double mag_sigma_uT = 0.5;
  /// α_m (1), eq. 49: λ_m = α_m √3 σ_m is the field-norm error at which the magnetometer
  /// counts as fully disturbed. Default 5 (λ_m = 4.3 µT, 9 % of a 49 µT field): the norm
  /// error must pass what the vehicle's own uncalibrated fields cause — the residual hard iron
  /// of a ground calibration and the motor-current field, which a calibration with the motors
  /// off cannot see (a few µT). Below that tolerance the membership varies with heading as
  /// such an offset turns with the body, and it weights most the headings where the offset is
  /// perpendicular to the field: where the norm changes least and the heading error is
  /// largest. In a spin that biases the heading (docs/afckf.md has the 3σ-of-noise
  /// tolerance of 2.6 µT measured against this one). Larger disturbances — magnets — still
  /// count fully.
  double alpha_mag = 5.0;
  /// ϑ_m (1), eq. 47 curvature of the field-error membership. Default 10 (convex: errors
  /// of the order of the noise barely count, errors near λ_m count fully).
  double vartheta_mag = 10.0;
  /// ϑ_ω (1), eq. 48 curvature of the yaw-rate membership. Default 10 (convex: only rates
  /// close to saturation count).
  double vartheta_rate = 10.0;
  /// ω_ψ,sat (rad/s), gyro saturation rate (eq. 48). The trial's sensor description gives it
  /// as gyro_range_rad_s (the saturation itself) where it knows one; this default stands for
  /// a sensor it does not describe: 17.45 (±1000 °/s, the Bebop 2's MPU-6050 range).
  double gyro_saturation_rad_s = 17.45;
  // The rule gains are per fresh magnetometer sample, as eq. 46 is written, of a magnetometer
  // at kappa_reference_rate_hz (below): the time constant they give is 1/(κ f_ref), so
  // κ₄ = 0.002 is 5 s. A calibrated gyro drifts < 0.1 °/s, so a heading time constant of
  // seconds costs little drift and averages the magnetometer's noise (0.5 µT on 45 µT ≈ 0.6°
  // per sample) and short disturbances.
  /// κ₁ (1), eq. 51 gain when the field norm is off and the gyro is near saturation.
  /// Default 5e-4: both sources are doubtful; the clipped gyro is surely wrong, so lean on
  /// the magnetometer more than κ₂, less than κ₃.
  double kappa_1 = 5e-4;
  /// κ₂ (1), field norm off, gyro rate low: trust the gyro. Default 1e-4 (100 s at
  /// 100 Hz): a magnetometer known to be disturbed must not steer the heading within the
  /// seconds a disturbance lasts.
  double kappa_2 = 1e-4;
  /// κ₃ (1), field norm good, gyro near saturation: trust the magnetometer. Default 0.02
  /// (0.5 s at 100 Hz): near saturation the gyro's yaw rate is clipped or scale-limited,
  /// so the heading must follow the magnetometer within a fraction of a turn (at 15.5
  /// rad/s the damaged Bebop turns 2.5 times a second).
  double kappa_3 = 0.02;
  /// κ₄ (1), field norm good, gyro rate low: normal operation. Default 0.002 (see above).
  double kappa_4 = 0.002;
  /// t (s), eq. 53 window scale: i = t e^{−|ψ̇|} samples with the paper's t (samples) =
  /// window_scale_s × IMU rate, i clamped to [1, 64]. Default 0.05 s: at rest the
  /// magnetometer-driven part of the yaw is averaged over 50 ms (5 samples at 100 Hz, 50 at
  /// 1 kHz), which smooths its noise without delaying the response to a disturbance much.
  double window_scale_s = 0.05;

  // ---- Extensions: not in the paper. Each one's "off" value (given) is the paper as
  // printed, and presets/afckf_paper.ini sets all of them so, with mu_min = 0 and
  // gate_hold_s = 0. docs/afckf.md has the failure each one answers and the ablation. ----
  /// A: τ (s) of the low-pass of â_cor in the gyro-carried frame (transported_lowpass_step),
  /// which parts B and D use and the gate of eq. 35–36 tests. Off: 0 (B, D and the gate take
  /// the raw â_cor). Default 3 s, the time constant of Laidig & Seel's VQF (Information Fusion
  /// 91, 2023) for its filter of the same vector in an almost-inertial frame, chosen by them on
  /// their own recordings: the acceleration of a motion whose velocity changes by Δv leaves
  /// about Δv/τ in the low-pass, so a hand's or a multicopter's ±1 m/s leaves ≈ 0.3 m/s²
  /// (2° of tilt) at 3 s, and 1 m/s² at the previous 1 s; longer, the gyro's scale and
  /// misalignment errors (0.3 % of 15.5 rad/s in the damaged-rotor spin) turn the carried
  /// vector further. docs/afckf.md has the choice checked one held-out motion class at a time.
  double acc_lowpass_tau_s = 3.0;
  /// C: true makes the EKF update tilt-only (ekf_update_tilt instead of ekf_update, both in
  /// afckf_parts.hpp): no weight along the rotation about the vertical, and the update is a
  /// swing. Off: false. Default true.
  bool tilt_only_update = true;
  /// D: gravity errors |ω_e| above this many λ_a are not integrated by eq. 40 (they are
  /// still clipped at λ_a below it). Off: 0 (clip only). Default 3: a bias shows as a small
  /// steady error; a larger one is an attitude error — a wrong start, or drift while the
  /// gate was closed — that the gradient step removes within seconds, and integrating it,
  /// even clipped, winds up a false bias that the low-pass of acc_lowpass_tau_s then
  /// carries for τ.
  double bias_windup_limit = 3.0;
  /// D: ρ_ψ (1/s²), integral gain of the yaw innovation into the bias along the body's up
  /// direction (heading_bias_step). Off: 0. Default 0.001: with the heading time constant
  /// T = 1/(κ₄ f_ref) = 5 s the bias then follows the magnetometer with a time constant of
  /// 1/(ρ_ψ T) ≈ 200 s, long against the seconds over which the magnetometer's own heading
  /// errors change (hard iron seen from a new heading, a disturbance passing) so that they
  /// average out, while a constant rate error — the gyro's scale error at the 15.5 rad/s of
  /// the damaged-rotor spin — is still learnt. (The critically damped 1/(4T²) = 0.01 follows
  /// those errors; docs/afckf.md has both measured.)
  double heading_bias_gain = 0.001;
  /// D: time constant (s) with which the bias follows the low-passed gyro while at rest
  /// (RestDetector). Off: 0. Default 0.5 s: the gyro is already low-passed over 0.5 s, so
  /// the bias is learnt within the first seconds of rest; its noise is then σ_ω/√(f τ).
  double rest_bias_tau_s = 0.5;
  /// D: rest threshold on the gyro (rad/s): on the deviation of its short low-pass from the
  /// reference and on the reference minus the bias. Default 0.035 (2 °/s, VQF's).
  double rest_gyro_threshold_rad_s = 0.035;
  /// D: rest threshold on the accelerometer's short low-pass minus the reference (m/s²).
  /// Default 0.5 (VQF's).
  double rest_acc_threshold_m_s2 = 0.5;
  /// D: how long the rest thresholds must hold before the bias follows the gyro (s).
  /// Default 1.5 (VQF's).
  double rest_min_s = 1.5;
  /// E: the magnetometer rate (Hz) at which κ₁..κ₄ are per-sample gains; at another rate
  /// they are converted to the same time constant (rate_normalised_gain). Off: 0 (per sample
  /// at any rate, eq. 46 as printed). Default 100 Hz, the Bebop 2's AK8963, the paper's.
  double kappa_reference_rate_hz = 100.0;
  /// Start-up (s) after reset, for a start attitude from one sample (`--init first`): P is
  /// held at P₀, the low-pass of â_cor starts as the running mean of the samples so far (gain
  /// at least 1/n), each tilt correction turns the heading by what it changes in the
  /// magnetometer's tilt-compensated heading, and no bias is integrated. Off: 0 (the filter
  /// starts from P₀ once, and its covariance collapses to the O(μ²) of R_t within a few
  /// updates, after which the tilt corrects at ≈ 0.1 °/s: a 5° start error, one vibrating
  /// hover sample's, took 30 s to go). Default 1 s: long enough that a running mean of the
  /// accelerometer averages out a vibrating hover's or a hand's tremor (a few hundred samples at
  /// 100–1000 Hz) and that the heading's mean covers the magnetometer's noise (0.6° a sample),
  /// short against the seconds of rest a recording or flight starts with. A start in motion
  /// costs nothing more than a second of gyro-only bias (none is integrated then).
  double alignment_s = 1.0;
  /// E: false runs the yaw channel on the gyro alone (eq. 44–51 never run), as on a trial
  /// without a magnetometer. Default true.
  bool use_magnetometer = true;

  /// Relations between fields (none; the schema holds the bounds).
  std::string validate() const { return {}; }
};

/// What one update computed, kept for the diagnostics (Estimator::read_diagnostics) and
/// the accessors below. Reset to these values at every step before they are computed.
struct AfckfStepSignals {
  bool norm_test_passed = false;          ///< |ξ| ≤ λ_a (eq. 35–36) this sample
  bool accelerometer_used = false;        ///< the EKF update of eq. 32–35 was made
  Vec3 acc_corrected = Vec3::Zero();      ///< â_cor of eq. 15 (units of g); 0 without acc
  Vec4 q_previous = Vec4(1, 0, 0, 0);     ///< q_{t−1}, whose up direction the step compares
  Vec3 acc_measured = Vec3::Zero();       ///< what B and D used: â_cor or its low-pass; 0 without
  bool at_rest = false;                   ///< RestDetector: at rest, the bias follows the gyro
  double step_size = 0.0;                 ///< μ_t (eq. 24); 0 when the gate was closed
  bool magnetometer_used = false;         ///< a fresh magnetometer sample entered eq. 46
  double field_error = 0.0;               ///< |‖m_t‖ − ‖b_e‖| before the clip of eq. 50, mag unit
  double field_membership = 0.0;          ///< y(ρ_|m|) of eq. 47
  double rate_membership = 0.0;           ///< y(ω_ψ) of eq. 48
  double yaw_gain = 0.0;                  ///< κ of eq. 51 (0 when no magnetometer update)
  double yaw_innovation_rad = 0.0;        ///< wrap(ψ_m − ψ_ω) entering eq. 46
  afckf_parts::YawRateFraction yaw_rate;  ///< ψ̇ of eq. 43/53, rad/s, as a fraction
  int window = 1;                         ///< i of eq. 53, samples
};

struct AfckfState {
  Vec4 q = Vec4(1, 0, 0, 0);            ///< C's quaternion [w, x, y, z] (roll/pitch source)
  Mat4 covariance = Mat4::Identity();   ///< P of the AEKF
  Vec3 gyro_bias_rad_s = Vec3::Zero();  ///< b_ω,t of eq. 40
  /// δ_t = ψ_t − ψ_C,t: the blended yaw of eq. 46 (not averaged) relative to the Z-Y-X
  /// yaw of C's quaternion. ψ_t = ψ_C,t + δ_t is what eq. 43 propagates at the next step.
  double yaw_offset_rad = 0.0;
  afckf_parts::Vec2 yaw_offset_dir = afckf_parts::Vec2(1.0, 0.0);  ///< (cos δ_t, sin δ_t)
  afckf_parts::CircularYawAverage yaw_window;                      ///< eq. 52 ring buffer of δ_i (see afckf.cpp)
  Vec3 acc_lowpass = Vec3::Zero();  ///< acc_lowpass_tau_s: the low-passed â_cor, body frame
  bool acc_lowpass_valid = false;   ///< false until the first usable accelerometer sample
  afckf_parts::RestDetector rest;   ///< rest_bias_tau_s
  double field_norm = 0.0;                                           ///< ‖b_e‖ in use (eq. 50); 0 until known
  afckf_parts::FieldNormReference field_reference;  ///< learns ‖b_e‖ when the sensor gives none
  Quat attitude = Quat::Identity();                                  ///< output, body → ENU
  afckf_parts::Vec2 output_turn = afckf_parts::Vec2(1.0, 0.0);       ///< (cos δ̄, sin δ̄) of the output
  afckf_parts::Vec2 output_half_turn = afckf_parts::Vec2(1.0, 0.0);  ///< its half angle
  double alignment_left_s = 0.0;     ///< alignment_s still to run after reset, s
  long alignment_acc_samples = 0;    ///< accelerometer samples in the low-pass since reset (aligning)
  Vec3 alignment_mag = Vec3::Zero();  ///< last fresh magnetometer sample while aligning, mag unit
  bool have_alignment_mag = false;    ///< alignment_mag holds one
  double gate_open_s = 0.0;  ///< time |‖â_cor‖ − 1| ≤ λ_a has held without a break, s
  AfckfStepSignals last;     ///< what the last update computed (the diagnostics)
};

class Afckf final : public FilterBase<Afckf, AfckfParams, AfckfState> {
 public:
  Afckf(const AfckfParams& params, const SensorDescription& sensor);
  Quat attitude() const override { return state_.attitude; }

  /// Estimated gyro bias drift b_ω (eq. 40), rad/s, body frame.
  const Vec3& gyro_bias_rad_s() const { return state_.gyro_bias_rad_s; }
  /// Current EKF covariance P (4×4, quaternion components [w, x, y, z]).
  const Mat4& covariance() const { return state_.covariance; }
  /// Roll/pitch quaternion of part C (its yaw is not the output's).
  Quat roll_pitch_quaternion() const { return from_wxyz(state_.q); }
  /// True when the last sample's accelerometer passed the gate and updated the EKF.
  bool accelerometer_accepted() const { return state_.last.accelerometer_used; }
  /// Fuzzy gain κ used at the last sample (0 when there was no magnetometer update).
  double yaw_gain() const { return state_.last.yaw_gain; }

  std::span<const DiagnosticSignal> diagnostic_signals() const override;
  void read_diagnostics(std::span<double> out) const override;
  /// Gate width λ_a (units of g) and field-error limit λ_m (magnetometer unit) in use.
  double accelerometer_gate_width() const { return gate_width_; }
  double field_error_limit() const { return field_error_limit_; }
  /// κ₁..κ₄ per sample at this trial's magnetometer rate (kappa_reference_rate_hz).
  const afckf_parts::FuzzyRuleGains& rule_gains() const { return rule_gains_; }

 private:
  friend FilterBase;
  void start(const Quat& q0);
  void step(const MargSample& sample, double dt);
  // Derived coefficients (constant after construction).
  double gravity_m_s2_;
  double inv_gravity_m_s2_;                    ///< 1 / |g|
  double acc_sigma_g_;                         ///< σ_a / |g|
  double gate_width_;                          ///< λ_a, eq. 38 as read
  afckf_parts::AccelerometerGate gate_;        ///< eq. 35–36 with λ_a
  double rho_;                                 ///< eq. 42
  double windup_limit_;                        ///< bias_windup_limit · λ_a (0: off)
  afckf_parts::LowPassGain acc_lowpass_gain_;  ///< Δt/(τ_acc + Δt)
  afckf_parts::LowPassGain rest_bias_gain_;    ///< Δt/(τ_rest + Δt)
  double field_error_limit_;                   ///< λ_m, eq. 49
  double inv_field_error_limit_;               ///< 1/λ_m
  double inv_gyro_saturation_;                 ///< 1/ω_ψ,sat
  double sensor_field_norm_;                   ///< SensorDescription::field_norm (0: learn it)
  bool use_magnetometer_;
  afckf_parts::MovingAverageWindow window_;  ///< eq. 53 with the paper's t in samples
  afckf_parts::FuzzyMembership field_membership_;
  afckf_parts::FuzzyMembership rate_membership_;
  afckf_parts::FuzzyRuleGains rule_gains_;  ///< κ₁..κ₄ per sample at this trial's magnetometer rate
  afckf_parts::RestThresholds rest_thresholds_;
};

/// The registered `afckf`: this project's defaults (every extension on as documented).
FilterInfo afckf_info();
/// The text of presets/afckf_paper.ini (compiled in): the paper as printed, every extension
/// off, as `name = value` lines over the afckf defaults.
const char* afckf_paper_preset();
/// The registered `afckf_paper`: the same filter with the defaults of afckf_paper_preset().
FilterInfo afckf_paper_info();
/// The parameters of afckf_paper_preset(): Afckf(afckf_paper_params(), sensor) is the paper's filter.
AfckfParams afckf_paper_params();

}  // namespace afckf
