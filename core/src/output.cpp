// The checked writer, the staging folders of multi-file outputs, the registry of this run's
// inputs and the removal of temporaries on a fatal signal (output.hpp).
#include "afckf/core/output.hpp"

#include <fcntl.h>
#include <limits.h>
#include <signal.h>
#include <sys/stat.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <mutex>
#include <random>
#include <stdexcept>
#include <vector>

#include "afckf/core/io.hpp"

#ifndef RENAME_NOREPLACE
#define RENAME_NOREPLACE (1 << 0)
#endif
#ifndef RENAME_EXCHANGE
#define RENAME_EXCHANGE (1 << 1)
#endif

namespace fs = std::filesystem;

namespace afckf {

namespace {

std::string reason(int err) { return std::strerror(err); }

[[noreturn]] void fail(const std::string& what, int err) { throw std::runtime_error(what + ": " + reason(err)); }

int rename_with_flags(const char* from, const char* to, unsigned flags) {
#if defined(__GLIBC__) && (__GLIBC__ > 2 || (__GLIBC__ == 2 && __GLIBC_MINOR__ >= 28))
  return ::renameat2(AT_FDCWD, from, AT_FDCWD, to, flags);
#elif defined(SYS_renameat2)
  return static_cast<int>(::syscall(SYS_renameat2, AT_FDCWD, from, AT_FDCWD, to, flags));
#else
  errno = ENOSYS;
  return -1;
#endif
}

/// The kernel or the file system does not know the rename flag (as opposed to a real error).
bool flag_unsupported(int err) { return err == EINVAL || err == ENOSYS || err == ENOTSUP; }

// ---- Temporaries to remove on a fatal signal -------------------------------------------
//
// Fixed storage and lock-free atomics only: the handler runs at any moment on any thread,
// so it may neither lock nor allocate. A slot goes kFree → kFilling (its path being copied,
// the handler skips it) → kFile or kTree (the handler removes it) → kFree; the handler
// takes a slot (→ kTaken) before reading its path, so the owner cannot reuse it meanwhile.

constexpr std::size_t kCleanupSlots = 1024;
enum SlotState : int { kFree = 0, kFilling, kFile, kTree, kTaken };
static_assert(std::atomic<int>::is_always_lock_free);
std::atomic<int> g_slot_state[kCleanupSlots];
char g_slot_path[kCleanupSlots][PATH_MAX];

std::size_t claim_slot(const std::string& path, SlotState kind) {
  if (path.size() >= PATH_MAX)
    throw std::runtime_error(path + ": path too long for a temporary (" + std::to_string(PATH_MAX) + " bytes at most)");
  for (std::size_t i = 0; i < kCleanupSlots; ++i) {
    int expected = kFree;
    if (!g_slot_state[i].compare_exchange_strong(expected, kFilling, std::memory_order_acquire)) continue;
    std::memcpy(g_slot_path[i], path.c_str(), path.size() + 1);
    g_slot_state[i].store(kind, std::memory_order_release);
    return i;
  }
  throw std::runtime_error(path + ": more than " + std::to_string(kCleanupSlots) +
                           " outputs are being written at once; no room to register this one for cleanup");
}

/// Points a claimed slot at another path (a new name after a collision).
void rename_slot(std::size_t i, const std::string& path, SlotState kind) {
  int expected = kind;
  if (!g_slot_state[i].compare_exchange_strong(expected, kFilling, std::memory_order_acquire)) return;  // taken
  std::memcpy(g_slot_path[i], path.c_str(), std::min<std::size_t>(path.size() + 1, PATH_MAX));
  g_slot_path[i][PATH_MAX - 1] = '\0';
  g_slot_state[i].store(kind, std::memory_order_release);
}

void release_slot(std::size_t i) {
  int state = g_slot_state[i].load(std::memory_order_relaxed);
  // kTaken: a signal handler is removing it and ends the process; leave it to it.
  if (state == kFile || state == kTree)
    g_slot_state[i].compare_exchange_strong(state, kFree, std::memory_order_release);
}

struct LinuxDirent64 {
  std::uint64_t d_ino;
  std::int64_t d_off;
  unsigned short d_reclen;
  unsigned char d_type;
  char d_name[1];
};

/// rm -r with system calls only (async-signal-safe). Staging folders are flat; the depth
/// limit only bounds the stack.
void remove_tree_at(int parent, const char* name, int depth) noexcept {
  if (::unlinkat(parent, name, 0) == 0 || errno == ENOENT) return;
  if (depth > 8) return;
  const int fd = ::openat(parent, name, O_RDONLY | O_DIRECTORY | O_NOFOLLOW | O_CLOEXEC);
  if (fd < 0) return;
  alignas(8) char buffer[2048];
  // Removing entries while reading the folder may skip some; other threads may still be
  // creating files in it. A few passes until one finds nothing.
  for (int pass = 0; pass < 4; ++pass) {
    bool found = false;
    ::lseek(fd, 0, SEEK_SET);
    for (long n; (n = ::syscall(SYS_getdents64, fd, buffer, sizeof buffer)) > 0;) {
      for (long at = 0; at < n;) {
        const auto* d = reinterpret_cast<const LinuxDirent64*>(buffer + at);
        at += d->d_reclen;
        if (d->d_name[0] == '.' && (d->d_name[1] == '\0' || (d->d_name[1] == '.' && d->d_name[2] == '\0'))) continue;
        found = true;
        remove_tree_at(fd, d->d_name, depth + 1);
      }
    }
    if (!found) break;
  }
  ::close(fd);
  ::unlinkat(parent, name, AT_REMOVEDIR);
}

void remove_temporaries_and_reraise(int sig) {
  static std::atomic<bool> cleaning{false};
  // A second signal on another thread: the first handler ends the process once it is done.
  if (cleaning.exchange(true)) {
    for (;;) ::pause();
  }
  for (std::size_t i = 0; i < kCleanupSlots; ++i) {
    int state = g_slot_state[i].load(std::memory_order_acquire);
    if (state != kFile && state != kTree) continue;
    const int kind = state;
    if (!g_slot_state[i].compare_exchange_strong(state, kTaken, std::memory_order_acquire)) continue;
    if (kind == kFile) ::unlink(g_slot_path[i]);
    else remove_tree_at(AT_FDCWD, g_slot_path[i], 0);
  }
  struct sigaction dfl {};
  dfl.sa_handler = SIG_DFL;
  sigemptyset(&dfl.sa_mask);
  ::sigaction(sig, &dfl, nullptr);
  // The signal is blocked while its handler runs: raise it, then unblock it, and the
  // default action ends the process with the status of that signal.
  ::raise(sig);
  sigset_t set;
  sigemptyset(&set);
  sigaddset(&set, sig);
  ::sigprocmask(SIG_UNBLOCK, &set, nullptr);
}

/// A claimed cleanup slot, released when it goes out of scope.
class Registration {
 public:
  Registration(const std::string& path, SlotState kind) : slot_(claim_slot(path, kind)), kind_(kind) {}
  ~Registration() { release_slot(slot_); }
  Registration(const Registration&) = delete;
  Registration& operator=(const Registration&) = delete;
  void repoint(const std::string& path) { rename_slot(slot_, path, kind_); }

