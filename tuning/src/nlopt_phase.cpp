#include "nlopt_phase.hpp"

#include <vector>

#include "afckf/core/error.hpp"

namespace afckf::tuning::detail {

namespace {

std::optional<nlopt::algorithm> global_of(const std::string& s) {
  if (s == "direct") return nlopt::GN_DIRECT_L;
  if (s == "crs2") return nlopt::GN_CRS2_LM;
  if (s == "mlsl") return nlopt::G_MLSL_LDS;
  return std::nullopt;
}

std::optional<nlopt::algorithm> local_of(const std::string& s) {
  if (s == "bobyqa") return nlopt::LN_BOBYQA;
  if (s == "sbplx") return nlopt::LN_SBPLX;
  return std::nullopt;
}

}  // namespace

AlgorithmChoice parse_algorithm(const std::string& text) {
  const std::string valid =
      "valid: GLOBAL+LOCAL, GLOBAL or LOCAL with GLOBAL in {direct, crs2, mlsl} and LOCAL in {bobyqa, sbplx}";
  AlgorithmChoice c;
  const auto plus = text.find('+');
  if (plus == std::string::npos) {
    c.global = global_of(text);
    c.local = local_of(text);
    if (!c.global && !c.local) throw Error("unknown algorithm '" + text + "'; " + valid);
    return c;
  }
  c.global = global_of(text.substr(0, plus));
  c.local = local_of(text.substr(plus + 1));
  if (!c.global || !c.local) throw Error("unknown algorithm '" + text + "'; " + valid);
  return c;
}

std::string nlopt_result_name(nlopt::result r) {
  switch (r) {
    case nlopt::SUCCESS: return "success";
    case nlopt::STOPVAL_REACHED: return "stopval reached";
    case nlopt::FTOL_REACHED: return "ftol reached (converged)";
    case nlopt::XTOL_REACHED: return "xtol reached (converged)";
    case nlopt::MAXEVAL_REACHED: return "evaluation budget of the phase reached";
    case nlopt::MAXTIME_REACHED: return "time budget of the phase reached";
    case nlopt::FAILURE: return "failure";
    case nlopt::INVALID_ARGS: return "invalid arguments";
    case nlopt::OUT_OF_MEMORY: return "out of memory";
    case nlopt::ROUNDOFF_LIMITED: return "roundoff limited";
    case nlopt::FORCED_STOP: return "forced stop";
    default: return "nlopt result " + std::to_string(static_cast<int>(r));
  }
}

nlopt::opt make_optimizer(nlopt::algorithm algorithm, unsigned n, int max_evals, double max_time_s) {
  nlopt::opt opt(algorithm, n);
  opt.set_lower_bounds(std::vector<double>(n, 0.0));
  opt.set_upper_bounds(std::vector<double>(n, 1.0));
  if (max_evals > 0) opt.set_maxeval(max_evals);
  if (max_time_s > 0.0) opt.set_maxtime(max_time_s);
  return opt;
}

}  // namespace afckf::tuning::detail
