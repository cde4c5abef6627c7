#pragma once
// Data types shared by every part.

#include <cstdint>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "afckf/core/rotation.hpp"

namespace afckf {

/// One synchronised MARG sample. SI units: gyr rad/s, acc m/s² (specific force: +g on the
/// up axis at rest), mag µT (the readers and the Python module convert a recording's other
/// unit when they read it: magnetometer_scale_to_uT, io.hpp).
struct MargSample {
  double t = 0.0;           ///< time, s; finite, strictly increasing (checked where read: time_stamp_problem)
  Vec3 gyr = Vec3::Zero();  ///< angular rate of the body, body frame, rad/s
  Vec3 acc = Vec3::Zero();  ///< specific force, body frame, m/s²
  Vec3 mag = Vec3::Zero();  ///< magnetic field, body frame, µT (held between fresh samples)
  bool mag_fresh = false;   ///< true when `mag` is a new magnetometer sample at this step
};

/// What is known about the sensors of a trial: used by filters (rates, range, field norm)
/// and written in the CSV header as `# key = value` lines (see README).
struct SensorDescription {
  double imu_rate_hz = 100.0;              ///< nominal IMU sampling rate, Hz
  double mag_rate_hz = 0.0;                ///< magnetometer rate, Hz; 0 when the trial has none
  /// false for 6D (IMU-only) trials. It describes the recording (the readers set it and
  /// write it back); it switches nothing: a filter uses every fresh magnetometer sample it is
  /// given, unless its use_magnetometer is false.
  bool has_mag = false;
  double gyro_noise_rad_s = 0.0;           ///< white-noise sigma per sample, rad/s (0: unknown)
  double acc_noise_m_s2 = 0.0;             ///< white-noise sigma per sample, m/s² (0: unknown)
  double mag_noise = 0.0;                  ///< white-noise sigma per sample, µT (0: unknown)
  double gyro_range_rad_s = 0.0;           ///< full-scale gyro range, rad/s (0: unknown)
  double gravity_m_s2 = kStandardGravity;  ///< local |g|, m/s²
  /// Local earth field in ENU, µT; zero when unknown. Its norm is the
  /// reference the magnetic-disturbance detectors compare against.
  Vec3 earth_field_enu = Vec3::Zero();
  /// Norm of the local field, µT; 0 when unknown. When the file does not
  /// give it and the trial has a magnetometer, the readers (finish_sensor_description in
  /// io_common.cpp) take the norm of earth_field_enu when that is given, else the median
  /// norm of the fresh samples in the first second. Applying a calibration that corrects
  /// the magnetometer or gives the field sets it again (apply_calibration).
  double field_norm = 0.0;
  /// The magnetometer's unit: always "uT" in a Trial, since every filter assumes µT (the
  /// `_uT` parameters, the AFCKF's λ_m, the MEKF's field sigma). A recording in another unit
  /// is converted where it is read (CSV header key `mag_unit`, Python's sensor dict); the
  /// CSV writer refuses any other label.
  std::string mag_unit = "uT";
};

/// A recording: samples, optional truth, optional evaluation mask, sensor description.
struct Trial {
  std::string name;    ///< e.g. file stem "02_undisturbed_slow_rotation_B"
  std::string source;  ///< path it was read from, or "sim:<scenario>"
  std::vector<MargSample> samples;
  std::vector<Quat> truth;         ///< body→ENU attitude per sample; empty when unknown
  std::vector<std::uint8_t> eval;  ///< 1 where errors count; empty means all samples
  SensorDescription sensor;
  /// Free `# key = value` header lines that are not sensor keys (scenario, seed, ...),
  /// kept in order and written back.
  std::vector<std::pair<std::string, std::string>> metadata;

  bool has_truth() const { return !truth.empty(); }
  /// Empty when the per-sample arrays agree: truth empty or one per sample, eval empty or one
  /// per sample. Else what disagrees, naming the trial (what reads truth[i] or eval[i] checks
  /// this first, so a hand-built trial cannot be read past its end).
  std::string size_problem() const {
    if (!truth.empty() && truth.size() != samples.size())
      return name + ": " + std::to_string(truth.size()) + " truth attitudes for " + std::to_string(samples.size()) +
             " samples";
    if (!eval.empty() && eval.size() != samples.size())
      return name + ": " + std::to_string(eval.size()) + " eval flags for " + std::to_string(samples.size()) +
             " samples";
    return {};
  }
  std::size_t size() const { return samples.size(); }
  bool evaluated(std::size_t i) const { return eval.empty() || eval[i] != 0; }
};

}  // namespace afckf
