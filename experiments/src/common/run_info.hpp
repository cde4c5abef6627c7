#pragma once
// Facts about a run for the README of an output folder: commit, machine, command line.
#include <string>

#include "afckf/core/progress.hpp"

namespace afckf::cli {

/// `git rev-parse --short HEAD` of the source tree (and "+dirty" when it has changes), or
/// "unknown" outside a checkout.
std::string source_commit();
/// The release (CMake's project() version) this binary was built as.
std::string afckf_version();
/// CMake's build type of this binary ("Release", "Debug", ...; "unspecified" when none).
std::string build_type();
/// CPU model, core count and OS, one line.
std::string machine_description();
/// UTC time now, ISO 8601.
std::string utc_timestamp();
}  // namespace afckf::cli