 private:
  std::size_t slot_;
  SlotState kind_;
};

// ---- Inputs of this run ------------------------------------------------------------------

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

/// The noted input `st` describes, or "". An input whose path no longer leads to its inode
/// was deleted or replaced: its inode number may now be another file's, so it is skipped.
std::string input_matching(const struct stat& st) {
  const std::lock_guard<std::mutex> lock(inputs_mutex());
  for (const InputFile& f : inputs()) {
    if (f.dev != st.st_dev || f.ino != st.st_ino) continue;
    struct stat now;
    if (::stat(f.path.c_str(), &now) == 0 && now.st_dev == f.dev && now.st_ino == f.ino) return f.path;
  }
  return {};
}

const char* kind_of(mode_t mode) {
  if (S_ISLNK(mode)) return "a symbolic link";
  if (S_ISDIR(mode)) return "a directory";
  if (S_ISCHR(mode)) return "a character device";
  if (S_ISBLK(mode)) return "a block device";
  if (S_ISFIFO(mode)) return "a fifo";
  if (S_ISSOCK(mode)) return "a socket";
  if (S_ISREG(mode)) return "a regular file";
  return "not a regular file";
}

// ---- Names and folders ----------------------------------------------------------------------

/// Six random letters or digits: unique names of temporaries (O_EXCL settles collisions).
std::string random_suffix() {
  static constexpr char kAlphabet[] = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789";
  thread_local std::mt19937_64 engine{(static_cast<std::uint64_t>(std::random_device{}()) << 32) ^
                                      static_cast<std::uint64_t>(::getpid())};
  std::string s(6, 'x');
  for (char& c : s) c = kAlphabet[engine() % (sizeof kAlphabet - 1)];
  return s;
}

/// `<folder of path>/<name of path>.afckf-tmp-XXXXXX`, the name shortened to fit NAME_MAX.
std::string temporary_beside(const fs::path& path) {
  std::string name = path.filename().string();
  constexpr std::size_t kKeep = NAME_MAX - 32;
  if (name.size() > kKeep) name.resize(kKeep);
  return (path.parent_path() / (name + ".afckf-tmp-" + random_suffix())).string();
}

std::string folder_of(const std::string& path) {
  const fs::path parent = fs::path(path).parent_path();
  return parent.empty() ? std::string(".") : parent.string();
}

void create_parent_folders(const std::string& path) {
  const fs::path parent = fs::path(path).parent_path();
  if (parent.empty()) return;
  std::error_code ec;
  fs::create_directories(parent, ec);
  if (ec) throw std::runtime_error(path + ": cannot create the folder " + parent.string() + ": " + ec.message());
}

/// fsync of `path` opened with `open_flags`; `what` names it in the error ("its folder X").
/// EINVAL: the file system cannot sync that kind of file, which is no failure of ours.
void sync_path(const std::string& path, int open_flags, const std::string& what, const std::string& target) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC | open_flags);
  if (fd < 0) fail(target + ": cannot open " + what + " to sync it", errno);
  const int rc = ::fsync(fd);
  const int err = errno;
  ::close(fd);
  if (rc != 0 && err != EINVAL) fail(target + ": cannot sync " + what, err);
}

