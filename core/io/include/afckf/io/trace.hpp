#pragma once
// Diagnostic traces as HDF5 (`afckf eval --trace DIR --trace-format hdf5`): the columns of
// the CSV trace (trace_table, afckf/core/io.hpp) in float32, 4 bytes a number before
// compression against the CSV's 17 significant digits, shuffled and deflated where libhdf5
// has deflate. BROAD's 02_undisturbed_slow_rotation_B with vqf, madgwick and afckf (53240
// samples, 88 columns in all): 79.5 MB of CSV traces, 9.6 MB of HDF5 ones.
//
// Layout of one file (one trial, one filter), version 1:
//   /<column>           one 1-D float32 dataset per CSV column, one value per sample, named
//                       as the CSV column (t, eval, q_w, ..., err_* with truth, the signals);
//                       chunked, shuffled and deflated when libhdf5 has deflate
//   attributes of /:    columns (string array: the column names in the CSV's order),
//                       filter, trial (strings), format (string "afckf-trace"),
//                       format_version (int 1), afckf_version (string, the release)
// A value is the CSV's double rounded to the nearest float32 (a float32 holds 7 significant
// digits: t to 0.25 ms after an hour, angles to 1e-5 degrees near 180).

#include <string>
#include <vector>

#include "afckf/core/io.hpp"

namespace afckf {

/// What a trace file says about itself (the attributes above).
struct TraceLabels {
  std::string filter;
  std::string trial;
  std::string afckf_version;
};

/// The layout version format_trace_hdf5 writes.
inline constexpr int kTraceHdf5Version = 1;

/// The trace as the bytes of an HDF5 file (made in memory, written by the caller through
/// the checked writers, write_file_atomic). Throws as trace_table, and afckf::Error when a
/// column name cannot be a dataset name (empty, '.', or holding '/') or libhdf5 fails.
/// Calls into libhdf5 are serialised (a build of libhdf5 need not be thread-safe).
std::string format_trace_hdf5(const Trial& trial, const std::vector<Quat>& estimates, const DiagnosticTrace& trace,
                              const TraceLabels& labels);

/// Throws afckf::InputError "<path>: afckf plot reads CSV traces; write them with
/// --trace-format csv" when `path` is an HDF5 trace (an .h5/.hdf5 name, or a file that
/// begins with HDF5's signature): for the readers of CSV traces, before they parse one.
void require_csv_trace(const std::string& path);

}  // namespace afckf
