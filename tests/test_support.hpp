#pragma once
// Helpers shared by the tests.
#include <sys/wait.h>
#include <unistd.h>
#include <catch2/catch.hpp>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <initializer_list>
#include <sstream>
#include <string>

#include "afckf/core/types.hpp"

namespace afckf::test {

/// The `shared` folder beside the repository's folder, or $AFCKF_SHARED_DIR.
inline std::filesystem::path shared_dir() {
  if (const char* env = std::getenv("AFCKF_SHARED_DIR")) return env;
  return std::filesystem::path(AFCKF_SOURCE_DIR).parent_path() / "shared";
}

/// Where the BROAD folder should be: $AFCKF_BROAD_DIR (the setting the command line's
/// `broad` trial spec and `afckf broad --dir` default read) when set, else
/// shared_dir()/data/broad.
inline std::filesystem::path broad_data_location() {
  if (const char* env = std::getenv("AFCKF_BROAD_DIR"); env != nullptr && *env != '\0') return env;
  return shared_dir() / "data" / "broad";
}

/// The BROAD folder, or an empty path when it is absent (see require_broad_data).
inline std::filesystem::path shared_data_dir() {
  const auto p = broad_data_location();
  return std::filesystem::is_directory(p) ? p : std::filesystem::path();
}

inline std::string broad_trial(const std::string& stem) {
  const auto dir = shared_data_dir();
  return dir.empty() ? std::string() : (dir / (stem + ".hdf5")).string();
}

/// Makes the test binary exit with `code` once the running test case has ended, unless it
/// failed (the listener in tests/main.cpp), printing `why`. Under CTest each test case runs
/// in its own process, so this reports that one test case as skipped and hides no failure.
void skip_test_case_at_end(int code, const std::string& why);

/// What a test does when shared data it needs are absent (see require_broad_data): fails
/// with AFCKF_REQUIRE_BROAD_DATA=1, is skipped under CTest, warns otherwise.
inline void skip_for_missing_data(const std::string& why) {
  const char* require = std::getenv("AFCKF_REQUIRE_BROAD_DATA");
  if (require && std::string(require) == "1") FAIL(why << ", and AFCKF_REQUIRE_BROAD_DATA=1 requires the shared data");
  const char* skip_code = std::getenv("AFCKF_SKIP_EXIT_CODE");
  if (skip_code && *skip_code) skip_test_case_at_end(std::atoi(skip_code), why);
  WARN(why << ": skipped");
}

/// Whether the BROAD data a test reads are there: the folder and, when given, the trials
/// `stems` in it. When they are not:
///  - with AFCKF_REQUIRE_BROAD_DATA=1 in the environment the test fails (CI has the data);
///  - under CTest (AFCKF_SKIP_EXIT_CODE set by tests/CMakeLists.txt) the test case is
///    reported as skipped: the process exits with that code when the test case ends, after
///    the checks that need no BROAD data have run, unless one of them failed;
///  - otherwise (the binary run directly) it warns.
/// In the last two cases it returns false and the caller leaves out what needs the data.
inline bool require_broad_data(std::initializer_list<const char*> stems = {}) {
  const auto dir = broad_data_location();
  std::string missing;
  if (!std::filesystem::is_directory(dir)) {
    missing = dir.string();
  } else {
    for (const char* stem : stems)
      if (!std::filesystem::exists(dir / (std::string(stem) + ".hdf5")))
        missing += (missing.empty() ? "" : ", ") + (dir / (std::string(stem) + ".hdf5")).string();
  }
  if (missing.empty()) return true;
  skip_for_missing_data(
      "BROAD data absent (" + missing +
      "; set AFCKF_BROAD_DIR to the BROAD folder or AFCKF_SHARED_DIR to the folder holding data/broad)");
  return false;
}

/// As require_broad_data, for a file of the BROAD folder other than a trial (e.g. "trials.json").
inline bool require_broad_file(const std::filesystem::path& relative) {
  const auto path = broad_data_location() / relative;
  if (std::filesystem::is_regular_file(path)) return true;
  skip_for_missing_data(path.string() + " absent (set AFCKF_BROAD_DIR to the BROAD folder holding it)");
  return false;
}

/// As require_broad_data, for another file of the shared folder (e.g. "paper/....md").
inline bool require_shared_file(const std::filesystem::path& relative) {
  const auto path = shared_dir() / relative;
  if (std::filesystem::is_regular_file(path)) return true;
  skip_for_missing_data(path.string() + " absent (set AFCKF_SHARED_DIR to the folder holding it)");
  return false;
}

/// The whole content of a file, "" when it cannot be read.
inline std::string file_text(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream text;
  text << in.rdbuf();
  return text.str();
}

/// A fresh scratch directory under the system temp folder.
inline std::filesystem::path scratch_dir(const std::string& name) {
  auto p = std::filesystem::temp_directory_path() / ("afckf_test_" + name + "_" + std::to_string(::getpid()));
  std::filesystem::remove_all(p);
  std::filesystem::create_directories(p);
  return p;
}

/// What the `afckf` command line printed and returned.
struct CliRun {
  int code = -1;    ///< exit status (-1: did not run or exit normally)
  std::string out;  ///< stdout and stderr together
};

/// Runs the shell command `command`, stderr with stdout.
inline CliRun run_shell(const std::string& command) {
  const std::string cmd = command + " 2>&1";
  FILE* p = popen(cmd.c_str(), "r");
  if (!p) return {};
  CliRun run;
  char buf[4096];
  for (std::size_t n; (n = fread(buf, 1, sizeof buf, p)) > 0;) run.out.append(buf, n);
  const int status = pclose(p);
  run.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return run;
}

/// Runs the built `afckf` binary (AFCKF_CLI_PATH) with `args` through the shell.
inline CliRun run_cli(const std::string& args) { return run_shell(std::string(AFCKF_CLI_PATH) + " " + args); }

/// True when two recordings hold bitwise the same samples (t, gyr, acc, mag, mag_fresh) and
/// truth attitudes: what "same seed, same file" and a lossless round trip promise.
inline bool same_recording(const Trial& a, const Trial& b) {
  if (a.size() != b.size() || a.truth.size() != b.truth.size()) return false;
  for (std::size_t i = 0; i < a.size(); ++i) {
    const MargSample &x = a.samples[i], &y = b.samples[i];
    if (!(x.t == y.t && x.gyr == y.gyr && x.acc == y.acc && x.mag == y.mag && x.mag_fresh == y.mag_fresh)) return false;
  }
  for (std::size_t i = 0; i < a.truth.size(); ++i)
    if (a.truth[i].coeffs() != b.truth[i].coeffs()) return false;
  return true;
}

}  // namespace afckf::test
