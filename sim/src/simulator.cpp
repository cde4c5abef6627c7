#include "afckf/sim/simulator.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <functional>
#include <limits>
#include <sstream>
#include <stdexcept>
#include <utility>

#include "afckf/core/params.hpp"
#include "afckf/core/text.hpp"
#include "output.hpp"

namespace afckf::sim {

namespace {

// ---- Key table ------------------------------------------------------------------------------

struct KeyEntry {
  std::string name;
  std::string unit;
  std::string meaning;
  std::function<std::string(const SimulationConfig&)> get;
  std::function<void(SimulationConfig&, const std::string&)> set;
};

std::string short_number(double v) {
  char buffer[64];
  std::snprintf(buffer, sizeof buffer, "%.10g", v);
  return buffer;
}

double parse_number(const std::string& key, const std::string& text) {
  const auto v = parse_real(text);
  if (!v) throw std::invalid_argument("simulation key '" + key + "': " + number_error(text));
  return *v;
}

bool parse_bool(const std::string& key, const std::string& text) {
  if (text == "1" || text == "true" || text == "on" || text == "yes") return true;
  if (text == "0" || text == "false" || text == "off" || text == "no") return false;
  throw std::invalid_argument("simulation key '" + key + "': '" + text +
                              "' is not a switch (use on/off, true/false or 1/0)");
}

using DoubleRef = std::function<double&(SimulationConfig&)>;

// A real-valued key shown in `unit`; internal value = shown value × to_internal.
KeyEntry real_key(std::string name, std::string unit, std::string meaning, DoubleRef ref, double to_internal = 1.0) {
  KeyEntry e{std::move(name), std::move(unit), std::move(meaning), nullptr, nullptr};
  e.get = [ref, to_internal](const SimulationConfig& c) {
    return short_number(ref(const_cast<SimulationConfig&>(c)) / to_internal);
  };
  e.set = [ref, to_internal, key = e.name](SimulationConfig& c, const std::string& text) {
    ref(c) = parse_number(key, text) * to_internal;
  };
  return e;
}

KeyEntry bool_key(std::string name, std::string meaning, std::function<bool&(SimulationConfig&)> ref) {
  KeyEntry e{std::move(name), "on/off", std::move(meaning), nullptr, nullptr};
  e.get = [ref](const SimulationConfig& c) {
    return std::string(ref(const_cast<SimulationConfig&>(c)) ? "on" : "off");
  };
  e.set = [ref, key = e.name](SimulationConfig& c, const std::string& text) { ref(c) = parse_bool(key, text); };
  return e;
}

KeyEntry int_key(std::string name, std::string meaning, std::function<int&(SimulationConfig&)> ref, int lo, int hi) {
  KeyEntry e{std::move(name), "integer", std::move(meaning), nullptr, nullptr};
  e.get = [ref](const SimulationConfig& c) { return std::to_string(ref(const_cast<SimulationConfig&>(c))); };
  e.set = [ref, lo, hi, key = e.name](SimulationConfig& c, const std::string& text) {
    const double v = parse_number(key, text);
    if (v != std::floor(v) || v < lo || v > hi)
      throw std::invalid_argument("simulation key '" + key + "': '" + text + "' must be an integer in [" +
                                  std::to_string(lo) + ", " + std::to_string(hi) + "]");
    ref(c) = static_cast<int>(v);
  };
  return e;
}

// The sensor settings a scenario has on top of the preset (kept when sensor_preset is set).
void apply_scenario_sensors(SimulationConfig& c) {
  if (c.scenario == "handheld") {
    // BROAD's IMU (myon aktos-t): 286 Hz (1/3.5 ms), the magnetometer at the IMU rate, a
    // +-2000 deg/s gyro; the preset keeps its MPU-6050-class noise and error bounds.
    c.sensors.imu_rate_hz = 286.0;
    c.sensors.mag_rate_hz = 286.0;
    c.sensors.gyro.range_rad_s = 2000.0 * kRadPerDeg;
  }
}

const std::vector<KeyEntry>& key_table() {
  static const std::vector<KeyEntry> table = [] {
    std::vector<KeyEntry> k;
    auto plan = [](auto member) {
      return [member](SimulationConfig & c) -> auto& { return c.plan.*member; };
    };
    // Flight plan.
    k.push_back(real_key("duration_s", "s",
                         "flight duration (calibration-sweep: defaults to the sweep's length; shorter cuts the sweep, "
                         "longer holds the last pose)",
                         plan(&FlightPlan::duration_s)));
    k.push_back(bool_key("rotor_failure", "lose one rotor during the flight", plan(&FlightPlan::rotor_failure)));
    k.push_back(int_key("failed_rotor", "rotor lost: 1 front-left, 2 front-right, 3 rear-right, 4 rear-left",
                        plan(&FlightPlan::failed_rotor), 1, 4));
    k.push_back(real_key("failure_time_s", "s", "time the rotor is lost (0: from the start)",
                         plan(&FlightPlan::failure_time_s)));
    k.push_back(real_key("ftc_delay_s", "s", "failure-detection delay before the fault-tolerant controller takes over",
                         plan(&FlightPlan::ftc_delay_s)));
    k.push_back(real_key("settle_time_s", "s", "time after the failure at which the 'spinning phase' statistics start",
                         plan(&FlightPlan::settle_time_s)));
    k.push_back(
        real_key("hover_altitude_m", "m",
                 "start position (0, 0, h) in ENU (calibration-sweep: the IMU's fixed point; handheld: the centre of "
                 "the motion)",
                 plan(&FlightPlan::hover_altitude_m)));
    k.push_back(real_key("initial_yaw_deg", "deg",
                         "initial heading (ENU yaw, from east; calibration-sweep: heading of the first, level pose; "
                         "handheld: heading at the start, level)",
                         plan(&FlightPlan::initial_yaw_deg)));
    k.push_back(real_key("first_move_s", "s", "start of the first translation", plan(&FlightPlan::first_move_s)));
    k.push_back(real_key("move_distance_m", "m", "side of the square path flown", plan(&FlightPlan::move_distance_m)));
    k.push_back(
        real_key("move_duration_s", "s",
                 "duration of each translation (quintic profile; calibration-sweep: of each turn between poses)",
                 plan(&FlightPlan::move_duration_s)));
    k.push_back(real_key("hold_duration_s", "s",
                         "hover between translations (calibration-sweep: still time in each pose)",
                         plan(&FlightPlan::hold_duration_s)));
    k.push_back(real_key("climb_m", "m", "altitude change on alternate legs", plan(&FlightPlan::climb_m)));
    k.push_back(real_key("yaw_step_deg", "deg", "healthy flight: heading change per leg (+,+,−,−)",
                         plan(&FlightPlan::yaw_step_deg)));
    k.push_back(real_key("eval_from_s", "s", "samples before this time are marked not evaluated",
                         plan(&FlightPlan::eval_from_s)));
    k.push_back(real_key("wind_east_m_s", "m/s", "steady wind, east",
                         [](SimulationConfig& c) -> double& { return c.plan.wind_mean_enu_m_s.x(); }));
    k.push_back(real_key("wind_north_m_s", "m/s", "steady wind, north",
                         [](SimulationConfig& c) -> double& { return c.plan.wind_mean_enu_m_s.y(); }));
    k.push_back(real_key("wind_up_m_s", "m/s", "steady wind, up",
                         [](SimulationConfig& c) -> double& { return c.plan.wind_mean_enu_m_s.z(); }));
    k.push_back(real_key("gust_sigma_m_s", "m/s", "gust standard deviation per axis (0: no gusts)",
                         plan(&FlightPlan::gust_sigma_m_s)));
    k.push_back(real_key("gust_time_constant_s", "s", "gust correlation time (first-order Gauss-Markov)",
                         plan(&FlightPlan::gust_time_constant_s)));
    k.push_back(int_key(
        "sweep_orientations",
        "calibration-sweep: rest poses held (in order 6 faces, 8 corners, 12 edges of a cube down, varied headings)",
        plan(&FlightPlan::sweep_orientations), 1, kMaxSweepOrientations));
    // handheld (HandheldMotion in simulator.hpp).
    k.push_back(
        real_key("handheld_rate_rms_rad_s", "rad/s",
                 "handheld: RMS of the body rate |w| while moving (rests excluded; the realised value is in the "
                 "truth file)",
                 plan(&FlightPlan::handheld_rate_rms_rad_s)));
    k.push_back(real_key("handheld_acc_rms_m_s2", "m/s^2",
                         "handheld: RMS of the translation's acceleration while moving, the IMU's (the pivot's when "
                         "handheld_pivot_m > 0); less on an axis the position bound scales down",
                         plan(&FlightPlan::handheld_acc_rms_m_s2)));
    k.push_back(real_key("handheld_freq_min_hz", "Hz",
                         "handheld: lowest frequency of the rotation's sinusoids (log-uniform up to the highest)",
                         plan(&FlightPlan::handheld_freq_min_hz)));
    k.push_back(real_key("handheld_freq_max_hz", "Hz",
                         "handheld: highest frequency of the rotation's and translation's sinusoids",
                         plan(&FlightPlan::handheld_freq_max_hz)));
    k.push_back(real_key("handheld_translation_freq_min_hz", "Hz",
                         "handheld: lowest frequency of the translation's sinusoids",
                         plan(&FlightPlan::handheld_translation_freq_min_hz)));
    k.push_back(int_key("handheld_components", "handheld: sinusoids per Euler angle and per position axis",
                        plan(&FlightPlan::handheld_components), 1, 64));
    k.push_back(real_key("handheld_position_max_m", "m",
                         "handheld: bound of the IMU's excursion from the centre (0, 0, hover_altitude_m) per ENU axis",
                         plan(&FlightPlan::handheld_position_max_m)));
    k.push_back(real_key("handheld_rest_every_s", "s",
                         "handheld: a still period starts at t = 0 and then every this many seconds, with 1 s speed "
                         "ramps out of and into each (0: no rests)",
                         plan(&FlightPlan::handheld_rest_every_s)));
    k.push_back(
        real_key("handheld_rest_s", "s", "handheld: length of each still period", plan(&FlightPlan::handheld_rest_s)));
    k.push_back(
        real_key("handheld_pivot_m", "m",
                 "handheld: the IMU turns about a pivot (wrist, elbow) this far behind it on body x, whose path "
                 "the translation gives: a centripetal acceleration w^2 r (0: rotation about the IMU)",
                 plan(&FlightPlan::handheld_pivot_m)));
    k.push_back(real_key("magnet_moment_a_m2", "A m^2",
                         "handheld: dipole moment of the magnet of both disturbances (0.01: a ~3 mm neodymium magnet, "
                         "field 0.1 m/d^3 uT beside it: 8 uT at 5 cm; assumption)",
                         plan(&FlightPlan::magnet_moment_a_m2)));
    k.push_back(real_key("stationary_magnet_distance_m", "m",
                         "handheld: stationary magnet (moment up) at this closest approach, east of the path's "
                         "easternmost point (0: no magnet)",
                         plan(&FlightPlan::stationary_magnet_distance_m)));
    k.push_back(real_key("attached_magnet_distance_m", "m",
                         "handheld: magnet on the board at this distance from the sensor along body x, moment along "
                         "body z: a constant body-frame field (0: no magnet)",
                         plan(&FlightPlan::attached_magnet_distance_m)));
    k.push_back(int_key("substeps",
                        "RK4 steps per IMU sample (0: the fewest giving >= 4096 Hz, 8 at 512 Hz; else imu_rate_hz x "
                        "substeps >= 2 kHz)",
                        plan(&FlightPlan::substeps), 0, 64));

    // Vehicle.
    auto veh = [](auto member) { return [member](SimulationConfig& c) -> double& { return c.vehicle.*member; }; };
    k.push_back(real_key("mass_kg", "kg", "vehicle mass (Sun's Bebop 2 model)", veh(&VehicleParams::mass_kg)));
    k.push_back(real_key("inertia_xx_kg_m2", "kg m^2", "inertia about body x", veh(&VehicleParams::inertia_xx_kg_m2)));
    k.push_back(real_key("inertia_yy_kg_m2", "kg m^2", "inertia about body y", veh(&VehicleParams::inertia_yy_kg_m2)));
    k.push_back(real_key("inertia_zz_kg_m2", "kg m^2", "inertia about body z", veh(&VehicleParams::inertia_zz_kg_m2)));
    k.push_back(
        real_key("inertia_xz_kg_m2", "kg m^2", "inertia tensor element J_xz", veh(&VehicleParams::inertia_xz_kg_m2)));
    k.push_back(real_key("rotor_arm_x_m", "m", "rotor hub |x| offset", veh(&VehicleParams::rotor_arm_x_m)));
    k.push_back(real_key("rotor_arm_y_m", "m", "rotor hub |y| offset", veh(&VehicleParams::rotor_arm_y_m)));
    k.push_back(real_key("propeller_inertia_kg_m2", "kg m^2", "axial inertia of one propeller",
                         veh(&VehicleParams::propeller_inertia_kg_m2)));
    k.push_back(real_key("thrust_coefficient", "N/(rad/s)^2", "rotor thrust coefficient k_f",
                         veh(&VehicleParams::thrust_coefficient)));
    k.push_back(real_key("torque_coefficient", "N m/(rad/s)^2", "rotor drag-torque coefficient k_tau",
                         veh(&VehicleParams::torque_coefficient)));
    k.push_back(real_key("rotor_speed_min_rad_s", "rad/s", "rotor speed lower limit",
                         veh(&VehicleParams::rotor_speed_min_rad_s)));
    k.push_back(real_key("rotor_speed_max_rad_s", "rad/s", "rotor speed upper limit",
                         veh(&VehicleParams::rotor_speed_max_rad_s)));
    k.push_back(real_key("rotor_time_constant_s", "s", "first-order motor time constant",
                         veh(&VehicleParams::rotor_time_constant_s)));
    k.push_back(real_key("rotor_acceleration_max_rad_s2", "rad/s^2", "rotor speed slew-rate limit",
                         veh(&VehicleParams::rotor_acceleration_max_rad_s2)));
    k.push_back(
        real_key("body_drag_roll", "N m s^2", "body rotational drag about x", veh(&VehicleParams::body_drag_roll)));
    k.push_back(
        real_key("body_drag_pitch", "N m s^2", "body rotational drag about y", veh(&VehicleParams::body_drag_pitch)));
    k.push_back(real_key("body_drag_yaw", "N m s^2", "body rotational drag about z (sets the damaged spin rate)",
                         veh(&VehicleParams::body_drag_yaw)));
    k.push_back(real_key("translational_drag_n_s_m", "N s/m", "linear air drag on the air-relative velocity",
                         veh(&VehicleParams::translational_drag_n_s_m)));
    k.push_back(real_key("gravity_m_s2", "m/s^2", "gravitational acceleration", veh(&VehicleParams::gravity_m_s2)));

    // Controllers (the position loop is shared by both).
    auto both_position = [](double PositionLoopParams::*member, std::string name, std::string unit, std::string meaning,
                            double scale) {
      KeyEntry e = real_key(
          std::move(name), std::move(unit), std::move(meaning),
          [member](SimulationConfig& c) -> double& { return c.healthy.position.*member; }, scale);
      auto set_healthy = e.set;
      e.set = [set_healthy, member](SimulationConfig& c, const std::string& text) {
        set_healthy(c, text);
        c.fault_tolerant.position.*member = c.healthy.position.*member;
      };
      return e;
    };
    k.push_back(both_position(&PositionLoopParams::natural_frequency_rad_s, "position_frequency_rad_s", "rad/s",
                              "position loop natural frequency", 1.0));
    k.push_back(
        both_position(&PositionLoopParams::damping_ratio, "position_damping", "1", "position loop damping ratio", 1.0));
    k.push_back(both_position(&PositionLoopParams::integral_gain, "position_integral_gain", "1/s^3",
                              "position loop integral gain", 1.0));
    k.push_back(both_position(&PositionLoopParams::integral_limit_m_s2, "position_integral_limit_m_s2", "m/s^2",
                              "clamp of the position integral term", 1.0));
    k.push_back(both_position(&PositionLoopParams::max_tilt_rad, "max_tilt_deg", "deg", "largest commanded thrust tilt",
                              kRadPerDeg));
    k.push_back(both_position(&PositionLoopParams::controller_mass_kg, "controller_mass_kg", "kg",
                              "mass the controllers assume (Sun: 0.375)", 1.0));
    k.push_back(real_key("attitude_frequency_rad_s", "rad/s", "healthy: roll/pitch loop natural frequency",
                         [](SimulationConfig& c) -> double& { return c.healthy.attitude_frequency_rad_s; }));
    k.push_back(real_key("attitude_damping", "1", "healthy: roll/pitch loop damping",
                         [](SimulationConfig& c) -> double& { return c.healthy.attitude_damping; }));
    k.push_back(real_key("yaw_frequency_rad_s", "rad/s", "healthy: yaw loop natural frequency",
                         [](SimulationConfig& c) -> double& { return c.healthy.yaw_frequency_rad_s; }));
    k.push_back(real_key("yaw_damping", "1", "healthy: yaw loop damping",
                         [](SimulationConfig& c) -> double& { return c.healthy.yaw_damping; }));
    k.push_back(real_key("rho", "1",
                         "damaged: thrust of the rotor opposite the failed one / thrust of each diagonal-pair rotor",
                         [](SimulationConfig& c) -> double& { return c.fault_tolerant.rho; }));
    auto ftc = [](double FaultTolerantControllerParams::*member) {
      return [member](SimulationConfig& c) -> double& { return c.fault_tolerant.*member; };
    };
    k.push_back(real_key("axis_error_scale_deg", "deg", "damaged: LQR scale of the primary-axis error",
                         ftc(&FaultTolerantControllerParams::axis_error_scale_rad), kRadPerDeg));
    k.push_back(real_key("transverse_rate_scale_rad_s", "rad/s",
                         "damaged: LQR scale of the body rate normal to the primary axis",
                         ftc(&FaultTolerantControllerParams::transverse_rate_scale_rad_s)));
    k.push_back(real_key("pair_command_scale_rad_s", "rad/s",
                         "damaged: LQR scale of the diagonal pair's differential speed",
                         ftc(&FaultTolerantControllerParams::pair_command_scale_rad_s)));
    k.push_back(real_key("opposite_command_scale_rad_s", "rad/s",
                         "damaged: LQR scale of the opposite rotor's speed change",
                         ftc(&FaultTolerantControllerParams::opposite_command_scale_rad_s)));
    k.push_back(real_key("schedule_points", "1", "damaged: gain-schedule points over the spin-up",
                         ftc(&FaultTolerantControllerParams::schedule_points)));

    // Sensors.
    {
      KeyEntry e{"sensor_preset", "choice",
                 "calibrated | uncalibrated | ideal: sets every sensor key below (applied before them)",
                 [](const SimulationConfig& c) { return c.sensor_preset; }, nullptr};
      e.set = [](SimulationConfig& c, const std::string& text) {
        c.sensors = sensor_preset(text);
        c.sensor_preset = text;
        apply_scenario_sensors(c);  // a scenario's own rates and ranges survive the preset
      };
      k.push_back(e);
    }
    auto sens = [](auto getter) { return getter; };
    k.push_back(real_key("imu_rate_hz", "Hz", "IMU sampling rate",
                         sens([](SimulationConfig& c) -> double& { return c.sensors.imu_rate_hz; })));
    k.push_back(real_key("mag_rate_hz", "Hz", "magnetometer sampling rate",
                         sens([](SimulationConfig& c) -> double& { return c.sensors.mag_rate_hz; })));
#define AFCKF_GYRO(member) \
  [](SimulationConfig & c) -> auto& { return c.sensors.gyro.member; }
#define AFCKF_ACC(member) \
  [](SimulationConfig & c) -> auto& { return c.sensors.acc.member; }
#define AFCKF_MAG(member) \
  [](SimulationConfig & c) -> auto& { return c.sensors.mag.member; }
    k.push_back(bool_key("gyro_bias", "gyro constant bias", AFCKF_GYRO(bias_on)));
    k.push_back(real_key("gyro_bias_max_deg_s", "deg/s", "gyro bias bound per axis (calibrated 0.5; datasheet 20)",
                         AFCKF_GYRO(bias_max_rad_s), kRadPerDeg));
    k.push_back(bool_key("gyro_scale", "gyro scale-factor error", AFCKF_GYRO(scale_on)));
    k.push_back(real_key("gyro_scale_max", "1", "gyro scale-factor error bound (calibrated 0.003; datasheet 0.03)",
                         AFCKF_GYRO(scale_max)));
    for (int axis = 0; axis < 3; ++axis)
      k.push_back(real_key(std::string("gyro_scale_error_") + "xyz"[axis], "1",
                           std::string("fixed gyro scale-factor error, body ") + "xyz"[axis] +
                               ", on top of the random one (0.01: reads 1 % high)",
                           [axis](SimulationConfig& c) -> double& { return c.sensors.gyro.scale_error[axis]; }));
    k.push_back(bool_key("gyro_misalignment", "gyro cross-axis coupling", AFCKF_GYRO(misalignment_on)));
    k.push_back(real_key("gyro_misalignment_max", "1", "gyro cross-axis bound (calibrated 0.003; datasheet 0.02)",
                         AFCKF_GYRO(misalignment_max)));
    k.push_back(bool_key("gyro_g_sensitivity", "gyro linear-acceleration sensitivity", AFCKF_GYRO(g_sensitivity_on)));
    k.push_back(real_key("gyro_g_sensitivity_deg_s_per_g", "deg/s/g",
                         "g-sensitivity bound per matrix entry (datasheet 0.1)",
                         AFCKF_GYRO(g_sensitivity_rad_s_per_m_s2), kRadPerDeg / kStandardGravity));
    k.push_back(bool_key("gyro_noise", "gyro white noise", AFCKF_GYRO(noise_on)));
    k.push_back(real_key("gyro_noise_density_deg_s_sqrt_hz", "deg/s/sqrt(Hz)", "gyro noise density (datasheet 0.005)",
                         AFCKF_GYRO(noise_density_rad_s_sqrt_hz), kRadPerDeg));
    k.push_back(real_key("gyro_noise_bandwidth_hz", "Hz", "gyro noise bandwidth (256 Hz low-pass)",
                         AFCKF_GYRO(noise_bandwidth_hz)));
    k.push_back(bool_key("gyro_bias_walk", "gyro bias random walk", AFCKF_GYRO(bias_walk_on)));
    k.push_back(real_key("gyro_bias_walk_deg_s_sqrt_s", "deg/s/sqrt(s)", "gyro bias random walk (assumption)",
                         AFCKF_GYRO(bias_walk_rad_s_sqrt_s), kRadPerDeg));
    k.push_back(bool_key("gyro_saturation", "gyro clips at its full-scale range", AFCKF_GYRO(saturation_on)));
    k.push_back(real_key("gyro_range_deg_s", "deg/s", "gyro full-scale range (Bebop 2: 1000; option 2000)",
                         AFCKF_GYRO(range_rad_s), kRadPerDeg));
    k.push_back(bool_key("gyro_quantisation", "gyro ADC quantisation", AFCKF_GYRO(quantisation_on)));
    k.push_back(real_key("gyro_bits", "bits", "gyro ADC resolution (LSB = range / 2^(bits-1))", AFCKF_GYRO(bits)));
    k.push_back(bool_key("gyro_vibration", "rotor-frequency angular vibration", AFCKF_GYRO(vibration_on)));
    k.push_back(real_key("gyro_vibration_rad_s", "rad/s", "angular vibration per rotor at 1000 rad/s (assumption)",
                         AFCKF_GYRO(vibration_rad_s)));
    k.push_back(bool_key("acc_bias", "accelerometer offset", AFCKF_ACC(bias_on)));
    k.push_back(real_key("acc_bias_max_xy_mg", "mg", "accelerometer x/y offset bound (calibrated 20; datasheet 50)",
                         AFCKF_ACC(bias_max_xy_m_s2), 1e-3 * kStandardGravity));
    k.push_back(real_key("acc_bias_max_z_mg", "mg", "accelerometer z offset bound (calibrated 20; datasheet 80)",
                         AFCKF_ACC(bias_max_z_m_s2), 1e-3 * kStandardGravity));
    k.push_back(bool_key("acc_scale", "accelerometer scale-factor error", AFCKF_ACC(scale_on)));
    k.push_back(real_key("acc_scale_max", "1", "accelerometer scale bound (calibrated 0.003; datasheet 0.03)",
                         AFCKF_ACC(scale_max)));
    k.push_back(bool_key("acc_misalignment", "accelerometer cross-axis coupling", AFCKF_ACC(misalignment_on)));
    k.push_back(real_key("acc_misalignment_max", "1",
                         "accelerometer cross-axis bound (calibrated 0.003; datasheet 0.02)",
                         AFCKF_ACC(misalignment_max)));
    k.push_back(bool_key("acc_noise", "accelerometer white noise", AFCKF_ACC(noise_on)));
    k.push_back(real_key("acc_noise_density_ug_sqrt_hz", "ug/sqrt(Hz)", "accelerometer noise density (datasheet 400)",
                         AFCKF_ACC(noise_density_m_s2_sqrt_hz), 1e-6 * kStandardGravity));
    k.push_back(real_key("acc_noise_bandwidth_hz", "Hz", "accelerometer noise bandwidth (260 Hz low-pass)",
                         AFCKF_ACC(noise_bandwidth_hz)));
    k.push_back(bool_key("acc_bias_walk", "accelerometer offset random walk", AFCKF_ACC(bias_walk_on)));
    k.push_back(real_key("acc_bias_walk_ug_sqrt_s", "ug/sqrt(s)", "accelerometer offset random walk (assumption)",
                         AFCKF_ACC(bias_walk_m_s2_sqrt_s), 1e-6 * kStandardGravity));
    k.push_back(bool_key("acc_saturation", "accelerometer clips at its range", AFCKF_ACC(saturation_on)));
    k.push_back(
        real_key("acc_range_g", "g", "accelerometer full-scale range", AFCKF_ACC(range_m_s2), kStandardGravity));
    k.push_back(bool_key("acc_quantisation", "accelerometer ADC quantisation", AFCKF_ACC(quantisation_on)));
    k.push_back(real_key("acc_bits", "bits", "accelerometer ADC resolution", AFCKF_ACC(bits)));
    k.push_back(bool_key("acc_vibration", "rotor-frequency vibration", AFCKF_ACC(vibration_on)));
    k.push_back(real_key("acc_vibration_m_s2", "m/s^2", "in-plane vibration per rotor at 1000 rad/s (assumption)",
                         AFCKF_ACC(vibration_m_s2)));
    k.push_back(real_key("acc_vibration_vertical_ratio", "1", "vertical / in-plane vibration amplitude",
                         AFCKF_ACC(vibration_vertical_ratio)));
    k.push_back(bool_key("lever_arm", "IMU offset from the centre of mass (centrifugal and angular-acceleration terms)",
                         AFCKF_ACC(lever_arm_on)));
    k.push_back(real_key("lever_arm_x_m", "m", "IMU offset from the CoM, body x",
                         [](SimulationConfig& c) -> double& { return c.sensors.acc.lever_arm_m.x(); }));
    k.push_back(real_key("lever_arm_y_m", "m", "IMU offset from the CoM, body y",
                         [](SimulationConfig& c) -> double& { return c.sensors.acc.lever_arm_m.y(); }));
    k.push_back(real_key("lever_arm_z_m", "m", "IMU offset from the CoM, body z",
                         [](SimulationConfig& c) -> double& { return c.sensors.acc.lever_arm_m.z(); }));
    k.push_back(real_key("mag_field_north", "1", "earth-field direction, north component (NED, normalised internally)",
                         [](SimulationConfig& c) -> double& { return c.sensors.mag.field_direction_ned.x(); }));
    k.push_back(real_key("mag_field_east", "1", "earth-field direction, east component",
                         [](SimulationConfig& c) -> double& { return c.sensors.mag.field_direction_ned.y(); }));
    k.push_back(real_key("mag_field_down", "1", "earth-field direction, down component",
                         [](SimulationConfig& c) -> double& { return c.sensors.mag.field_direction_ned.z(); }));
    k.push_back(
        real_key("mag_field_strength_uT", "uT", "earth-field magnitude (Delft: 49)", AFCKF_MAG(field_strength_uT)));
    k.push_back(bool_key("mag_hard_iron", "magnetometer hard-iron offset", AFCKF_MAG(hard_iron_on)));
    k.push_back(real_key("mag_hard_iron_max_uT", "uT", "hard-iron bound per axis (calibrated 3; raw up to 0.8 x field)",
                         AFCKF_MAG(hard_iron_max_uT)));
    k.push_back(bool_key("mag_soft_iron", "magnetometer soft-iron distortion", AFCKF_MAG(soft_iron_on)));
    k.push_back(real_key("mag_soft_iron_max", "1", "soft-iron bound per symmetric entry", AFCKF_MAG(soft_iron_max)));
    k.push_back(bool_key("mag_mounting", "magnetometer mounting rotation", AFCKF_MAG(mounting_on)));
    k.push_back(real_key("mag_mount_roll_deg", "deg", "magnetometer mounting roll", AFCKF_MAG(mount_roll_deg)));
    k.push_back(real_key("mag_mount_pitch_deg", "deg", "magnetometer mounting pitch (raw Bebop 2: 8.5)",
                         AFCKF_MAG(mount_pitch_deg)));
    k.push_back(
        real_key("mag_mount_yaw_deg", "deg", "magnetometer mounting yaw (raw Bebop 2: 180)", AFCKF_MAG(mount_yaw_deg)));
    k.push_back(real_key("mag_mount_residual_max_deg", "deg", "random mounting residual bound per axis",
                         AFCKF_MAG(mount_residual_max_rad), kRadPerDeg));
    k.push_back(bool_key("mag_motor_field", "body-fixed field of the motor currents", AFCKF_MAG(motor_field_on)));
    k.push_back(real_key("mag_motor_field_uT_per_A", "uT/A", "motor-current field per motor per ampere (assumption)",
                         AFCKF_MAG(motor_field_uT_per_A)));
    k.push_back(real_key("mag_position_x_m", "m", "magnetometer position, body x",
                         [](SimulationConfig& c) -> double& { return c.sensors.mag.position_m.x(); }));
    k.push_back(real_key("mag_position_y_m", "m", "magnetometer position, body y",
                         [](SimulationConfig& c) -> double& { return c.sensors.mag.position_m.y(); }));
    k.push_back(real_key("mag_position_z_m", "m", "magnetometer position, body z",
                         [](SimulationConfig& c) -> double& { return c.sensors.mag.position_m.z(); }));
    k.push_back(
        real_key("motor_efficiency", "1", "motor efficiency for the current model", AFCKF_MAG(motor_efficiency)));
    k.push_back(
        real_key("battery_voltage_v", "V", "battery voltage for the current model", AFCKF_MAG(battery_voltage_v)));
    k.push_back(bool_key("mag_noise", "magnetometer white noise", AFCKF_MAG(noise_on)));
    k.push_back(
        real_key("mag_noise_uT", "uT", "magnetometer noise per sample (assumption: 2 LSB)", AFCKF_MAG(noise_uT)));
    k.push_back(bool_key("mag_quantisation", "magnetometer quantisation", AFCKF_MAG(quantisation_on)));
    k.push_back(real_key("mag_lsb_uT", "uT", "magnetometer resolution (AK8963 16 bit: 0.15)", AFCKF_MAG(lsb_uT)));
#undef AFCKF_GYRO
#undef AFCKF_ACC
#undef AFCKF_MAG
    return k;
  }();
  return table;
}

std::string valid_key_names() {
  std::vector<std::string> names;
  for (const auto& e : key_table()) names.push_back(e.name);
  return join(names, ", ");
}

std::string valid_scenario_names() {
  std::vector<std::string> names;
  for (const auto& info : list_scenarios()) names.push_back(info.name);
  return join(names, ", ");
}

SimulationConfig scenario_defaults(const std::string& scenario) {
  SimulationConfig c;
  c.scenario = scenario;
  if (scenario == "damaged-rotor") return c;  // FlightPlan defaults are this flight
  if (scenario == "healthy") {
    c.plan.rotor_failure = false;
    c.plan.first_move_s = 5.0;
    c.plan.move_distance_m = 2.0;
    c.plan.move_duration_s = 4.0;
    c.plan.hold_duration_s = 3.0;
    c.plan.climb_m = 0.5;
    c.plan.yaw_step_deg = 90.0;
    return c;
  }
  if (scenario == "calibration-sweep") {
    // Kinematic (calibration_sweep.cpp): only the sweep keys, the IMU height and the first
    // heading enter; rotors are stopped.
    c.plan.rotor_failure = false;
    c.plan.hover_altitude_m = 1.0;
    c.plan.hold_duration_s = 3.0;
    c.plan.move_duration_s = 1.5;
    c.plan.duration_s = CalibrationSweep(c.plan).duration_s();
    return c;
  }
  if (scenario == "handheld") {
    // Kinematic (handheld.cpp): the handheld keys, the centre height and the first heading
    // enter; no rotors run.
    c.plan.rotor_failure = false;
    c.plan.duration_s = 90.0;
    c.plan.hover_altitude_m = 1.0;
    apply_scenario_sensors(c);
    return c;
  }
  throw std::invalid_argument("unknown scenario '" + scenario + "'; valid: " + valid_scenario_names());
}

std::string validate_plan(const FlightPlan& p, double imu_rate_hz) {
  if (!(p.duration_s > 0.0) || p.duration_s > 3600.0) return "duration_s must be in (0, 3600]";
  if (p.rotor_failure && !(p.failure_time_s >= 0.0 && p.failure_time_s <= p.duration_s))
    return "failure_time_s must be in [0, duration_s]";
  if (!(p.ftc_delay_s >= 0.0 && p.ftc_delay_s <= 1.0)) return "ftc_delay_s must be in [0, 1]";
  if (!(p.settle_time_s >= 0.0)) return "settle_time_s must be >= 0";
  if (!std::isfinite(p.hover_altitude_m) || !std::isfinite(p.initial_yaw_deg)) return "start pose must be finite";
  if (!(p.move_duration_s > 0.0) || !(p.hold_duration_s >= 0.0) || !std::isfinite(p.first_move_s))
    return "move_duration_s must be > 0, hold_duration_s >= 0";
  if (!std::isfinite(p.move_distance_m) || !std::isfinite(p.climb_m) || !std::isfinite(p.yaw_step_deg))
    return "move_distance_m, climb_m and yaw_step_deg must be finite";
  if (!(p.gust_sigma_m_s >= 0.0) || !(p.gust_time_constant_s > 0.0))
    return "gust_sigma_m_s must be >= 0 and gust_time_constant_s > 0";
  if (p.substeps != 0 && imu_rate_hz * p.substeps < 2000.0)
    return "imu_rate_hz x substeps must be >= 2000 Hz (RK4 step rate)";
  if (p.substeps == 0 && !(imu_rate_hz >= 1.0)) return "imu_rate_hz must be >= 1 Hz";
  return "";
}

using detail::quintic;

}  // namespace

// ---- Public: scenarios and keys ------------------------------------------------------------

std::vector<ScenarioInfo> list_scenarios() {
  return {
      {"damaged-rotor",
       "60 s: hover, rotor 1 lost at 2 s, spin-up, spinning hover at ~15.5 rad/s, slow 1 m square "
       "translations from 15 s (fault-tolerant primary-axis control)"},
      {"healthy",
       "60 s: hover, then 2 m square translations with altitude and 90-degree heading changes "
       "(cascaded position/attitude control)"},
      {"calibration-sweep",
       "106.5 s, motors off: hand-held ground calibration, the IMU held at a fixed point, still for 3 s in "
       "each of 24 poses (6 faces, 8 corners, 10 edges down, varied headings) with 1.5 s quintic turns "
       "between (kinematic; keys sweep_orientations, hold_duration_s, move_duration_s, initial_yaw_deg; "
       "duration_s follows from them unless given); same sensor constants as the flights of the same seed "
       "and sensor_preset"},
      {"handheld",
       "90 s: an IMU moved by hand (BROAD-like): smooth random rotation (3 rad/s RMS) and translation (3 m/s^2 "
       "RMS, within +-0.25 m) from sums of sinusoids in 0.2-3 Hz, still for 3 s at 0, 30 and 60 s; 286 Hz IMU and "
       "magnetometer, +-2000 deg/s gyro; optional stationary or attached magnet (kinematic; keys handheld_*, "
       "magnet_moment_a_m2, stationary_magnet_distance_m, attached_magnet_distance_m); same sensor constants as "
       "the flights of the same seed and sensor_preset"},
  };
}

std::vector<KeyInfo> list_keys(const std::string& scenario) {
  const SimulationConfig c = scenario_defaults(scenario);
  std::vector<KeyInfo> keys;
  for (const auto& e : key_table()) keys.push_back({e.name, e.get(c), e.unit, e.meaning});
  return keys;
}

SimulationConfig make_config(const std::string& scenario,
                             const std::vector<std::pair<std::string, std::string>>& overrides) {
  SimulationConfig c = scenario_defaults(scenario);
  const auto& table = key_table();
  auto find = [&](const std::string& name) -> const KeyEntry& {
    for (const auto& e : table)
      if (e.name == name) return e;
    throw std::invalid_argument("unknown simulation key '" + name + "'; valid keys: " + valid_key_names());
  };
  for (const auto& [key, value] : overrides) find(key);  // reject unknown keys first
  for (const auto& [key, value] : overrides)
    if (key == "sensor_preset") find(key).set(c, value);
  for (const auto& [key, value] : overrides)
    if (key != "sensor_preset") find(key).set(c, value);
  // The sweep's length follows from its keys unless duration_s is given.
  if (scenario == "calibration-sweep" &&
      std::none_of(overrides.begin(), overrides.end(), [](const auto& kv) { return kv.first == "duration_s"; }) &&
      c.plan.move_duration_s > 0.0 && c.plan.hold_duration_s >= 0.0)
    c.plan.duration_s = CalibrationSweep(c.plan).duration_s();
  std::string problem = validate_plan(c.plan, c.sensors.imu_rate_hz);
  if (problem.empty() && scenario == "handheld") problem = HandheldMotion::validate(c.plan);
  if (problem.empty()) problem = c.vehicle.validate();
  if (problem.empty()) problem = c.sensors.validate();
  const auto& f = c.fault_tolerant;
  if (problem.empty() && !(f.rho >= 0.0 && f.rho < 1.0)) problem = "rho must be in [0, 1)";
  if (problem.empty() && !(f.axis_error_scale_rad > 0.0 && f.transverse_rate_scale_rad_s > 0.0 &&
                           f.pair_command_scale_rad_s > 0.0 && f.opposite_command_scale_rad_s > 0.0))
    problem = "the LQR scales (axis_error_scale_deg, ..._scale_rad_s) must be > 0";
  if (problem.empty() &&
      !(f.schedule_points >= 2 && f.schedule_points <= 64 && f.schedule_points == std::floor(f.schedule_points)))
    problem = "schedule_points must be an integer in [2, 64]";
  for (const PositionLoopParams* loop : {&std::as_const(c.healthy.position), &f.position})
    if (problem.empty() && !(loop->natural_frequency_rad_s > 0.0 && loop->damping_ratio > 0.0 &&
                             loop->integral_gain >= 0.0 && loop->integral_limit_m_s2 >= 0.0 &&
                             loop->max_tilt_rad > 0.0 && loop->max_tilt_rad < 1.4 && loop->controller_mass_kg > 0.0))
      problem = "position loop: frequency, damping and mass must be > 0, max_tilt_deg in (0, 80)";
  if (problem.empty() && !(c.healthy.attitude_frequency_rad_s > 0.0 && c.healthy.attitude_damping > 0.0 &&
                           c.healthy.yaw_frequency_rad_s > 0.0 && c.healthy.yaw_damping > 0.0))
    problem = "attitude/yaw frequencies and dampings must be > 0";
  if (!problem.empty()) throw std::invalid_argument("simulation '" + scenario + "': " + problem);
  return c;
}

int rk4_substeps(const FlightPlan& plan, double imu_rate_hz) {
  if (plan.substeps != 0) return plan.substeps;
  // The small tolerance keeps 4096 / 512 at 8, not 9, when the division rounds up.
  return std::max(1, static_cast<int>(std::ceil(kDefaultStepRateHz / imu_rate_hz - 1e-9)));
}

FlightReference flight_reference(const FlightPlan& plan, double t) {
  static const double kDirX[4] = {1.0, 0.0, -1.0, 0.0};
  static const double kDirY[4] = {0.0, 1.0, 0.0, -1.0};
  static const double kClimb[4] = {0.0, 1.0, 0.0, -1.0};
  static const double kYaw[4] = {1.0, 1.0, -1.0, -1.0};
  FlightReference ref;
  ref.position_m = Vec3(0.0, 0.0, plan.hover_altitude_m);
  ref.yaw_rad = plan.initial_yaw_deg * kRadPerDeg;
  const double period = plan.move_duration_s + plan.hold_duration_s;
  const double last_end = plan.duration_s - 1.0;  // every leg ends a second before landing
  for (int leg = 0; leg < 100000; ++leg) {
    const double start = plan.first_move_s + leg * period;
    if (start + plan.move_duration_s > last_end || start > t) break;
    const int k = leg % 4;
    const Vec3 delta(kDirX[k] * plan.move_distance_m, kDirY[k] * plan.move_distance_m, kClimb[k] * plan.climb_m);
    const double yaw_delta = kYaw[k] * plan.yaw_step_deg * kRadPerDeg;
    double s, ds, dds;
    quintic((t - start) / plan.move_duration_s, &s, &ds, &dds);
    const double T = plan.move_duration_s;
    ref.position_m += s * delta;
    ref.yaw_rad += s * yaw_delta;
    if (t < start + T) {
      ref.velocity_m_s = (ds / T) * delta;
      ref.acceleration_m_s2 = (dds / (T * T)) * delta;
      ref.yaw_rate_rad_s = (ds / T) * yaw_delta;
    }
  }
  ref.yaw_rad = wrap_pi(ref.yaw_rad);
  return ref;
}

double truth_value(const SimulationOutput& out, const std::string& name) {
  for (const auto& [key, value] : out.truth_constants)
    if (key == name) return value;
  throw std::invalid_argument("no truth constant '" + name + "'");
}

std::string format_truth_ini(const SimulationOutput& out, const std::string& header_comment) {
  std::ostringstream os;
  std::istringstream lines(header_comment);
  for (std::string line; std::getline(lines, line);) os << "# " << line << "\n";
  for (const auto& [key, value] : out.truth_constants) os << key << " = " << format_exact(value) << "\n";
  return os.str();
}

SimulationOutput simulate(const std::string& scenario, std::uint64_t seed,
                          const std::vector<std::pair<std::string, std::string>>& overrides) {
  return simulate(make_config(scenario, overrides), seed);
}

}  // namespace afckf::sim
