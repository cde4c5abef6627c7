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
#include <stdexcept>
#include <string>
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

/// Writes a trial (with truth and sensor description when present) as the project's CSV.
/// Numbers are written so that reading them back gives the same doubles.
void write_csv_trial(const Trial& trial, const std::string& path);
std::string format_csv_trial(const Trial& trial);

/// Writes estimates: t, q_w, q_x, q_y, q_z, roll_deg, pitch_deg, yaw_deg.
void write_estimates_csv(const std::vector<double>& t, const std::vector<Quat>& estimates, const std::string& path);

/// A trace: the estimates and a filter's diagnostic signals per sample, as CSV:
///   t, eval, q_w, q_x, q_y, q_z, roll_deg, pitch_deg, yaw_deg,
///   [err_roll_deg, err_pitch_deg, err_yaw_deg, err_total_deg, err_heading_deg,
///    err_inclination_deg when the trial has truth], then one column per signal.
/// Errors as in metrics.hpp (Euler est − ref wrapped; BROAD angles); eval is the trial's
/// evaluation flag (1 when absent). Throws std::invalid_argument when the sizes disagree.
std::string format_trace_csv(const Trial& trial, const std::vector<Quat>& estimates, const DiagnosticTrace& trace);

/// Writes `text` to `path` atomically: a unique temporary beside it (O_EXCL, never through a
/// link), written, synced and renamed into place, then the folder synced, so that readers
/// never see a half-written file. Creates missing parent folders. Refuses a `path` that is
/// not a regular file or is an input of this run (output.hpp). Throws std::runtime_error
/// naming the path and the system's reason on failure, after removing the temporary.
void write_file_atomic(const std::string& path, const std::string& text);

/// Largest file read_file reads by default: parameter, calibration and trials.json files are
/// kilobytes, and a bound keeps a wrong path (a 2 GB recording) from filling memory.
inline constexpr std::size_t kMaxTextFileBytes = std::size_t{16} << 20;

/// What a file read is to the run: an input (which no output of the run may replace), or the
/// command's own state, read back from its output folder (a sweep's manifest and units).
enum class ReadAs { kInput, kOwnState };

/// The whole of a (small) text file. As an input (the default) it is noted as one
/// (note_input in output.hpp). Throws afckf::InputError naming the path when it is missing,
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
