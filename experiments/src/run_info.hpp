#pragma once
// Facts about a run for the README of an output folder: commit, machine, command line.
#include <mutex>
#include <string>

namespace afckf::cli {

/// `git rev-parse --short HEAD` of the source tree (and "+dirty" when it has changes), or
/// "unknown" outside a checkout.
std::string source_commit();
/// CPU model, core count and OS, one line.
std::string machine_description();
/// UTC time now, ISO 8601.
std::string utc_timestamp();
/// Whether stderr is a terminal (progress displays are quiet otherwise).
bool stderr_is_terminal();

/// A one-line progress display on stderr, rewritten in place; silent when stderr is not a
/// terminal. update() and done() may be called from several worker threads at once.
class Progress {
 public:
  explicit Progress(std::string prefix);
  ~Progress();
  void update(const std::string& message);
  void done();

 private:
  std::string prefix_;
  bool active_;
  std::mutex mutex_;  ///< guards last_length_ and the writes to stderr
  std::size_t last_length_ = 0;
};

}  // namespace afckf::cli
