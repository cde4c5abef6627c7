#pragma once
// The inputs of this run, and what a file is: what core's readers need to know about files.
// The readers (read_file, read_csv_trial, afckf::io's read_trial) note every file they read;
// the checked writers of afckf::output (output.hpp) refuse to replace one. The record is
// kept here, beside the readers, so that a program linking core alone reads as the command
// line does; no output is written from core.

#include <sys/stat.h>
#include <sys/types.h>

#include <string>

namespace afckf {

/// From now on note_input records inputs and no output may replace one: what makes a
/// program's process one "run". Called once by the CLI's main, never implicitly.
void track_inputs();
/// Stops recording and forgets every noted input (tests).
void stop_tracking_inputs();

/// Records that this run reads `path` (by device and inode: hard links are the same file),
/// so that no output replaces it; nothing without track_inputs(). The readers call it
/// (read_file, read_trial); a file that cannot be stat'ed is ignored (reading it fails
/// anyway). Thread-safe.
void note_input(const std::string& path);
/// The input noted under the file `path` now is, or "" when it is none. A noted input whose
/// path no longer leads to the same inode (deleted or replaced since) no longer counts: its
/// inode number may have been reused by another file.
std::string noted_input_at(const std::string& path);
/// The noted input that the file `st` describes (its device and inode), or "" (as
/// noted_input_at, for a caller that has stat'ed the file already).
std::string noted_input_matching(const struct stat& st);

/// What a stat mode is, as messages say it: "a directory", "a fifo", "a character device",
/// "a regular file"... For readers that refuse anything but a regular file.
const char* file_kind(mode_t mode);

}  // namespace afckf
