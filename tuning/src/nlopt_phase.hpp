#pragma once
// The NLopt side of the tuner (private to tuning/): algorithm names and phase set-up.

#include <nlopt.hpp>

#include <optional>
#include <string>

namespace afckf::tuning::detail {

struct AlgorithmChoice {
  std::optional<nlopt::algorithm> global;
  std::optional<nlopt::algorithm> local;
};

/// "GLOBAL+LOCAL", "GLOBAL" or "LOCAL" (see tuner.hpp); throws afckf::Error listing them.
AlgorithmChoice parse_algorithm(const std::string& text);

/// How an NLopt run ended, for the report.
std::string nlopt_result_name(nlopt::result r);

/// An optimiser over the unit box [0, 1]^n with an evaluation and a time budget.
nlopt::opt make_optimizer(nlopt::algorithm algorithm, unsigned n, int max_evals, double max_time_s);

}  // namespace afckf::tuning::detail
