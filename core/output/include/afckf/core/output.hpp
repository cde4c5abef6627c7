#pragma once
// Output files that never clobber, never half-write and never succeed silently (docs/cli.md,
// "Output files"). Every file goes through write_file_atomic or move_file_into_place;
// a command that writes several files stages them in an OutputDirectory and commits them as
// a whole. Failures throw afckf::Error naming the path and the system's reason.
//
// - A target that exists and is not a regular file (symbolic link, directory, device, fifo,
//   socket) is refused, never replaced; a symbolic link in the last component is not followed.
// - A target that is an input of this run (note_input, inputs.hpp; hard links included) is refused, once
//   the program has called track_inputs() (the CLI's main does; a library user may well
//   rewrite a file it has read).
// - Temporaries are unique names beside the target, removed on failure and, once the CLI has
//   called install_output_cleanup_handlers(), on SIGINT, SIGTERM and SIGHUP.
//
// This is afckf::output (core/output/, the library afckf_output), not afckf::core: the
// command line's machinery (renameat2, signal handlers, folder listings with getdents64)
// stays out of every program that only links a filter. The record of inputs that it checks
// is core's (inputs.hpp), since core's readers fill it.

#include <sys/types.h>

#include <cstddef>
#include <string>
#include <vector>

#include "afckf/core/calibration.hpp"
#include "afckf/core/inputs.hpp"
#include "afckf/core/types.hpp"

namespace afckf {

/// Writes `text` to `path` atomically: a unique temporary beside it (O_EXCL, never through a
/// link), written, synced and renamed into place, then the folder synced, so that readers
/// never see a half-written file. Creates missing parent folders. Refuses a `path` that is
/// not a regular file or is an input of this run (above). Throws afckf::Error
/// naming the path and the system's reason on failure, after removing the temporary.
void write_file_atomic(const std::string& path, const std::string& text);

/// Writes a trial as the project's CSV (format_csv_trial, io.hpp, which says what it
/// throws) through write_file_atomic.
void write_csv_trial(const Trial& trial, const std::string& path);
/// Writes estimates: t, q_w, q_x, q_y, q_z, roll_deg, pitch_deg, yaw_deg. Throws
/// std::invalid_argument when there are not as many times as estimates.
void write_estimates_csv(const std::vector<double>& t, const std::vector<Quat>& estimates, const std::string& path);
/// Writes a calibration as format_calibration_ini (calibration.hpp) gives it.
void write_calibration_ini(const Calibration& calibration, const std::string& path,
                           const std::string& header_comment = "");

/// Throws afckf::Error when a file may not be written at `path`: it exists and is not a
/// regular file, or it is an input of this run. Lets a command refuse before a long job.
void check_output_file(const std::string& path);

/// Moves the complete file `staged` to `target` with write_file_atomic's checks: syncs it,
/// refuses as check_output_file does, renames (same file system), syncs the folder. On
/// failure `staged` is left for its owner to remove.
void move_file_into_place(const std::string& staged, const std::string& target);

/// SIGINT, SIGTERM and SIGHUP handlers that remove every registered temporary file and
/// staging folder and then re-raise the signal with its default action (so the exit status
/// says which signal ended the run). A signal ignored at start (nohup, `&` in a script) stays
/// ignored. SIGXFSZ (a file-size limit reached) is ignored, so that the write fails with
/// EFBIG and is reported like a full disk. Installed once by a program's main, never
/// implicitly by the library.
void install_output_cleanup_handlers();

/// Temporaries registered for removal on a signal at this moment (tests).
std::size_t registered_temporaries();

/// A fresh folder `<beside>.afckf-tmp-XXXXXX` in `beside`'s parent folder (created when
/// missing), mode 0777 & ~umask, registered for removal on a signal. The destructor removes
/// it with everything in it unless release() was called. It holds an owner marker
/// `.afckf-staging` (pid, process start time, boot and host, locked while this object
/// lives); the constructor removes the staging folders for the same `beside` that runs
/// killed by SIGKILL left: only folders of this name pattern and of this user whose marker
/// names a process that is gone and whose lock nobody holds.
class StagingDirectory {
 public:
  explicit StagingDirectory(const std::string& beside);
  ~StagingDirectory();
  StagingDirectory(const StagingDirectory&) = delete;
  StagingDirectory& operator=(const StagingDirectory&) = delete;

  const std::string& path() const { return path_; }
  /// `path()/name`.
  std::string file(const std::string& name) const;
  /// From now on the folder at path() is not ours to remove (it was moved into place).
  void release();
  /// Removes the owner marker, before the folder is moved into place as an output (the
  /// lock stays held until destruction; a folder without marker is never taken for stale).
  void remove_owner_marker();

 private:
  std::string path_;
  std::size_t slot_;
  int owner_fd_ = -1;
  bool released_ = false;
};

/// The output folder of a command that writes several files. The files are written into a
/// staging folder beside `target` (path(), file()); commit() puts them in place at once:
/// renamed into place when `target` is absent, else swapped with it atomically
/// (renameat2 RENAME_EXCHANGE) and the old tree removed. An existing `target` is replaced
/// only when it is an empty folder or one afckf wrote (it holds kOutputMarker) and holds no
/// input of this run; a symbolic link or anything but a folder is refused. The constructor
/// refuses what it can already see, so a long job fails at its start; commit() checks again.
/// Without commit() the destructor removes the staging folder and leaves `target` as it was.
class OutputDirectory {
 public:
  explicit OutputDirectory(const std::string& target);

  const std::string& target() const { return target_; }
  /// Where the files go until commit().
  const std::string& path() const { return staging_.path(); }
  std::string file(const std::string& name) const { return staging_.file(name); }
  void commit();

 private:
  std::string target_;
  StagingDirectory staging_;
  bool committed_ = false;
};

/// The file in every folder an OutputDirectory writes: what lets a later run replace it.
inline constexpr const char* kOutputMarker = ".afckf-output";

/// Creates the folder `dir`, and missing parents, for a command that writes into it directly
/// instead of through an OutputDirectory (afckf sweep, which must survive an interruption).
/// An existing folder is left as it is; a link or anything else that is not a folder is
/// refused. Throws afckf::Error naming `dir` and the system's reason.
void make_output_folder(const std::string& dir);

/// Throws afckf::Error unless `dir` may be replaced by an OutputDirectory: absent, an
/// empty folder, or a folder holding kOutputMarker and no input of this run.
void check_output_directory(const std::string& dir);

}  // namespace afckf
