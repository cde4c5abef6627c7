#pragma once
// Trial specifications on the command line (`afckf eval --data`, `afckf tune --train/--test`,
// `afckf identify --data`):
//
//   FILE.csv | FILE.hdf5 | FILE.h5     a recording (shell globs expand before we see them)
//   DIR                                every .csv, .hdf5 and .h5 file directly in the folder DIR,
//                                      sorted by name (not its subfolders)
//   group:GROUP:DIR                    the trials of DIR that DIR/trials.json (BROAD's list of
//                                      trials and groups) puts in GROUP; DIR may also be the
//                                      trials.json itself, and may hold ':' (all after the
//                                      second ':' is DIR)
//   broad                              every trial of the BROAD folder $AFCKF_BROAD_DIR
//   broad:GROUP                        group:GROUP:$AFCKF_BROAD_DIR
//   sim:SCENARIO:SEED[:DURATION_S]     one simulated flight, in memory
//   sim:SCENARIO:A-B[:DURATION_S]      seeds A..B inclusive, one flight each
//   sim:SCENARIO:A,B,C[:DURATION_S]    a list of seeds (inside one spec)
//
// A spec that begins with "sim:", "group:" or "broad:", or is "broad", is never a path: a
// file or folder of such a name is given as ./NAME. Everything else is a path.
//
// Folders are read as untrusted input: only regular files inside the folder are read. An
// entry with a trial extension that is a symbolic link leading out of the folder, or that is
// not a regular file (a folder, a FIFO, a device), is an error naming it, never followed or
// skipped silently; so is a folder holding no trial file, and a group that names none of the
// folder's trials (the message lists the groups that do).
//
// Simulated specs need the sim library (afckf_sim); without it they are a clear error.

#include <cstdint>
#include <string>
#include <vector>

#include "afckf/core/types.hpp"

namespace afckf::cli {

/// The environment variable naming the BROAD folder: what the specs `broad` and
/// `broad:GROUP` read and the default of `afckf broad --dir`.
inline constexpr const char* kBroadDirVariable = "AFCKF_BROAD_DIR";

/// The BROAD folder $AFCKF_BROAD_DIR, or "" when it is unset or empty.
std::string broad_dir_setting();

/// The text the --help of each command that takes trial specs shows (the forms above).
extern const char* const kTrialSpecHelp;

/// The trial files of folder `dir` (the DIR form above), sorted by name. Throws
/// afckf::InputError naming `dir` when it is no folder or holds no trial file, and naming
/// an entry that is a link out of it or not a regular file.
std::vector<std::string> folder_trial_files(const std::string& dir);

/// The trial files of folder `dir` that `dir`/trials.json lists in `group` (read with the
/// one trials.json parser, broad::read_groups), in name order. Throws afckf::InputError
/// when there is no trials.json, it is malformed, or no trial of the folder is in `group`
/// (listing the groups that hold some).
std::vector<std::string> group_trial_files(const std::string& dir, const std::string& group);

/// The files a file, folder, group: or broad spec names (the first four forms above), in
/// order; a FILE is returned as given, unchecked (read_trial checks it). Throws
/// afckf::Error as the functions above, naming the spec, and for `broad` specs when
/// $AFCKF_BROAD_DIR is not set.
std::vector<std::string> expand_file_spec(const std::string& spec);

/// One simulated trial to make.
struct SimSpec {
  std::string scenario;
  std::uint64_t seed = 1;
  std::string duration_s;  ///< override of the scenario's duration, text; empty: its default
};

/// Parses "sim:SCENARIO:SEEDS[:DURATION_S]" into one SimSpec per seed. Throws
/// afckf::Error naming the spec when it is malformed.
std::vector<SimSpec> parse_sim_spec(const std::string& spec);

/// The most samples the sim: specs of one command simulate together. A simulated sample kept
/// in a Trial is about 120 bytes (MargSample 88, truth quaternion 32, evaluation flag), so
/// 10⁷ samples (5.4 h of flight at the simulator's 512 Hz, 325 flights of the default 60 s)
/// hold about 1.2 GB: the HDF5 reader's per-trial cap, as a total that a machine with a few
/// GB of memory survives. `sim:damaged-rotor:1-40:3600` (7.4·10⁷ samples, 9 GB) is refused
/// before anything is simulated instead of growing until the system kills it.
inline constexpr std::uint64_t kMaxSimulatedSamples = 10'000'000;

/// The samples the sim: specs among `specs` would simulate (saturating, never wrapping),
/// counted from each scenario's configuration without simulating. Throws afckf::Error
/// naming a malformed spec or an invalid duration.
std::uint64_t simulated_samples(const std::vector<std::string>& specs);

/// Throws afckf::Error when simulated_samples(specs) is over kMaxSimulatedSamples.
void check_simulated_samples(const std::vector<std::string>& specs);

/// Loads (files, folders, groups) and simulates (sim: specs) every trial, in spec order, on `threads`
/// workers (0: all cores). Throws naming the spec on any error, and before simulating
/// anything when the sim: specs are over kMaxSimulatedSamples.
std::vector<Trial> load_trial_specs(const std::vector<std::string>& specs, unsigned threads);

}  // namespace afckf::cli