/// fsync of a folder, so that a rename in it survives a crash.
void sync_folder(const std::string& folder, const std::string& target) {
  sync_path(folder, O_DIRECTORY, "its folder " + folder, target);
}

void sync_file(const std::string& path, const std::string& target) { sync_path(path, O_NOFOLLOW, path, target); }

/// Renames `staged` onto `target` after the checks. When the target was absent at the check,
/// RENAME_NOREPLACE keeps a file that appeared since (a planted link) from being replaced.
void rename_checked(const std::string& staged, const std::string& target) {
  for (int attempt = 0; attempt < 3; ++attempt) {
    check_output_file(target);
    struct stat st;
    const bool absent = ::lstat(target.c_str(), &st) != 0 && errno == ENOENT;
    if (absent) {
      if (rename_with_flags(staged.c_str(), target.c_str(), RENAME_NOREPLACE) == 0) return;
      if (errno == EEXIST) continue;  // something appeared: check it again
      if (!flag_unsupported(errno)) fail(target + ": cannot rename the temporary file into place", errno);
    }
    if (::rename(staged.c_str(), target.c_str()) != 0)
      fail(target + ": cannot rename the temporary file into place", errno);
    return;
  }
  throw std::runtime_error(target + ": keeps appearing while it is being written; not replaced");
}

}  // namespace

const char* file_kind(mode_t mode) { return kind_of(mode); }

// ---- Inputs ------------------------------------------------------------------------------------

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
  return input_matching(st);
}

// ---- Files ---------------------------------------------------------------------------------------

namespace {

/// lstat of `path` into `st`: false when nothing is there, a failure for any other error.
bool entry_at(const std::string& path, struct stat& st) {
  if (::lstat(path.c_str(), &st) == 0) return true;
  if (errno != ENOENT) fail(path + ": cannot check what is there", errno);
  return false;
}

}  // namespace

void check_output_file(const std::string& path) {
  struct stat st;
  if (!entry_at(path, st)) return;
  if (!S_ISREG(st.st_mode))
    throw std::runtime_error("refusing to write " + path + ": it is " + kind_of(st.st_mode) + ", not a regular file");
  const std::string input = input_matching(st);
  if (!input.empty())
    throw std::runtime_error("refusing to write over " + path + ": it is an input of this run" +
                             (input == path ? std::string() : " (read as " + input + ")"));
}

void move_file_into_place(const std::string& staged, const std::string& target) {
  sync_file(staged, target);
  rename_checked(staged, target);
  sync_folder(folder_of(target), target);
}

