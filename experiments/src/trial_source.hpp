#pragma once
// Trial specifications on the command line (`afckf eval --data`, `afckf tune --train/--test`):
//
//   FILE.csv | FILE.hdf5 | FILE.h5     a recording (shell globs expand before we see them)
//   sim:SCENARIO:SEED[:DURATION_S]     one simulated flight, in memory
//   sim:SCENARIO:A-B[:DURATION_S]      seeds A..B inclusive, one flight each
//   sim:SCENARIO:A,B,C[:DURATION_S]    a list of seeds (inside one spec)
//
// Simulated specs need the sim library (afckf_sim); without it they are a clear error.

#include <string>
#include <vector>

#include "afckf/core/types.hpp"

namespace afckf::cli {

/// One simulated trial to make.
struct SimSpec {
  std::string scenario;
  std::uint64_t seed = 1;
  std::string duration_s;  ///< override of the scenario's duration, text; empty: its default
};

/// Parses "sim:SCENARIO:SEEDS[:DURATION_S]" into one SimSpec per seed. Throws
/// afckf::Error naming the spec when it is malformed.
std::vector<SimSpec> parse_sim_spec(const std::string& spec);

/// True when the executable was built with the simulator.
bool simulator_available();

/// Loads (files) and simulates (sim: specs) every trial, in spec order, on `threads`
/// workers (0: all cores). Throws naming the spec on any error.
std::vector<Trial> load_trial_specs(const std::vector<std::string>& specs, unsigned threads);

}  // namespace afckf::cli
