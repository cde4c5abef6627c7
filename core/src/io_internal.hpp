#pragma once
#include <array>
#include <cstddef>
#include <fstream>
#include <istream>
#include <string>
#include <string_view>
#include <vector>

#include "afckf/core/types.hpp"

namespace afckf::detail {

/// A file opened for reading, or an InputError naming it (missing, unreadable, a directory).
class InputFile {
 public:
  /// `note_as_input`: note_input(path) once opened (the default; not for a command's own
  /// state, such as a sweep's units, which it reads back and may rewrite).
  /// A path that is not a regular file (a directory, a FIFO, a device, a socket) is an
  /// InputError before anything is read: a directory read as an empty file, and a FIFO
  /// without a writer blocked the reader for ever.
  explicit InputFile(const std::string& path, bool note_as_input = true);
  ~InputFile();
  InputFile(const InputFile&) = delete;
  InputFile& operator=(const InputFile&) = delete;
  std::istream& stream() { return in_; }

 private:
  int fd_ = -1;  // the file checked, held open so that the stream reads that file itself
  std::ifstream in_;
};

/// The lines of a stream or a text, one at a time, with the line ending ("\n" or "\r\n")
/// and a leading UTF-8 byte order mark removed. Memory stays bounded by the longest line:
/// a line longer than kMaxLineBytes (binary garbage, a runaway field) is an InputError
/// "<where>:<line>: ..." before it is held whole, and so is a read error.
class LineReader {
 public:
  static constexpr std::size_t kMaxLineBytes = std::size_t{1} << 20;

  LineReader(std::istream& in, const std::string& where);
  LineReader(std::string_view text, const std::string& where);

  /// The next line in `line` (valid until the next call), or false at the end.
  bool next(std::string_view& line);
  /// 1-based number of the line `next` returned last.
  std::size_t line_number() const { return line_number_; }

 private:
  bool refill();
  [[noreturn]] void too_long() const;

  std::istream* in_ = nullptr;
  std::string_view text_;  ///< unread part of the text (text mode) or of chunk_ (stream mode)
  std::array<char, 1 << 16> chunk_{};
  std::string pending_;  ///< a line that spans chunks
  const std::string& where_;
  std::size_t line_number_ = 0;
  bool eof_ = false;
};

/// The median of the steps between successive time stamps of `samples` (at least two): the
/// rate a recording was taken at, whatever a few dropped or late samples do to the mean.
double median_time_step_s(const std::vector<MargSample>& samples);

}  // namespace afckf::detail
