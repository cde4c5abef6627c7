#pragma once
// The one progress display: a line on stderr rewritten in place, silent when stderr is not a
// terminal (logs and CI stay clean) unless asked for log lines, one at each tenth of the work
// (a batch job's log). Safe to call from several worker threads at once.

#include <chrono>
#include <cstddef>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

namespace afckf {

/// Whether stderr is a terminal.
bool stderr_is_terminal();

/// A duration as m:ss (what the progress line shows).
std::string minutes_seconds(double seconds);

class Progress {
 public:
  /// `prefix` starts every line, e.g. "[broad] ". `enabled` false keeps it silent; by
  /// default it shows only on a terminal.
  explicit Progress(std::string prefix, bool enabled = stderr_is_terminal());
  /// Kinds of output when stderr is not a terminal.
  enum class Off { kSilent, kLogTenths };
  /// On a terminal as above; elsewhere silent, or (kLogTenths) update(done, total, ...)
  /// writes its line, with a newline, each time done reaches another tenth of total.
  Progress(std::string prefix, Off elsewhere);
  ~Progress();
  Progress(const Progress&) = delete;
  Progress& operator=(const Progress&) = delete;

  /// Shows `message`.
  void update(const std::string& message);
  /// Shows "done/total message" with the elapsed time and, once something is done, the
  /// estimated time left (from the mean time per item since construction).
  void update(std::size_t done, std::size_t total, const std::string& message);
  /// Item `index` (0-based) of `total` is done: what parallel loops call as each job ends.
  /// Items are reported in index order, each once: item k's "k+1/total message" (as
  /// update(done, total, message) shows it) appears as soon as items 0..k are all done, so
  /// the count only grows, and which item a count names is the same for every thread count
  /// and schedule. (A counter taken outside the lock, `update(++done, ...)`, let a later
  /// count overtake an earlier one.) A loop's items share `total`; a call after every item
  /// was reported, or with another total, starts a new loop. An index already given, or not
  /// below `total`, is ignored.
  void complete(std::size_t index, std::size_t total, const std::string& message);
  /// Clears the line.
  void done();

 private:
  void show(const std::string& line);  // under mutex_
  /// update(done, total, message)'s output; `locked`: mutex_ is held.
  void show_count(std::size_t done, std::size_t total, const std::string& message);

  std::string prefix_;
  bool enabled_;
  bool log_tenths_ = false;
  std::chrono::steady_clock::time_point start_;
  std::mutex mutex_;
  std::size_t last_length_ = 0;
  // complete(): the messages of items done out of order, and the next item to report.
  std::vector<std::optional<std::string>> finished_;
  std::size_t next_ = 0;
};

}  // namespace afckf