void write_file_atomic(const std::string& path, const std::string& text) {
  if (path.empty() || path.back() == '/') throw std::runtime_error("'" + path + "': not a file name");
  create_parent_folders(path);
  check_output_file(path);  // before the temporary: a refused target leaves nothing behind

  std::string tmp = temporary_beside(path);
  Registration registration(tmp, kFile);
  int fd = -1;
  for (int attempt = 0; fd < 0; ++attempt) {
    // O_EXCL | O_NOFOLLOW: never an existing file or a planted link. Mode 0666: the kernel
    // applies the umask (and a default ACL) as for any new file.
    fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_NOFOLLOW | O_CLOEXEC, 0666);
    if (fd >= 0) break;
    if (errno != EEXIST || attempt >= 100) fail(path + ": cannot create a temporary file in " + folder_of(path), errno);
    tmp = temporary_beside(path);
    registration.repoint(tmp);
  }
  auto abandon = [&](const std::string& what, int err) {
    if (fd >= 0) ::close(fd);
    ::unlink(tmp.c_str());
    fail(path + ": " + what, err);
  };
  for (std::size_t done = 0; done < text.size();) {
    const std::size_t chunk = std::min<std::size_t>(text.size() - done, std::size_t{1} << 30);
    const ssize_t n = ::write(fd, text.data() + done, chunk);
    if (n < 0) {
      if (errno == EINTR) continue;
      abandon("write failed", errno);
    }
    done += static_cast<std::size_t>(n);
  }
  if (::fsync(fd) != 0 && errno != EINVAL) abandon("write failed (fsync)", errno);
  const int rc = ::close(fd);
  fd = -1;
  if (rc != 0 && errno != EINTR) abandon("write failed (close)", errno);
  try {
    rename_checked(tmp, path);
  } catch (...) {
    ::unlink(tmp.c_str());
    throw;
  }
  sync_folder(folder_of(path), path);
}

// ---- Signals --------------------------------------------------------------------------------------

void install_output_cleanup_handlers() {
  static std::once_flag once;
  std::call_once(once, [] {
    struct sigaction action {};
    action.sa_handler = remove_temporaries_and_reraise;
    sigemptyset(&action.sa_mask);
    // One cleanup at a time per thread: the other two signals wait until it is done.
    for (int s : {SIGINT, SIGTERM, SIGHUP}) sigaddset(&action.sa_mask, s);
    for (int s : {SIGINT, SIGTERM, SIGHUP}) {
      struct sigaction old {};
      if (::sigaction(s, nullptr, &old) == 0 && old.sa_handler == SIG_IGN) continue;
      ::sigaction(s, &action, nullptr);
    }
  });
}

std::size_t registered_temporaries() {
  std::size_t n = 0;
  for (const auto& s : g_slot_state) {
    const int state = s.load(std::memory_order_acquire);
    n += state == kFile || state == kTree;
  }
  return n;
}

// ---- Folders --------------------------------------------------------------------------------------

StagingDirectory::StagingDirectory(const std::string& beside) {
  create_parent_folders(beside);
  path_ = temporary_beside(beside);
  slot_ = claim_slot(path_, kTree);
  for (int attempt = 0;; ++attempt) {
    // Mode 0777: the umask applies, as for any new folder (mkdtemp would give 0700).
    if (::mkdir(path_.c_str(), 0777) == 0) return;
    const int err = errno;
    if (err != EEXIST || attempt >= 100) {
      release_slot(slot_);
      fail(beside + ": cannot create a staging folder in " + folder_of(beside), err);
    }
    path_ = temporary_beside(beside);
    rename_slot(slot_, path_, kTree);
  }
}

StagingDirectory::~StagingDirectory() {
  if (!released_) {
    std::error_code ec;
    fs::remove_all(path_, ec);
  }
  release_slot(slot_);
}

std::string StagingDirectory::file(const std::string& name) const { return (fs::path(path_) / name).string(); }

void StagingDirectory::release() { released_ = true; }

void make_output_folder(const std::string& dir) {
  struct stat st;
  if (entry_at(dir, st)) {
    if (!S_ISDIR(st.st_mode))
      throw std::runtime_error("refusing to write into " + dir + ": it is " + kind_of(st.st_mode) +
                               ", not a directory");
    return;
  }
  create_parent_folders(dir);
  // Mode 0777: the umask applies, as for any new folder.
  if (::mkdir(dir.c_str(), 0777) != 0 && errno != EEXIST) fail(dir + ": cannot create the folder", errno);
}

void check_output_directory(const std::string& dir) {
  struct stat st;
  if (!entry_at(dir, st)) return;
  if (!S_ISDIR(st.st_mode))
    throw std::runtime_error("refusing to replace " + dir + ": it is " + kind_of(st.st_mode) + ", not a directory");
  std::error_code ec;
  if (fs::directory_iterator(dir, ec) == fs::directory_iterator()) {
    if (ec) throw std::runtime_error(dir + ": cannot list it: " + ec.message());
    return;  // empty
  }
  struct stat marker;
  const std::string marker_path = (fs::path(dir) / kOutputMarker).string();
  if (::lstat(marker_path.c_str(), &marker) != 0 || !S_ISREG(marker.st_mode))
    throw std::runtime_error("refusing to replace " + dir +
                             ": it is not empty and was not written by afckf (it has no " + kOutputMarker + ")");
  // Replacing the folder removes what it holds: no input of this run may be in it.
  for (fs::recursive_directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec)) {
    struct stat entry;
    if (::lstat(it->path().c_str(), &entry) != 0 || !S_ISREG(entry.st_mode)) continue;
    if (const std::string input = input_matching(entry); !input.empty())
      throw std::runtime_error("refusing to replace " + dir + ": it holds " + it->path().string() +
                               ", an input of this run" +
                               (input == it->path().string() ? std::string() : " (read as " + input + ")"));
  }
  if (ec) throw std::runtime_error(dir + ": cannot list it: " + ec.message());
}

