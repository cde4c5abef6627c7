#pragma once
// Readers and writers of the formats that need no library beyond Eigen (the project's CSV;
// BROAD HDF5 files are afckf/io/trial.hpp's, in afckf::io). Every reader validates the whole file before returning: on
// bad input it throws afckf::InputError with "<file>:<line>:<column>: <what>" (HDF5: the dataset name instead of
// line/column) and returns nothing half-read.
//
// The project's CSV (documented in README.md):
//   # key = value        sensor description lines before the header (see kSensorKeys)
//   t,gyr_x,gyr_y,gyr_z,acc_x,acc_y,acc_z[,mag_x,mag_y,mag_z,mag_fresh][,q_w,q_x,q_y,q_z][,eval]
// Columns may come in any order; unknown columns are rejected.

#include <cstddef>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include "afckf/core/error.hpp"
#include "afckf/core/runner.hpp"
#include "afckf/core/types.hpp"

namespace afckf {

/// Reads a trial in the project's CSV. (afckf/io/trial.hpp's read_trial also reads BROAD
/// HDF5 files and chooses by extension.)
Trial read_csv_trial(const std::string& path);
/// Parses CSV text; `where` names the source in error messages.
Trial parse_csv_trial(const std::string& text, const std::string& where);

/// What every reader fills in that a file may omit: the IMU rate from the median time step
/// (unless `rate_given`) and the field norm (from earth_field_enu, else the median of the
/// first second of fresh magnetometer norms).
void finish_sensor_description(Trial& trial, bool rate_given);

/// The magnetometer units a recording may be given in (the CSV header key `mag_unit`, the
/// Python module's `sensor` dict), for messages and help texts.
inline constexpr const char* kMagnetometerUnits =
    "uT (the default), gauss (also G), nT, mT, normalised (also normalized; needs mag_norm_uT)";

/// The one table of magnetometer units: the µT that 1 of `unit` is. uT 1, gauss and G 100,
/// nT 0.001, mT 1000; normalised (or normalized), a field scaled so that a norm of 1 means
/// `mag_norm_uT` µT, that value, which must then be given, positive and finite. Every Trial
/// holds µT (the filters' field sigmas, the AFCKF's λ_m and every `_uT` parameter assume it),
/// so each edge that takes a unit multiplies the magnetometer readings and the sensor
/// description's magnetometer quantities by this (scale_magnetometer_to_uT). Throws
/// afckf::Error, without a location (the caller adds it), for an unknown unit (naming the
/// accepted ones), a normalised unit without a usable mag_norm_uT, and a mag_norm_uT given
/// with any other unit (it would be silently unused).
double magnetometer_scale_to_uT(std::string_view unit, std::optional<double> mag_norm_uT = std::nullopt);

/// Multiplies the magnetometer quantities of `sensor` (mag_noise, earth_field_enu,
/// field_norm) by `scale` (magnetometer_scale_to_uT) and labels them µT (mag_unit "uT").
/// The readings themselves (MargSample::mag) are the caller's to multiply.
void scale_magnetometer_to_uT(SensorDescription& sensor, double scale);

/// Why `t` cannot be a recording's time stamp after `previous` (NaN: `t` is the first), or
/// empty when it can: a stamp must be finite and strictly after the previous one. The one
/// rule of the edges that take stamps: the CSV reader (which adds file, line and column) and
/// the Python module's update() and run() (which add the index). BROAD files hold no stamps
/// (their reader sets i / sampling_rate). Filters fed stamps by hand keep step_seconds's
/// policy (estimator.hpp).
std::string time_stamp_problem(double t, double previous);

/// A trial (with truth and sensor description when present) as the project's CSV text.
/// Numbers are written so that reading them back gives the same doubles; the magnetometer in
/// µT (`mag_unit = uT`). Throws afckf::Error for a trial whose per-sample arrays
/// disagree (Trial::size_problem) or whose mag_unit is not "uT" (a hand-built trial: convert
/// it first, scale_magnetometer_to_uT). The file writers (write_csv_trial, write_file_atomic,
/// write_estimates_csv) are afckf::output's (afckf/core/output.hpp): core writes no file.
std::string format_csv_trial(const Trial& trial);

/// A trace: the estimates and a filter's diagnostic signals per sample, as CSV:
///   t, eval, q_w, q_x, q_y, q_z, roll_deg, pitch_deg, yaw_deg,
///   [err_roll_deg, err_pitch_deg, err_yaw_deg, err_total_deg, err_heading_deg,
///    err_inclination_deg when the trial has truth], then one column per signal.
/// Errors as in metrics.hpp (Euler est − ref wrapped; BROAD angles); eval is the trial's
/// evaluation flag (1 when absent). Throws afckf::Error when the sizes disagree
/// (the estimates, the trace, or the trial's own arrays: Trial::size_problem).
std::string format_trace_csv(const Trial& trial, const std::vector<Quat>& estimates, const DiagnosticTrace& trace);

/// A trace's numbers: the columns format_trace_csv writes, `names` in its order and
/// `values` row-major (row i, column c at i · names.size() + c), what each trace format
/// (CSV; HDF5, afckf/io/trace.hpp) writes. Throws as format_trace_csv.
struct TraceTable {
  std::vector<std::string> names;
  std::vector<double> values;
  std::size_t rows() const { return names.empty() ? 0 : values.size() / names.size(); }
};
TraceTable trace_table(const Trial& trial, const std::vector<Quat>& estimates, const DiagnosticTrace& trace);

/// Largest file read_file reads by default: parameter, calibration and trials.json files are
/// kilobytes, and a bound keeps a wrong path (a 2 GB recording) from filling memory.
inline constexpr std::size_t kMaxTextFileBytes = std::size_t{16} << 20;

/// What a file read is to the run: an input (which no output of the run may replace), or the
/// command's own state, read back from its output folder (a sweep's manifest and units).
enum class ReadAs { kInput, kOwnState };

/// The whole of a (small) text file. As an input (the default) it is noted as one
/// (note_input in inputs.hpp). Throws afckf::InputError naming the path when it is missing,
/// unreadable, a directory, or longer than `max_bytes`.
std::string read_file(const std::string& path, std::size_t max_bytes = kMaxTextFileBytes, ReadAs as = ReadAs::kInput);

/// One `key = value` line of an INI text, both sides trimmed; `line` is 1-based.
struct IniEntry {
  std::string key;
  std::string value;
  std::size_t line = 0;
};

/// The one reader of the INI format of parameter, calibration and truth files: every
/// `key = value` line of `text`, in order. A UTF-8 BOM, CRLF line ends, blank lines, comment
/// lines (`#`, `;`) and `[section]` lines are allowed; what the values mean is the caller's.
/// Throws afckf::InputError "<where>:<line>: ..." for a line without '=', an empty key, a key
/// given twice (naming the first line), and a line over 1 MiB.
std::vector<IniEntry> parse_ini(std::string_view text, const std::string& where);

/// Tolerance on |q| − 1 for truth quaternions.
inline constexpr double kTruthNormTolerance = 1e-3;

}  // namespace afckf
