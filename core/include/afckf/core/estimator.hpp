#pragma once
// The estimator contract: what every registered filter implements.
//
// An estimator is built by its registry factory from a ParamSet (validated there) and the
// trial's SensorDescription. `reset(q0)` puts it at attitude q0 with all other state at its
// initial value; `update(sample)` consumes one sample and must not allocate, throw or ever
// produce a non-finite or non-unit attitude (invalid input is skipped: a sensor with NaN
// or zero-norm readings is ignored for that step; see step_seconds for time steps).

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <limits>
#include <memory>
#include <span>

#include "afckf/core/rotation.hpp"
#include "afckf/core/types.hpp"

namespace afckf {

/// One named per-sample internal signal an estimator publishes (its diagnostics): the
/// values behind its decisions, read after each update to see where and why it goes wrong.
/// SI units, like everything inside; the unit is part of the name where it is not 1.
struct DiagnosticSignal {
  const char* name;     ///< snake_case column name, e.g. "gate_open" or "gyro_bias_x_rad_s"
  const char* unit;     ///< "1", "rad", "rad/s", "uT", ...
  const char* meaning;  ///< one line
};

/// What the attitude given to reset is, and so how a filter starts from it.
enum class Start {
  /// The attitude at the first sample, known (`--init truth`, Python `q0=`): every filter
  /// holds it from the first sample on, as if it had been running there (a Kalman filter's
  /// attitude covariance starts at zero, vqf starts settled, no start-up alignment).
  kGiven,
  /// A first estimate from the sensors (`--init first`) or nothing (identity, before any
  /// reset): each filter starts as its paper starts, free to revise it quickly (a Kalman
  /// filter's initial attitude sigma, vqf's 1/N start, the AFCKF's alignment).
  kEstimated,
};

class Estimator {
 public:
  virtual ~Estimator() = default;
  /// Restarts at attitude q0 (body → ENU), started as `start` says; a fresh instance and a
  /// reset one behave alike (a fresh instance is reset(identity, Start::kEstimated)).
  virtual void reset(const Quat& q0, Start start) = 0;
  /// reset(q0, Start::kGiven): q0 is the attitude at the first sample.
  void reset(const Quat& q0) { reset(q0, Start::kGiven); }
  /// Consumes one sample. No heap allocation, no exceptions.
  virtual void update(const MargSample& sample) = 0;
  /// Current estimate, body → ENU, unit norm.
  virtual Quat attitude() const = 0;

