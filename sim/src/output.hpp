#pragma once
// Internal to afckf_sim: the parts of a SimulationOutput that the flight loop
// (simulate.cpp) and the kinematic scenarios (calibration_sweep.cpp, handheld.cpp) share, so both
// write the same sensor description and the same truth-constant keys in the same order.

#include <algorithm>
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "afckf/sim/simulator.hpp"

namespace afckf::sim::detail {

using TruthConstants = std::vector<std::pair<std::string, double>>;

/// prefix_ij suffix for the nine entries, row-major.
void add_matrix(TruthConstants& out, const std::string& prefix, const Mat3& m, const std::string& suffix = "");
/// prefix_{x,y,z} suffix.
void add_vector(TruthConstants& out, const std::string& prefix, const Vec3& v, const std::string& suffix);

/// An empty output named after the scenario and seed, with room for `sample_count` samples.
SimulationOutput start_output(const SimulationConfig& config, std::uint64_t seed, std::size_t sample_count);
/// The trial's sensor description (rates, noise sigmas, range, gravity, earth field).
void describe_sensors(const SimulationConfig& config, const SensorTruth& truth, SensorDescription& d);
/// The eval mask of plan.eval_from_s (none when it is 0).
void apply_eval_from(const FlightPlan& plan, Trial& trial);

/// Truth keys lever_arm_* .. mag_matrix_ij (calibration constants of the drawn sensor).
void append_sensor_constants(const SensorSuite& sensors, const SimulationConfig& config, TruthConstants& c);
/// Truth keys earth_field_{e,n,u}_uT, field_norm_uT and the per-sample noise sigmas.
void append_field_and_noise(const SensorTruth& truth, TruthConstants& c);

/// The motion statistics every kinematic scenario reports, one sample at a time.
struct KinematicStats {
  double rate_z_sum = 0.0;  ///< Σ body z rate, rad/s
  double rate_max = 0.0;    ///< largest |ω|, rad/s
  double tilt_sum = 0.0;    ///< Σ angle of body z from the vertical, rad
  double tilt_max = 0.0;    ///< its largest value, rad
  void add(const Quat& attitude, const Vec3& rate_rad_s);
};

/// The truth keys a kinematic scenario shares with the flights, so that FILE.truth.ini is a
/// calibration file for the same sensor, in the flights' order: seed, duration_s,
/// rotor_failure (0), the sensor constants, a zero motor field, the field and noise, then the
/// statistics mean_yaw_rate_rad_s, mean_tilt_deg, max_tilt_deg over `sample_count` samples and
/// max_position_error_m (0: the IMU follows its path exactly).
void append_kinematic_truth(const SensorSuite& sensors, const SimulationConfig& config, const SensorTruth& truth,
                            std::uint64_t seed, std::size_t sample_count, double imu_dt, const KinematicStats& stats,
                            TruthConstants& c);

/// Quintic rest-to-rest profile s(τ) = 10τ³ − 15τ⁴ + 6τ⁵ and its derivatives in τ
/// (τ clamped to [0, 1]).
inline void quintic(double tau, double* s, double* ds, double* dds) {
  tau = std::clamp(tau, 0.0, 1.0);
  const double t2 = tau * tau, t3 = t2 * tau;
  *s = t3 * (10.0 - 15.0 * tau + 6.0 * t2);
  *ds = 30.0 * t2 * (1.0 - 2.0 * tau + t2);
  *dds = 60.0 * tau * (1.0 - 3.0 * tau + 2.0 * t2);
}

/// The calibration-sweep scenario (calibration_sweep.cpp).
SimulationOutput simulate_calibration_sweep(const SimulationConfig& config, std::uint64_t seed);
/// The handheld scenario (handheld.cpp).
SimulationOutput simulate_handheld(const SimulationConfig& config, std::uint64_t seed);

}  // namespace afckf::sim::detail
