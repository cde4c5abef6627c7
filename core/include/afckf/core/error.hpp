#pragma once
// The error convention, the same in every part (docs/cli.md, "Errors"):
//
// - An options or parameter struct has `std::string validate() const`: empty when valid,
//   otherwise one message that names the offending field and says what is allowed.
// - A function that cannot do its job because of what it was given (a file, a parameter,
//   an option, too little data) throws afckf::Error, or InputError for the contents of an
//   input file, with a message that names the source ("file:line: column 'x': ..." or
//   "filter.parameter = value ...") so that the command line can print it as it is.
// - A broken invariant of the program itself (a filter registered twice) is
//   std::logic_error: a bug, not a user's mistake.

#include <stdexcept>

namespace afckf {

/// What the user gave cannot be used; the message says what and where.
class Error : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// The contents of an input file are malformed; the message names file, line and field.
class InputError : public Error {
 public:
  using Error::Error;
};

}  // namespace afckf
