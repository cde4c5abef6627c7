#include "afckf/core/progress.hpp"

#include <unistd.h>

#include <cstdio>
#include <iostream>

namespace afckf {

std::string minutes_seconds(double seconds) {
  const long total = static_cast<long>(seconds + 0.5);
  char buffer[32];
  std::snprintf(buffer, sizeof buffer, "%ld:%02ld", total / 60, total % 60);
  return buffer;
}

bool stderr_is_terminal() { return ::isatty(STDERR_FILENO) == 1; }

Progress::Progress(std::string prefix, bool enabled)
    : prefix_(std::move(prefix)), enabled_(enabled), start_(std::chrono::steady_clock::now()) {}

Progress::Progress(std::string prefix, Off elsewhere) : Progress(std::move(prefix)) {
  log_tenths_ = !enabled_ && elsewhere == Off::kLogTenths;
}

Progress::~Progress() { done(); }

void Progress::show(const std::string& line) {
  std::cerr << "\r" << line;
  if (line.size() < last_length_) std::cerr << std::string(last_length_ - line.size(), ' ');
  std::cerr << std::flush;
  last_length_ = line.size();
}

void Progress::update(const std::string& message) {
  if (!enabled_) return;
  std::lock_guard<std::mutex> lock(mutex_);
  show(prefix_ + message);
}

void Progress::update(std::size_t done, std::size_t total, const std::string& message) {
  if (!enabled_ && !log_tenths_) return;
  std::lock_guard<std::mutex> lock(mutex_);
  show_count(done, total, message);
}

void Progress::show_count(std::size_t done, std::size_t total, const std::string& message) {
  const bool log_line = log_tenths_ && done > 0 && total > 0 && done <= total &&
                        (done * 10 / total != (done - 1) * 10 / total || done == total);
  if (!enabled_ && !log_line) return;
  const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  std::string line = prefix_ + std::to_string(done) + "/" + std::to_string(total);
  if (!message.empty()) line += " " + message;
  line += " (" + minutes_seconds(elapsed);
  if (done > 0 && total >= done) line += ", ETA " + minutes_seconds(elapsed / double(done) * double(total - done));
  line += ")";
  if (enabled_) show(line);
  else std::cerr << line << "\n";
}

void Progress::complete(std::size_t index, std::size_t total, const std::string& message) {
  if (!enabled_ && !log_tenths_) return;
  std::lock_guard<std::mutex> lock(mutex_);
  if (finished_.size() != total || next_ == total) {  // a new loop: the first, or the last one is reported
    finished_.assign(total, std::nullopt);
    next_ = 0;
  }
  if (index >= total || index < next_ || finished_[index]) return;
  finished_[index] = message;
  for (; next_ < total && finished_[next_]; ++next_) {
    show_count(next_ + 1, total, *finished_[next_]);
    finished_[next_] = std::string();  // reported: drop the text
  }
}

void Progress::done() {
  std::lock_guard<std::mutex> lock(mutex_);
  if (enabled_ && last_length_ > 0) std::cerr << "\r" << std::string(last_length_, ' ') << "\r" << std::flush;
  last_length_ = 0;
}

}  // namespace afckf
