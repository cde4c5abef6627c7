#pragma once
// Reading trials in every format the framework knows: the project's CSV (afckf/core/io.hpp)
// and the BROAD benchmark's HDF5 files. This part, afckf::io, is the one that needs HDF5;
// core and filters do not.
//
// BROAD files are read as published (datasets imu_gyr, imu_acc, imu_mag, opt_quat,
// movement; attribute sampling_rate). Every defect is an afckf::InputError naming the file
// and the dataset; nothing half-read is returned. Nothing but the given file is read: an
// external link, a soft link out of those five datasets, external raw storage and a virtual
// dataset are refused, and so is storage never written and a filter libhdf5 lacks.

#include <cstddef>
#include <string>

#include "afckf/core/io.hpp"

namespace afckf {

/// Reads a trial, choosing the format by extension: .csv, or .hdf5/.h5 (BROAD).
Trial read_trial(const std::string& path);

/// Reads a BROAD HDF5 trial: the regular file `path` (a FIFO, a device or a directory is
/// refused before it is read, never waited on) read whole, then read as
/// read_broad_hdf5_image does, with libhdf5 run in a child process: a file that crashes the
/// library (1.10 has memory errors on crafted metadata) is an InputError, not a crash.
Trial read_broad_hdf5(const std::string& path);

/// read_broad_hdf5 on an HDF5 file held in memory (`size` bytes at `data`, copied, never
/// written); `where` names it in messages and gives the trial its name. For readers of
/// files that are not on disk, and the fuzz target (tests/fuzz).
Trial read_broad_hdf5_image(const void* data, std::size_t size, const std::string& where);

}  // namespace afckf