  /// The signals this estimator publishes, in a fixed order (a static table: listing them
  /// allocates nothing). Empty for an estimator that publishes none, and then tracing
  /// costs nothing: update() computes these values anyway and keeps them in its state.
  virtual std::span<const DiagnosticSignal> diagnostic_signals() const { return {}; }
  /// Writes the value of each signal after the last update into `out`, in the order of
  /// diagnostic_signals(); `out.size()` must equal that count. Before the first update the
  /// values are those of the reset state. No allocation, no exceptions.
  virtual void read_diagnostics(std::span<double> out) const { (void)out; }
};

/// For read_diagnostics: writes `values`, one per signal of `table` (checked at compile time),
/// into `out` (as many as fit).
template <std::size_t N, class... Values>
inline void write_diagnostics(std::span<double> out, const DiagnosticSignal (&table)[N], Values... values) {
  static_assert(sizeof...(Values) == N, "one value per diagnostic signal");
  (void)table;
  const double v[N] = {static_cast<double>(values)...};
  for (std::size_t i = 0; i < N && i < out.size(); ++i) out[i] = v[i];
}

/// The longest time step a filter integrates at once. The readers refuse recordings with a
/// longer gap, so a gap a filter bridges with the nominal step can only come from a caller
/// that built a trial by hand.
inline constexpr double kLongestStepSeconds = 1.0;

/// Time step for a sample: 0 for the first sample after reset (`t_prev` NaN: the attitude
/// given to reset is the attitude at that sample, so there is nothing to integrate yet);
/// t − t_prev when that is finite and in (0, kLongestStepSeconds]; otherwise (repeated,
/// backward, missing or far-apart time stamps) the nominal step.
inline double step_seconds(double t, double t_prev, double nominal_dt) {
  if (std::isnan(t_prev)) return 0.0;
  const double dt = t - t_prev;
  return (std::isfinite(dt) && dt > 0.0 && dt <= kLongestStepSeconds) ? dt : nominal_dt;
}

/// The step a filter assumes when a sample's time stamp is unusable (step_seconds): one IMU
/// period of the sensor description, or 0.01 s when its rate is not a positive number.
inline double nominal_step_seconds(const SensorDescription& sensor) {
  return sensor.imu_rate_hz > 0.0 && std::isfinite(sensor.imu_rate_hz) ? 1.0 / sensor.imu_rate_hz : 0.01;
}

/// Normalises q; returns `fallback` if q is not finite or has (near) zero norm.
inline Quat safe_normalized(const Quat& q, const Quat& fallback) {
  const double n = q.norm();
  if (!std::isfinite(n) || n < 1e-12) return fallback;
  return Quat(q.w() / n, q.x() / n, q.y() / n, q.z() / n);
}

/// True when v is finite, its norm is above `min_norm` and its squared norm does not
/// overflow (a usable direction: (0, 0, 1e200) is not one, since normalising it through its
/// infinite squared norm gives zero).
inline bool usable_vector(const Vec3& v, double min_norm = 1e-9) {
  const double squared = v.squaredNorm();
  return v.allFinite() && std::isfinite(squared) && squared > min_norm * min_norm;
}

/// v / ‖v‖ into `unit` and ‖v‖ into `norm` when v is a usable direction: finite, norm at
/// least 1e-9 and not overflowing. Otherwise false, and `unit` is untouched.
inline bool unit_direction(const Vec3& v, Vec3& unit, double& norm) {
  if (!v.allFinite()) return false;
  const double n = v.norm();
  if (!std::isfinite(n) || n < 1e-9) return false;
  const Vec3 u = v * (1.0 / n);
  if (!u.allFinite()) return false;
  unit = u;
  norm = n;
  return true;
}
inline bool unit_direction(const Vec3& v, Vec3& unit) {
  double norm = 0.0;
  return unit_direction(v, unit, norm);
}

/// The longest magnetometer gap a filter integrates at once (magnetometer_gap_seconds): a
/// magnetometer slower than 1 Hz, or one that drops out, counts 1 s per fresh sample.
inline constexpr double kLongestMagnetometerGapSeconds = 1.0;

/// The bookkeeping every filter shares, so a filter writes only its equations: Params and
/// State kept apart (reset() restores State{} and then calls the filter's `start(q0)` with
/// q0 normalised, identity when unusable; start_kind() says what q0 is), the time step of
/// each sample (step_seconds: 0 for the first sample after reset, the nominal step for an
/// unusable stamp) passed to the filter's `step(sample, dt)`, and the magnetometer's own
/// step (magnetometer_gap_seconds). CRTP, so the calls are inlined into the one virtual
/// update. A filter's constructor ends with `reset(Quat::Identity(), Start::kEstimated)`.
template <class Derived, class Params, class State>
class FilterBase : public Estimator {
 public:
  using Estimator::reset;
  void reset(const Quat& q0, Start start) final {
    state_ = State{};
    t_prev_s_ = std::numeric_limits<double>::quiet_NaN();
    started_ = false;
    start_ = start;
    since_mag_s_ = 0.0;
    mag_seen_ = false;
    mag_gap_s_ = 0.0;
    static_cast<Derived*>(this)->start(safe_normalized(q0, Quat::Identity()));
  }
  void update(const MargSample& sample) final {
    // The first sample after reset gets 0 (the attitude given to reset is the attitude at that
    // sample); every later one a step (step_seconds, the nominal one when there is no usable
    // previous stamp). A missing stamp (NaN) moves the previous one on by the step taken, so
    // the sample after it gets its own step rather than being taken for the first after reset:
    // that lost a whole gyro step (1.8° at 15.5 rad/s and 512 Hz).
    const double dt = started_ ? (std::isnan(t_prev_s_) ? nominal_dt_s_ : step_seconds(sample.t, t_prev_s_, nominal_dt_s_))
                               : 0.0;
    started_ = true;
    t_prev_s_ = std::isfinite(sample.t) ? sample.t : t_prev_s_ + dt;
    // The magnetometer's step: the IMU steps since the last usable fresh magnetometer sample
    // (so it follows the time-step policy above), 0 for the first one after reset.
    since_mag_s_ += dt;
    if (sample.mag_fresh && usable_vector(sample.mag)) {
      mag_gap_s_ = mag_seen_ ? std::min(since_mag_s_, kLongestMagnetometerGapSeconds) : 0.0;
      mag_seen_ = true;
      since_mag_s_ = 0.0;
    }
    static_cast<Derived*>(this)->step(sample, dt);
  }
  const Params& params() const { return params_; }
  const State& state() const { return state_; }

 protected:
  FilterBase(const Params& params, const SensorDescription& sensor)
      : params_(params), nominal_dt_s_(nominal_step_seconds(sensor)) {}
  /// The step assumed for unusable time stamps (nominal_step_seconds), s.
  double nominal_dt() const { return nominal_dt_s_; }
  /// What the attitude of the last reset is (Start), for the filters that start differently.
  Start start_kind() const { return start_; }
  /// In step(), for a sample with a usable fresh magnetometer reading: the time since the
  /// previous one, s, the sum of the IMU steps between them (0 for the first one after reset),
  /// at most kLongestMagnetometerGapSeconds. The one magnetometer-step policy: a filter that
  /// integrates over the magnetometer's interval takes it from here.
  double magnetometer_gap_seconds() const { return mag_gap_s_; }

  Params params_;
  State state_;

 private:
  double nominal_dt_s_;
  double t_prev_s_ = std::numeric_limits<double>::quiet_NaN();  ///< last usable stamp, or NaN
  bool started_ = false;                                        ///< a sample since reset
  Start start_ = Start::kEstimated;                             ///< what the reset's q0 is
  double since_mag_s_ = 0.0;  ///< IMU time since the last usable fresh magnetometer sample, s
  bool mag_seen_ = false;     ///< a usable fresh magnetometer sample since reset
  double mag_gap_s_ = 0.0;    ///< magnetometer_gap_seconds() of the last such sample, s
};

}  // namespace afckf
