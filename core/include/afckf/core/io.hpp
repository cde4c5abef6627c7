#pragma once
// Readers and writers. Every reader validates the whole file before returning: on bad
// input it throws afckf::InputError with "<file>:<line>:<column>: <what>" (HDF5: the
// dataset name instead of line/column) and returns nothing half-read.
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

/// Reads a trial, choosing the format by extension: .csv, or .hdf5/.h5 (BROAD).
Trial read_trial(const std::string& path);
Trial read_csv_trial(const std::string& path);
/// Parses CSV text; `where` names the source in error messages.
Trial parse_csv_trial(const std::string& text, const std::string& where);
Trial read_broad_hdf5(const std::string& path);
/// read_broad_hdf5 on an HDF5 file held in memory (`size` bytes at `data`, copied, never
/// written); `where` names it in messages and gives the trial its name. For readers of
/// files that are not on disk, and the fuzz target (tests/fuzz).
Trial read_broad_hdf5_image(const void* data, std::size_t size, const std::string& where);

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

/// Writes `text` to `path` atomically (temporary file, then rename): readers never see a
/// half-written file. Throws std::runtime_error naming the path on failure.
void write_file_atomic(const std::string& path, const std::string& text);
std::string read_file(const std::string& path);

/// Tolerance on |q| − 1 for truth quaternions.
inline constexpr double kTruthNormTolerance = 1e-3;

}  // namespace afckf
