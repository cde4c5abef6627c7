#pragma once
// The two kinds of failure of a command, told apart by the exit code (main.cpp):
//   2  a usage error (UsageError): the command line itself cannot be used as given;
//   1  a data or run error (afckf::Error, InputError, a failed write): a file cannot be read
//      or is malformed, a filter refuses a trial, a disk write fails.
// A script can then retry or report a run that failed on its data, and fix a command line
// that never started.
#include <string>
#include <utility>

#include "afckf/core/error.hpp"

namespace afckf::cli {

/// The command line cannot be used: an unknown option or command, a required option or
/// positional argument missing, an option value that does not parse or is outside its
/// documented range or choices, options that conflict, an empty option value. main()
/// prints "afckf CMD: error: MESSAGE (see afckf CMD --help)" and exits with 2.
class UsageError : public Error {
 public:
  using Error::Error;
};

/// `check()`, with an afckf::Error it throws rethrown as a UsageError: for an option's value
/// read by a parser that also reads files (parse_init_mode, the registry's filter names, a
/// parameter assignment), whose error is the command line's when the value came from it.
template <class Check>
decltype(auto) as_usage(Check&& check) {
  try {
    return std::forward<Check>(check)();
  } catch (const UsageError&) {
    throw;
  } catch (const Error& e) {
    throw UsageError(e.what());
  }
}

/// The exit codes, for every command's --help (and afckf --help).
inline constexpr const char* kExitCodesHelp =
    "Exit codes:\n"
    "  0  success\n"
    "  1  a data or run error: a file that cannot be read or is malformed, a trial a filter refuses\n"
    "     where the command cannot go on, a write that fails\n"
    "  2  a usage error: an unknown, missing, empty, conflicting or malformed option, or a value\n"
    "     outside its range or choices: refused before the run starts\n";

}  // namespace afckf::cli
