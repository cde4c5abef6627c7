#pragma once
// Helpers shared by the tests.
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <sys/wait.h>
#include <unistd.h>

namespace afckf::test {

/// ../shared next to the repository, or $AFCKF_SHARED_DIR.
inline std::filesystem::path shared_dir() {
  if (const char* env = std::getenv("AFCKF_SHARED_DIR")) return env;
  return std::filesystem::path(AFCKF_SOURCE_DIR).parent_path() / "shared";
}

/// The BROAD folder, or an empty path when it is absent (tests then skip with a message).
inline std::filesystem::path shared_data_dir() {
  const auto p = shared_dir() / "data" / "broad";
  return std::filesystem::is_directory(p) ? p : std::filesystem::path();
}

inline std::string broad_trial(const std::string& stem) {
  const auto dir = shared_data_dir();
  return dir.empty() ? std::string() : (dir / (stem + ".hdf5")).string();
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

/// Runs the built `afckf` binary (AFCKF_CLI_PATH) with `args` through the shell.
inline CliRun run_cli(const std::string& args) {
  const std::string cmd = std::string(AFCKF_CLI_PATH) + " " + args + " 2>&1";
  FILE* p = popen(cmd.c_str(), "r");
  if (!p) return {};
  CliRun run;
  char buf[4096];
  for (std::size_t n; (n = fread(buf, 1, sizeof buf, p)) > 0;) run.out.append(buf, n);
  const int status = pclose(p);
  run.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return run;
}

}  // namespace afckf::test
