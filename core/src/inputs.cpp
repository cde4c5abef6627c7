// The registry of this run's inputs and the kinds of files (inputs.hpp).
#include "afckf/core/inputs.hpp"

#include <atomic>
#include <mutex>
#include <vector>

namespace afckf {

namespace {

struct InputFile {
  dev_t dev;
  ino_t ino;
  std::string path;
};

std::atomic<bool> g_tracking_inputs{false};

std::mutex& inputs_mutex() {
  static std::mutex m;
  return m;
}
std::vector<InputFile>& inputs() {
  static std::vector<InputFile> v;
  return v;
}

}  // namespace

/// An input whose path no longer leads to its inode was deleted or replaced: its inode
/// number may now be another file's, so it is skipped.
std::string noted_input_matching(const struct stat& st) {
  const std::lock_guard<std::mutex> lock(inputs_mutex());
  for (const InputFile& f : inputs()) {
    if (f.dev != st.st_dev || f.ino != st.st_ino) continue;
    struct stat now;
    if (::stat(f.path.c_str(), &now) == 0 && now.st_dev == f.dev && now.st_ino == f.ino) return f.path;
  }
  return {};
}

const char* file_kind(mode_t mode) {
  if (S_ISLNK(mode)) return "a symbolic link";
  if (S_ISDIR(mode)) return "a directory";
  if (S_ISCHR(mode)) return "a character device";
  if (S_ISBLK(mode)) return "a block device";
  if (S_ISFIFO(mode)) return "a fifo";
  if (S_ISSOCK(mode)) return "a socket";
  if (S_ISREG(mode)) return "a regular file";
  return "not a regular file";
}

void track_inputs() { g_tracking_inputs = true; }

void stop_tracking_inputs() {
  g_tracking_inputs = false;
  const std::lock_guard<std::mutex> lock(inputs_mutex());
  inputs().clear();
}

void note_input(const std::string& path) {
  if (!g_tracking_inputs) return;
  struct stat st;
  if (::stat(path.c_str(), &st) != 0) return;
  const std::lock_guard<std::mutex> lock(inputs_mutex());
  for (const InputFile& f : inputs())
    if (f.dev == st.st_dev && f.ino == st.st_ino && f.path == path) return;
  inputs().push_back({st.st_dev, st.st_ino, path});
}

std::string noted_input_at(const std::string& path) {
  struct stat st;
  if (::stat(path.c_str(), &st) != 0) return {};
  return noted_input_matching(st);
}

}  // namespace afckf
