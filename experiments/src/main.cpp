// afckf: the command line of the framework. One subcommand per file (commands.hpp).
#include <cstring>
#include <exception>
#include <iostream>
#include <string>

#include "commands.hpp"

namespace {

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
    {"plot", afckf::cli::cmd_plot, "render a trace of 'eval --trace' (errors and a filter's signals) with gnuplot"},
    {"simulate", afckf::cli::cmd_simulate, "simulate a Bebop 2 flight (healthy or one rotor lost) with MARG sensors"},
};

void print_usage(std::ostream& os) {
  os << "afckf — attitude estimation with MARG sensors (AFCKF and baselines)\n\n"
        "usage: afckf <command> [options]   (afckf <command> --help for its options)\n\n"
        "commands:\n";
  for (const auto& c : kSubcommands) {
    os << "  " << c.name << std::string(12 - std::strlen(c.name), ' ') << c.summary << "\n";
  }
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2 || std::strcmp(argv[1], "--help") == 0 || std::strcmp(argv[1], "-h") == 0) {
    print_usage(argc < 2 ? std::cerr : std::cout);
    return argc < 2 ? 2 : 0;
  }
  for (const auto& c : kSubcommands) {
    if (std::strcmp(argv[1], c.name) == 0) {
      try {
        return c.run(argc - 1, argv + 1);
      } catch (const std::exception& e) {
        std::cerr << "afckf " << c.name << ": error: " << e.what() << "\n";
        return 1;
      }
    }
  }
  std::cerr << "afckf: unknown command '" << argv[1] << "'\n\n";
  print_usage(std::cerr);
  return 2;
}
