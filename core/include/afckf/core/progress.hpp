#pragma once
// The one progress display: a line on stderr rewritten in place, silent when stderr is not a
// terminal (logs and CI stay clean). Safe to call from several worker threads at once.

#include <chrono>
#include <cstddef>
#include <mutex>
#include <string>

namespace afckf {

/// Whether stderr is a terminal.
bool stderr_is_terminal();

class Progress {
 public:
  /// `prefix` starts every line, e.g. "[broad] ". `enabled` false keeps it silent; by
  /// default it shows only on a terminal.
  explicit Progress(std::string prefix, bool enabled = stderr_is_terminal());
  ~Progress();
  Progress(const Progress&) = delete;
  Progress& operator=(const Progress&) = delete;

  /// Shows `message`.
  void update(const std::string& message);
  /// Shows "done/total message" with the elapsed time and, once something is done, the
  /// estimated time left (from the mean time per item since construction).
  void update(std::size_t done, std::size_t total, const std::string& message);
  /// Clears the line.
  void done();

 private:
  void show(const std::string& line);  // under mutex_

  std::string prefix_;
  bool enabled_;
  std::chrono::steady_clock::time_point start_;
  std::mutex mutex_;
  std::size_t last_length_ = 0;
};

}  // namespace afckf