namespace {

/// `target` without trailing separators, refused early when it cannot be replaced.
std::string checked_directory_target(const std::string& target) {
  std::string t = target;
  while (t.size() > 1 && t.back() == '/') t.pop_back();
  const std::string name = fs::path(t).filename().string();
  // A folder is replaced by renaming: ".", ".." and "/" have no name in a parent to rename.
  if (t.empty() || name.empty() || name == "." || name == ".." || t == "/")
    throw std::runtime_error("'" + target + "': not usable as an output folder (name it by its path)");
  check_output_directory(t);
  return t;
}

void sync_tree(const std::string& dir, const std::string& target) {
  std::error_code ec;
  for (fs::recursive_directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec)) {
    if (it->is_symlink(ec)) continue;
    if (it->is_directory(ec)) sync_folder(it->path().string(), target);
    else if (it->is_regular_file(ec)) sync_file(it->path().string(), target);
  }
  if (ec) throw std::runtime_error(target + ": cannot list the staging folder " + dir + ": " + ec.message());
  sync_folder(dir, target);
}

}  // namespace

OutputDirectory::OutputDirectory(const std::string& target)
    : target_(checked_directory_target(target)), staging_(target_) {
  write_file_atomic(staging_.file(kOutputMarker),
                    "This folder was written by afckf. A later afckf run that writes its output here replaces the "
                    "whole folder.\n");
}

void OutputDirectory::commit() {
  if (committed_) throw std::logic_error(target_ + ": output folder committed twice");
  sync_tree(staging_.path(), target_);
  const std::string& staged = staging_.path();
  std::string old;  // where the previous tree is after the swap, to be removed
  for (int attempt = 0;; ++attempt) {
    check_output_directory(target_);
    struct stat st;
    if (::lstat(target_.c_str(), &st) != 0 && errno == ENOENT) {
      if (rename_with_flags(staged.c_str(), target_.c_str(), RENAME_NOREPLACE) == 0) break;
      const int err = errno;
      if ((err == EEXIST || err == ENOTEMPTY) && attempt < 3) continue;  // appeared meanwhile: check it
      if (!flag_unsupported(err)) fail(target_ + ": cannot move the staging folder " + staged + " into place", err);
      if (::rename(staged.c_str(), target_.c_str()) != 0)
        fail(target_ + ": cannot move the staging folder " + staged + " into place", errno);
      break;
    }
    if (rename_with_flags(staged.c_str(), target_.c_str(), RENAME_EXCHANGE) == 0) {
      old = staged;  // the swap left the previous tree under the staging name
      break;
    }
    const int err = errno;
    if (!flag_unsupported(err)) fail(target_ + ": cannot swap the staging folder " + staged + " into place", err);
    // No atomic swap on this file system: move the old tree aside, then the new one in.
    // A crash between the two leaves the old tree under the aside name, never deleted
    // (it is registered nowhere, so a signal does not remove it either).
    std::string aside;
    for (int n = 0; n < 100 && aside.empty(); ++n) {
      std::string name = temporary_beside(target_ + ".afckf-old");
      struct stat none;
      if (::lstat(name.c_str(), &none) != 0 && errno == ENOENT) aside = std::move(name);
    }
    if (aside.empty()) throw std::runtime_error(target_ + ": no free name to move the old folder aside");
    if (::rename(target_.c_str(), aside.c_str()) != 0) fail(target_ + ": cannot move the old folder aside", errno);
    if (::rename(staged.c_str(), target_.c_str()) != 0) {
      const int e = errno;
      ::rename(aside.c_str(), target_.c_str());
      fail(target_ + ": cannot move the staging folder " + staged + " into place", e);
    }
    old = aside;
    break;
  }
  committed_ = true;
  staging_.release();
  sync_folder(folder_of(target_), target_);
  if (!old.empty()) {
    std::error_code ec;
    fs::remove_all(old, ec);
    if (ec)
      throw std::runtime_error(target_ + ": written, but its previous contents, moved to " + old +
                               ", could not be removed: " + ec.message());
  }
}

}  // namespace afckf
