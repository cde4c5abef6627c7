// afckf: the command line of the framework. One subcommand per file (commands.hpp).
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <exception>
#include <iostream>
#include <streambuf>
#include <string>

#include "afckf/core/output.hpp"
#include "common/commands.hpp"
#include "common/run_info.hpp"
#include "common/usage_error.hpp"

namespace {

/// std::cout's buffer: write(2) with the first failure's errno kept, so that a full disk or
/// a closed pipe is reported at exit with its cause (stdio would only keep an error flag).
class CheckedStdout : public std::streambuf {
 public:
  CheckedStdout() { setp(buffer_, buffer_ + sizeof buffer_); }
  /// errno of the first failed write, 0 when none failed.
  int error() const { return error_; }

 protected:
  int_type overflow(int_type c) override {
    if (drain() != 0) return traits_type::eof();
    if (!traits_type::eq_int_type(c, traits_type::eof())) {
      *pptr() = traits_type::to_char_type(c);
      pbump(1);
    }
    return traits_type::not_eof(c);
  }
  int sync() override { return drain(); }

 private:
  int drain() {
    const char* p = pbase();
    while (p < pptr() && error_ == 0) {
      const ssize_t n = ::write(STDOUT_FILENO, p, static_cast<std::size_t>(pptr() - p));
      if (n < 0 && errno == EINTR) continue;
      if (n < 0) error_ = errno;
      else p += n;
    }
    setp(buffer_, buffer_ + sizeof buffer_);  // after a failure the rest is dropped
    return error_ == 0 ? 0 : -1;
  }

  char buffer_[1 << 14];
  int error_ = 0;
};

/// Exit status `code`, or 1 when standard output could not be written (reported as `who`).
int finish_stdout(CheckedStdout& out, const char* who, int code) {
  std::cout.flush();
  if (out.error() == 0) return code;
  std::cerr << who << ": error: writing standard output: " << std::strerror(out.error()) << "\n";
  return 1;
}

struct Subcommand {
  const char* name;
  int (*run)(int, char**);
  const char* summary;
};

constexpr Subcommand kSubcommands[] = {
    {"filters", afckf::cli::cmd_filters, "list registered filters with their parameters"},
    {"eval", afckf::cli::cmd_eval, "run filters on trials and print error metrics"},
    {"identify", afckf::cli::cmd_identify, "calibration and centrifugal constants from data (Ceres)"},
    {"tune", afckf::cli::cmd_tune, "tune filter parameters against ground truth (NLopt)"},
    {"paper", afckf::cli::cmd_paper, "the paper's Tables I-V and Figures 2-7 on simulated flights"},
    {"broad", afckf::cli::cmd_broad, "every filter on the BROAD trials of a folder, per trial and per group"},
    {"ablate", afckf::cli::cmd_ablate, "a filter with each part and extension switched off: what each buys where"},
    {"sweep", afckf::cli::cmd_sweep, "failure maps: filters over a grid of simulated sensor errors and flights"},
    {"merge", afckf::cli::cmd_merge, "join the shards of a sweep (sweep --shard K/N) into its full report"},
    {"plot", afckf::cli::cmd_plot, "render a trace of 'eval --trace' (errors and a filter's signals) with gnuplot"},
    {"simulate", afckf::cli::cmd_simulate, "simulate a Bebop 2 flight (healthy or one rotor lost) with MARG sensors"},
};

void print_usage(std::ostream& os) {
  os << "afckf — attitude estimation with MARG sensors (AFCKF and baselines)\n\n"
        "usage: afckf <command> [options]   (afckf <command> --help for its options)\n"
        "       afckf --version               (version, commit and build type)\n\n"
        "commands:\n";
  for (const auto& c : kSubcommands) {
    os << "  " << c.name << std::string(12 - std::strlen(c.name), ' ') << c.summary << "\n";
  }
  os << "\n" << afckf::cli::kExitCodesHelp;
}

}  // namespace

int main(int argc, char** argv) {
  // Never destroyed: std::cout is flushed once more after main returns.
  static CheckedStdout& checked_stdout = *new CheckedStdout;
  std::cout.rdbuf(&checked_stdout);
  if (::isatty(STDOUT_FILENO)) std::cout << std::unitbuf;  // a person watching sees each line
  // A run killed by Ctrl-C, kill or a closed terminal leaves no temporary behind.
  afckf::install_output_cleanup_handlers();
  afckf::track_inputs();  // no output of this run replaces a file it reads
  if (argc < 2 || std::strcmp(argv[1], "--help") == 0 || std::strcmp(argv[1], "-h") == 0) {
    print_usage(argc < 2 ? std::cerr : std::cout);
    return finish_stdout(checked_stdout, "afckf", argc < 2 ? 2 : 0);
  }
  if (std::strcmp(argv[1], "--version") == 0) {
    // What a results folder's README records too (run_info.hpp), for a bug report or a paper's
    // methods section: the release, the source commit the binary was built from, the build type.
    std::cout << "afckf " << afckf::cli::afckf_version() << " (commit " << afckf::cli::source_commit() << ", "
              << afckf::cli::build_type() << " build)\n";
    return finish_stdout(checked_stdout, "afckf", 0);
  }
  for (const auto& c : kSubcommands) {
    if (std::strcmp(argv[1], c.name) == 0) {
      const std::string who = std::string("afckf ") + c.name;
      int code;
      try {
        code = c.run(argc - 1, argv + 1);
      } catch (const afckf::cli::UsageError& e) {
        // The command line never started a run: exit 2, with where to read how it goes.
        std::cerr << who << ": error: " << e.what() << " (see " << who << " --help)\n";
        code = 2;
      } catch (const std::exception& e) {
        std::cerr << who << ": error: " << e.what() << "\n";
        code = 1;
      }
      return finish_stdout(checked_stdout, who.c_str(), code);
    }
  }
  std::cerr << "afckf: unknown command '" << argv[1] << "'\n\n";
  print_usage(std::cerr);
  return 2;
}
