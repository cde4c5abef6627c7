#include "afckf/tuning/tuner.hpp"

#include <nlopt.hpp>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <cstdlib>
#include <functional>
#include <limits>
#include <mutex>
#include <ostream>
#include <sstream>
#include <stdexcept>
#include <thread>

namespace afckf::tuning {

namespace {

std::string trim(const std::string& s) {
  const auto b = s.find_first_not_of(" \t");
  if (b == std::string::npos) return {};
  const auto e = s.find_last_not_of(" \t");
  return s.substr(b, e - b + 1);
}

/// Whole-string finite double, or nullopt.
std::optional<double> parse_number(const std::string& text) {
  const std::string t = trim(text);
  if (t.empty()) return std::nullopt;
  char* end = nullptr;
  const double v = std::strtod(t.c_str(), &end);
  if (end != t.c_str() + t.size() || !std::isfinite(v)) return std::nullopt;
  return v;
}

std::string join(const std::vector<std::string>& items, const std::string& sep) {
  std::string out;
  for (std::size_t i = 0; i < items.size(); ++i) out += (i ? sep : "") + items[i];
  return out;
}

std::string join_numbers(const std::vector<double>& v) {
  std::vector<std::string> s;
  for (double x : v) s.push_back(format_exact(x));
  return join(s, ",");
}

std::string fixed(double v, int digits) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", digits, v);
  return buf;
}

std::string percent(double fraction) { return fixed(100.0 * fraction, 2) + " %"; }

const ParamSpec* find_spec(const std::vector<ParamSpec>& schema, const std::string& name) {
  for (const auto& s : schema)
    if (s.name == name) return &s;
  return nullptr;
}

std::string valid_names(const std::vector<ParamSpec>& schema) {
  std::vector<std::string> names;
  for (const auto& s : schema) names.push_back(s.name);
  return join(names, ", ");
}

/// "name=value" → (name, value text); throws naming `option`.
std::pair<std::string, std::string> split_assignment(const std::string& entry, const std::string& option,
                                                     const std::string& expected) {
  const auto eq = entry.find('=');
  if (eq == std::string::npos)
    throw std::invalid_argument(option + " '" + entry + "': expected " + expected);
  return {trim(entry.substr(0, eq)), trim(entry.substr(eq + 1))};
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

}  // namespace

// ---------------------------------------------------------------------------------------
// Metric

Metric parse_metric(const std::string& text) {
  if (text == "paper") return Metric::kPaper;
  if (text == "broad-total") return Metric::kBroadTotal;
  if (text == "broad-heading-inclination") return Metric::kBroadHeadingInclination;
  if (text == "inclination") return Metric::kInclination;
  throw std::invalid_argument("unknown metric '" + text +
                              "'; valid: paper, broad-total, broad-heading-inclination, inclination");
}

std::string metric_name(Metric metric) {
  switch (metric) {
    case Metric::kPaper: return "paper";
    case Metric::kBroadTotal: return "broad-total";
    case Metric::kBroadHeadingInclination: return "broad-heading-inclination";
    case Metric::kInclination: return "inclination";
  }
  return "?";
}

std::vector<std::string> metric_components(Metric metric) {
  switch (metric) {
    case Metric::kPaper: return {"roll RMS", "pitch RMS", "yaw RMS"};
    case Metric::kBroadTotal: return {"total RMSE"};
    case Metric::kBroadHeadingInclination: return {"heading RMSE", "inclination RMSE"};
    case Metric::kInclination: return {"inclination RMSE"};
  }
  return {};
}

std::vector<double> default_weights(Metric metric) {
  return std::vector<double>(metric_components(metric).size(), 1.0);
}

std::vector<double> parse_weights(const std::string& text) {
  std::vector<double> out;
  std::stringstream ss(text);
  for (std::string part; std::getline(ss, part, ',');) {
    const auto v = parse_number(part);
    if (!v) throw std::invalid_argument("--weights '" + text + "': '" + part + "' is not a finite number");
    out.push_back(*v);
  }
  if (out.empty()) throw std::invalid_argument("--weights: no weights given");
  return out;
}

double trial_error(const ErrorMetrics& m, Metric metric, const std::vector<double>& w) {
  switch (metric) {
    case Metric::kPaper:
      return w.at(0) * m.euler_rms_deg.roll + w.at(1) * m.euler_rms_deg.pitch + w.at(2) * m.euler_rms_deg.yaw;
    case Metric::kBroadTotal: return w.at(0) * m.total_rmse_deg;
    case Metric::kBroadHeadingInclination:
      return w.at(0) * m.heading_rmse_deg + w.at(1) * m.inclination_rmse_deg;
    case Metric::kInclination: return w.at(0) * m.inclination_rmse_deg;
  }
  return std::numeric_limits<double>::quiet_NaN();
}

double evaluate_trial(const FilterInfo& filter, const ParamSet& params, const Trial& trial, InitMode init,
                      Metric metric, const std::vector<double>& weights) {
  if (!trial.has_truth() || trial.truth.size() != trial.samples.size())
    throw std::invalid_argument(trial.name + ": no ground truth for every sample, cannot compute errors");
  // The same steps as run_filter + compute_metrics, streamed: no estimate vector, and
  // only the sums the metric needs. The arithmetic per sum is that of compute_metrics
  // (same functions, same operations in the same order), so the value is bitwise equal.
  const auto estimator = filter.make(params, trial.sensor);
  estimator->reset(initial_attitude(trial, init));
  const bool need_euler = metric == Metric::kPaper;
  const bool need_total = metric == Metric::kBroadTotal;
  const bool need_heading = metric == Metric::kBroadHeadingInclination;
  const bool need_inclination = metric == Metric::kBroadHeadingInclination || metric == Metric::kInclination;
  double euler_sum_sq[3] = {0, 0, 0};
  double total_sum_sq = 0, heading_sum_sq = 0, inclination_sum_sq = 0;
  std::size_t n = 0;
  for (std::size_t i = 0; i < trial.size(); ++i) {
    estimator->update(trial.samples[i]);
    if (!trial.evaluated(i)) continue;
    const Quat estimate = estimator->attitude();
    if (need_euler) {
      const AxisTriple e = euler_errors(estimate, trial.truth[i]);
      const double deg[3] = {e.roll * kDegPerRad, e.pitch * kDegPerRad, e.yaw * kDegPerRad};
      for (int k = 0; k < 3; ++k) euler_sum_sq[k] += deg[k] * deg[k];
    } else {
      const BroadErrors b = broad_errors(estimate, trial.truth[i]);
      if (need_total) total_sum_sq += b.total * b.total;
      if (need_heading) heading_sum_sq += b.heading * b.heading;
      if (need_inclination) inclination_sum_sq += b.inclination * b.inclination;
    }
    ++n;
  }
  if (n == 0) throw std::invalid_argument(trial.name + ": no samples marked for evaluation");
  const double inv = 1.0 / static_cast<double>(n);
  ErrorMetrics m;
  m.samples = n;
  m.euler_rms_deg = {std::sqrt(euler_sum_sq[0] * inv), std::sqrt(euler_sum_sq[1] * inv),
                     std::sqrt(euler_sum_sq[2] * inv)};
  m.total_rmse_deg = std::sqrt(total_sum_sq * inv) * kDegPerRad;
  m.heading_rmse_deg = std::sqrt(heading_sum_sq * inv) * kDegPerRad;
  m.inclination_rmse_deg = std::sqrt(inclination_sum_sq * inv) * kDegPerRad;
  return trial_error(m, metric, weights);
}

std::vector<double> ObjectiveOptions::effective_weights() const {
  return weights.empty() ? default_weights(metric) : weights;
}

bool ObjectiveOptions::IsValid(std::string* error) const {
  auto fail = [&](const std::string& msg) {
    if (error) *error = msg;
    return false;
  };
  const auto components = metric_components(metric);
  if (!weights.empty()) {
    if (weights.size() != components.size())
      return fail("metric " + metric_name(metric) + " takes " + std::to_string(components.size()) +
                  " weight(s) (" + join(components, ", ") + "), got " + std::to_string(weights.size()));
    bool any_positive = false;
    for (double w : weights) {
      if (!std::isfinite(w) || w < 0.0) return fail("weights must be finite and >= 0, got " + join_numbers(weights));
      any_positive = any_positive || w > 0.0;
    }
    if (!any_positive) return fail("at least one weight must be > 0");
  }
  if (!std::isfinite(invalid_penalty) || invalid_penalty <= 0.0)
    return fail("invalid_penalty must be finite and > 0");
  return true;
}

// ---------------------------------------------------------------------------------------
// Objective with a persistent pool of worker threads

struct Objective::Pool {
  explicit Pool(unsigned workers) {
    for (unsigned k = 0; k < workers; ++k) threads.emplace_back([this] { worker_loop(); });
  }
  ~Pool() {
    {
      std::lock_guard<std::mutex> lock(mutex);
      stop = true;
    }
    start.notify_all();
    for (auto& t : threads) t.join();
  }

  /// Runs body(i) for i in [0, count) on the workers and the calling thread; returns when
  /// every index is done. `body` must not throw.
  void run(std::size_t count, const std::function<void(std::size_t)>& body) {
    {
      std::lock_guard<std::mutex> lock(mutex);
      job = &body;
      job_size = count;
      next = 0;
      active = static_cast<unsigned>(threads.size());
      ++generation;
    }
    start.notify_all();
    work(body, count);
    std::unique_lock<std::mutex> lock(mutex);
    done.wait(lock, [this] { return active == 0; });
    job = nullptr;
  }

  void work(const std::function<void(std::size_t)>& body, std::size_t count) {
    for (std::size_t i; (i = next.fetch_add(1)) < count;) body(i);
  }

  void worker_loop() {
    std::uint64_t seen = 0;
    for (;;) {
      std::unique_lock<std::mutex> lock(mutex);
      start.wait(lock, [&] { return stop || generation != seen; });
      if (stop) return;
      seen = generation;
      const auto* body = job;
      const std::size_t count = job_size;
      lock.unlock();
      work(*body, count);
      lock.lock();
      if (--active == 0) done.notify_all();
    }
  }

  std::vector<std::thread> threads;
  std::mutex mutex;
  std::condition_variable start, done;
  const std::function<void(std::size_t)>* job = nullptr;
  std::size_t job_size = 0;
  std::atomic<std::size_t> next{0};
  unsigned active = 0;
  std::uint64_t generation = 0;
  bool stop = false;
};

Objective::Objective(const FilterInfo& filter, std::vector<const Trial*> trials, ObjectiveOptions options)
    : filter_(filter), trials_(std::move(trials)), options_(std::move(options)), pool_(nullptr) {
  std::string why;
  if (!options_.IsValid(&why)) throw std::invalid_argument("objective options: " + why);
  if (trials_.empty()) throw std::invalid_argument("tuning " + filter_.name + ": no trials to evaluate on");
  for (const Trial* t : trials_) {
    if (t == nullptr) throw std::invalid_argument("tuning: null trial");
    if (!t->has_truth())
      throw std::invalid_argument((t->source.empty() ? t->name : t->source) +
                                  ": has no ground truth, cannot be used for tuning");
    if (t->truth.size() != t->samples.size())
      throw std::invalid_argument(t->name + ": truth and samples differ in length");
    bool any_evaluated = false;
    for (std::size_t i = 0; i < t->size() && !any_evaluated; ++i) any_evaluated = t->evaluated(i);
    if (!any_evaluated) throw std::invalid_argument(t->name + ": no samples marked for evaluation");
  }
  weights_ = options_.effective_weights();
  unsigned threads = options_.threads;
  if (threads == 0) threads = std::max(1u, std::thread::hardware_concurrency());
  threads = std::min<unsigned>(threads, static_cast<unsigned>(trials_.size()));
  pool_ = new Pool(threads - 1);  // the calling thread is the remaining worker
}

Objective::~Objective() { delete pool_; }

Evaluation Objective::evaluate(const ParamSet& params, double distance_outside) const {
  Evaluation out;
  auto penalty = [&](std::string reason) {
    out.valid = false;
    out.invalid_reason = std::move(reason);
    out.value = options_.invalid_penalty + (std::isfinite(distance_outside) ? std::abs(distance_outside) : 0.0);
    out.per_trial.clear();
    return out;
  };
  const std::string reason = filter_.validate(params);
  if (!reason.empty()) return penalty(reason);

  std::vector<double> errors(trials_.size(), 0.0);
  std::vector<std::string> failures(trials_.size());
  const InitMode init = options_.init;
  const Metric metric = options_.metric;
  pool_->run(trials_.size(), [&](std::size_t i) {
    try {
      errors[i] = evaluate_trial(filter_, params, *trials_[i], init, metric, weights_);
    } catch (const std::exception& e) {
      failures[i] = e.what();
    } catch (...) {
      failures[i] = "unknown exception";
    }
  });
  // Reduction in trial order: the value does not depend on the thread count.
  double sum = 0.0;
  for (std::size_t i = 0; i < trials_.size(); ++i) {
    if (!failures[i].empty()) return penalty(trials_[i]->name + ": " + failures[i]);
    if (!std::isfinite(errors[i])) return penalty("non-finite error in " + trials_[i]->name);
    sum += errors[i];
  }
  out.value = sum / static_cast<double>(trials_.size());
  out.per_trial = std::move(errors);
  if (!std::isfinite(out.value)) return penalty("non-finite objective");
  return out;
}

// ---------------------------------------------------------------------------------------
// Search space

SearchSpace::SearchSpace(const ParamSet& base, const std::vector<std::string>& free_names,
                         const std::vector<std::string>& fixes, const std::vector<std::string>& bounds)
    : base_(base) {
  const auto& schema = base_.schema();
  auto require_known = [&](const std::string& name, const std::string& option) -> const ParamSpec& {
    const ParamSpec* spec = find_spec(schema, name);
    if (!spec)
      throw std::invalid_argument(option + ": unknown parameter '" + name + "'; valid: " + valid_names(schema));
    return *spec;
  };

  std::vector<std::string> fixed_names;
  for (const auto& entry : fixes) {
    const auto [name, value_text] = split_assignment(entry, "--fix", "name=value");
    const ParamSpec& spec = require_known(name, "--fix");
    const auto value = spec.parse(value_text);
    if (!value) throw std::invalid_argument("--fix " + name + ": " + number_error(value_text));
    base_.set(name, *value, ParamOrigin{ParamSource::kCommandLine, "--fix " + entry});  // checks the bounds
    fixed_names.push_back(name);
  }

  std::vector<std::string> wanted;
  for (const auto& name : free_names) {
    require_known(name, "--free");
    if (std::find(fixed_names.begin(), fixed_names.end(), name) != fixed_names.end())
      throw std::invalid_argument("parameter '" + name + "' is both in --fix and --free");
    if (std::find(wanted.begin(), wanted.end(), name) == wanted.end()) wanted.push_back(name);
  }

  for (const auto& spec : schema) {
    const bool is_fixed = std::find(fixed_names.begin(), fixed_names.end(), spec.name) != fixed_names.end();
    const bool is_free = wanted.empty() ? (spec.tunable && !is_fixed)
                                        : std::find(wanted.begin(), wanted.end(), spec.name) != wanted.end();
    if (!is_free) continue;
    dims_.push_back(SearchDimension{spec.name, spec.lower, spec.upper, spec.scale, spec.discrete()});
  }

  for (const auto& entry : bounds) {
    const auto [name, range] = split_assignment(entry, "--bounds", "name=LO:HI");
    const ParamSpec& spec = require_known(name, "--bounds");
    auto it = std::find_if(dims_.begin(), dims_.end(), [&](const SearchDimension& d) { return d.name == name; });
    if (it == dims_.end())
      throw std::invalid_argument("--bounds " + entry + ": parameter '" + name + "' is not free");
    const auto colon = range.find(':');
    const auto lo = colon == std::string::npos ? std::nullopt : parse_number(range.substr(0, colon));
    const auto hi = colon == std::string::npos ? std::nullopt : parse_number(range.substr(colon + 1));
    if (!lo || !hi) throw std::invalid_argument("--bounds " + entry + ": expected name=LO:HI with finite numbers");
    if (*lo < spec.lower || *hi > spec.upper)
      throw std::invalid_argument("--bounds " + entry + ": outside the schema bounds [" + format_exact(spec.lower) +
                                  ", " + format_exact(spec.upper) + "] of '" + name + "'");
    it->lower = *lo;
    it->upper = *hi;
  }

  for (const auto& d : dims_) {
    const std::string range = "[" + format_exact(d.lower) + ", " + format_exact(d.upper) + "]";
    if (!std::isfinite(d.lower) || !std::isfinite(d.upper))
      throw std::invalid_argument("invalid bounds " + range + " of '" + d.name + "': not finite");
    if (!(d.lower < d.upper))
      throw std::invalid_argument("invalid bounds " + range + " of '" + d.name +
                                  "': lower must be below upper (fix the parameter instead)");
    if (d.scale == ParamScale::kLog && !(d.lower > 0.0))
      throw std::invalid_argument("invalid bounds " + range + " of log-scale parameter '" + d.name +
                                  "': lower must be > 0");
    if (d.integer && std::ceil(d.lower) > std::floor(d.upper))
      throw std::invalid_argument("invalid bounds " + range + " of integer parameter '" + d.name +
                                  "': no whole number inside");
  }
}

double SearchSpace::value_at(std::size_t k, double u) const {
  const SearchDimension& d = dims_.at(k);
  if (!std::isfinite(u)) u = 0.5;
  u = std::clamp(u, 0.0, 1.0);
  double v;
  if (u <= 0.0) v = d.lower;
  else if (u >= 1.0) v = d.upper;
  else if (d.scale == ParamScale::kLog) v = std::exp(std::log(d.lower) + u * (std::log(d.upper) - std::log(d.lower)));
  else v = d.lower + u * (d.upper - d.lower);
  v = std::clamp(v, d.lower, d.upper);
  if (d.integer) v = std::clamp(std::round(v), std::ceil(d.lower), std::floor(d.upper));
  return v;
}

double SearchSpace::unit_of(std::size_t k, double value) const {
  const SearchDimension& d = dims_.at(k);
  if (!std::isfinite(value)) return 0.5;
  value = std::clamp(value, d.lower, d.upper);
  const double u = d.scale == ParamScale::kLog
                       ? (std::log(value) - std::log(d.lower)) / (std::log(d.upper) - std::log(d.lower))
                       : (value - d.lower) / (d.upper - d.lower);
  return std::clamp(u, 0.0, 1.0);
}

ParamSet SearchSpace::params_at(const std::vector<double>& u) const {
  if (u.size() != dims_.size())
    throw std::invalid_argument("search point has " + std::to_string(u.size()) + " coordinates, space has " +
                                std::to_string(dims_.size()));
  ParamSet p = base_;
  for (std::size_t k = 0; k < dims_.size(); ++k) p.set(dims_[k].name, value_at(k, u[k]), ParamOrigin{ParamSource::kTuner, "tuner"});
  return p;
}

std::vector<double> SearchSpace::unit_point(const ParamSet& params) const {
  std::vector<double> u(dims_.size());
  for (std::size_t k = 0; k < dims_.size(); ++k) u[k] = unit_of(k, params.get(dims_[k].name));
  return u;
}

double SearchSpace::distance_outside(const std::vector<double>& u) {
  double d = 0.0;
  for (double x : u) {
    if (!std::isfinite(x)) d += 1.0;
    else if (x < 0.0) d += -x;
    else if (x > 1.0) d += x - 1.0;
  }
  return d;
}

// ---------------------------------------------------------------------------------------
// Tuner

bool TunerOptions::IsValid(std::string* error) const {
  auto fail = [&](const std::string& msg) {
    if (error) *error = msg;
    return false;
  };
  std::string why;
  if (!objective.IsValid(&why)) return fail(why);
  if (max_evals < 2) return fail("max_evals must be >= 2 (the defaults and at least one trial point), got " +
                                 std::to_string(max_evals));
  if (!std::isfinite(max_time_s) || max_time_s <= 0.0) return fail("max_time_s must be finite and > 0");
  if (!(global_fraction > 0.0 && global_fraction < 1.0)) return fail("global_fraction must be in (0, 1)");
  if (!std::isfinite(progress_interval_s) || progress_interval_s <= 0.0)
    return fail("progress_interval_s must be > 0");
  return true;
}

namespace {

struct AlgorithmChoice {
  std::optional<nlopt::algorithm> global;
  std::optional<nlopt::algorithm> local;
};

AlgorithmChoice parse_algorithm(const std::string& text) {
  const std::string valid =
      "valid: GLOBAL+LOCAL, GLOBAL or LOCAL with GLOBAL in {direct, crs2, mlsl} and LOCAL in {bobyqa, sbplx}";
  auto global_of = [](const std::string& s) -> std::optional<nlopt::algorithm> {
    if (s == "direct") return nlopt::GN_DIRECT_L;
    if (s == "crs2") return nlopt::GN_CRS2_LM;
    if (s == "mlsl") return nlopt::G_MLSL_LDS;
    return std::nullopt;
  };
  auto local_of = [](const std::string& s) -> std::optional<nlopt::algorithm> {
    if (s == "bobyqa") return nlopt::LN_BOBYQA;
    if (s == "sbplx") return nlopt::LN_SBPLX;
    return std::nullopt;
  };
  AlgorithmChoice c;
  const auto plus = text.find('+');
  if (plus == std::string::npos) {
    c.global = global_of(text);
    c.local = local_of(text);
    if (!c.global && !c.local) throw std::invalid_argument("unknown algorithm '" + text + "'; " + valid);
    return c;
  }
  c.global = global_of(text.substr(0, plus));
  c.local = local_of(text.substr(plus + 1));
  if (!c.global || !c.local) throw std::invalid_argument("unknown algorithm '" + text + "'; " + valid);
  return c;
}

using Clock = std::chrono::steady_clock;

/// Everything the NLopt callback needs; records every evaluation.
class Run {
 public:
  Run(const SearchSpace& space, const Objective& objective, const TunerOptions& options, Summary& summary)
      : space_(space), objective_(objective), options_(options), summary_(summary), start_(Clock::now()) {}

  double elapsed() const { return std::chrono::duration<double>(Clock::now() - start_).count(); }
  double time_left() const { return options_.max_time_s - elapsed(); }
  int evaluations() const { return static_cast<int>(summary_.trace.size()); }
  int evaluations_left() const { return options_.max_evals - evaluations(); }
  const std::vector<double>& best_unit() const { return best_unit_; }

  void set_phase(std::string phase) {
    phase_ = std::move(phase);
    stop_reason_ = "forced stop";
  }
  const std::string& stop_reason() const { return stop_reason_; }

  /// Evaluates `params` exactly (the defaults: not through the unit mapping).
  void evaluate_params(const ParamSet& params) {
    const Evaluation e = objective_.evaluate(params, 0.0);
    record(e, params, space_.unit_point(params));
  }

  double evaluate_unit(const std::vector<double>& u) {
    // When the whole run's budget is spent: nlopt::forced_stop makes NLopt's C++ wrapper
    // stop the optimiser and throw it again from optimize() (without our message, hence
    // stop_reason).
    if (evaluations_left() <= 0) {
      stop_reason_ = "stopped: evaluation budget reached";
      throw nlopt::forced_stop();
    }
    if (time_left() <= 0.0) {
      stop_reason_ = "stopped: time budget reached";
      throw nlopt::forced_stop();
    }
    const ParamSet params = space_.params_at(u);
    const Evaluation e = objective_.evaluate(params, SearchSpace::distance_outside(u));
    record(e, params, u);
    return e.value;
  }

  static double callback(const std::vector<double>& u, std::vector<double>& /*grad: derivative-free*/,
                         void* data) {
    return static_cast<Run*>(data)->evaluate_unit(u);
  }

  void finish_progress() {
    if (!options_.progress) return;
    print_progress();
    if (options_.progress_is_terminal) *options_.progress << "\n";
    options_.progress->flush();
  }

 private:
  void record(const Evaluation& e, const ParamSet& params, const std::vector<double>& u) {
    const bool first = summary_.trace.empty();
    if (!e.valid) ++summary_.invalid_evaluations;
    // Strictly better only: ties keep the earlier point, so the result is deterministic.
    if (first || e.value < summary_.best_train) {
      summary_.best_train = e.value;
      summary_.best = params;
      summary_.best_train_per_trial = e.per_trial;
      best_unit_ = u;
    }
    if (first) {
      summary_.initial_train = e.value;
      summary_.initial_train_per_trial = e.per_trial;
    }
    TraceEntry entry;
    entry.evaluation = static_cast<int>(summary_.trace.size());
    entry.objective = e.value;
    entry.best = summary_.best_train;
    entry.elapsed_s = elapsed();
    entry.phase = phase_;
    summary_.trace.push_back(entry);
    if (phase_ == "global") ++summary_.global_evaluations;
    if (phase_ == "local") ++summary_.local_evaluations;
    maybe_print_progress();
  }

  void maybe_print_progress() {
    if (!options_.progress) return;
    const double now = elapsed();
    const double interval = options_.progress_is_terminal ? 0.2 : options_.progress_interval_s;
    if (printed_once_ && now - last_print_s_ < interval) return;
    print_progress();
  }

  void print_progress() {
    last_print_s_ = elapsed();
    printed_once_ = true;
    std::ostringstream line;
    if (!options_.progress_label.empty()) line << options_.progress_label << ": ";
    line << phase_ << " eval " << evaluations() << "/" << options_.max_evals << "  best "
         << fixed(summary_.best_train, 6) << "  (defaults " << fixed(summary_.initial_train, 6) << ")  "
         << fixed(std::max(0.0, time_left()), 0) << " s left";
    std::ostream& os = *options_.progress;
    if (options_.progress_is_terminal) {
      std::string text = line.str();
      if (text.size() < last_width_) text += std::string(last_width_ - text.size(), ' ');
      last_width_ = line.str().size();
      os << "\r" << text << std::flush;
    } else {
      os << line.str() << "\n" << std::flush;
    }
  }

  const SearchSpace& space_;
  const Objective& objective_;
  const TunerOptions& options_;
  Summary& summary_;
  Clock::time_point start_;
  std::string phase_ = "defaults";
  std::string stop_reason_ = "forced stop";
  std::vector<double> best_unit_;
  double last_print_s_ = 0.0;
  bool printed_once_ = false;
  std::size_t last_width_ = 0;
};

/// Runs one NLopt phase; returns a description of how it ended.
std::string run_phase(Run& run, nlopt::opt& opt) {
  opt.set_min_objective(&Run::callback, &run);
  std::vector<double> x = run.best_unit();
  double f = 0.0;
  try {
    return nlopt_result_name(opt.optimize(x, f));
  } catch (const nlopt::roundoff_limited&) {
    return "roundoff limited";
  } catch (const nlopt::forced_stop&) {
    return run.stop_reason();
  } catch (const std::exception& e) {
    return std::string("failed: ") + e.what();
  }
}

}  // namespace

Summary tune(const FilterInfo& filter, const std::vector<const Trial*>& train, const std::vector<const Trial*>& test,
             const TunerOptions& options) {
  std::string why;
  if (!options.IsValid(&why)) throw std::invalid_argument("tuning options: " + why);
  const AlgorithmChoice algorithm = parse_algorithm(options.algorithm);
  const SearchSpace space(filter.defaults(), options.free_names, options.fixes, options.bounds);
  const Objective objective(filter, train, options.objective);

  Summary s;
  s.filter = filter.name;
  s.algorithm = options.algorithm;
  s.metric = metric_name(options.objective.metric);
  s.weights = options.objective.effective_weights();
  s.init = options.objective.init == InitMode::kTruth ? "truth" : "first";
  s.seed = options.seed;
  s.max_evals = options.max_evals;
  s.max_time_s = options.max_time_s;
  for (const Trial* t : train) s.train_trials.push_back(t->name);
  for (const Trial* t : test) s.test_trials.push_back(t->name);
  s.free_parameters = space.dimensions();
  s.initial = space.base();

  nlopt::srand(static_cast<unsigned long>(options.seed));
  Run run(space, objective, options, s);
  run.evaluate_params(s.initial);  // evaluation 0: the defaults (with the fixes)

  const unsigned n = static_cast<unsigned>(space.size());
  if (n > 0) {
    const std::vector<double> lower(n, 0.0), upper(n, 1.0);
    if (algorithm.global) {
      const int budget = algorithm.local
                             ? static_cast<int>(std::lround(options.global_fraction * run.evaluations_left()))
                             : run.evaluations_left();
      const double seconds = algorithm.local ? options.global_fraction * run.time_left() : run.time_left();
      if (budget > 0 && seconds > 0.0) {
        run.set_phase("global");
        nlopt::opt opt(*algorithm.global, n);
        opt.set_lower_bounds(lower);
        opt.set_upper_bounds(upper);
        opt.set_maxeval(budget);
        opt.set_maxtime(seconds);
        if (*algorithm.global == nlopt::G_MLSL_LDS) {
          // Each MLSL local search is a short BOBYQA run, so several starts fit the budget.
          nlopt::opt local(nlopt::LN_BOBYQA, n);
          local.set_lower_bounds(lower);
          local.set_upper_bounds(upper);
          local.set_xtol_abs(1e-3);
          local.set_ftol_rel(1e-4);
          local.set_maxeval(std::max(static_cast<int>(4 * n + 10), budget / 8));
          opt.set_local_optimizer(local);
        }
        s.global_termination = run_phase(run, opt);
      }
    }
    if (algorithm.local) {
      const int budget = run.evaluations_left();
      const double seconds = run.time_left();
      if (budget > 0 && seconds > 0.0) {
        run.set_phase("local");
        nlopt::opt opt(*algorithm.local, n);
        opt.set_lower_bounds(lower);
        opt.set_upper_bounds(upper);
        opt.set_maxeval(budget);
        opt.set_maxtime(seconds);
        // A polish after a global phase searches near its best point; a local-only run
        // starts wider. Stops when steps shrink below 1e-6 of the normalised range.
        opt.set_initial_step(algorithm.global ? 0.1 : 0.25);
        opt.set_xtol_abs(1e-6);
        s.local_termination = run_phase(run, opt);
      }
    }
  }
  s.evaluations = run.evaluations();
  run.finish_progress();

  if (!test.empty()) {
    const Objective test_objective(filter, test, options.objective);
    const Evaluation initial = test_objective.evaluate(s.initial);
    const Evaluation best = test_objective.evaluate(s.best);
    s.initial_test = initial.value;
    s.best_test = best.value;
    s.initial_test_per_trial = initial.per_trial;
    s.best_test_per_trial = best.per_trial;
  }
  s.elapsed_s = run.elapsed();
  return s;
}

// ---------------------------------------------------------------------------------------
// Reports

double Summary::train_improvement() const {
  return initial_train != 0.0 ? (initial_train - best_train) / initial_train : 0.0;
}

std::optional<double> Summary::test_improvement() const {
  if (!initial_test || !best_test) return std::nullopt;
  return *initial_test != 0.0 ? (*initial_test - *best_test) / *initial_test : 0.0;
}

std::string Summary::BriefReport() const {
  std::ostringstream os;
  os << filter << ": train " << fixed(initial_train, 4) << " -> " << fixed(best_train, 4) << " (improvement "
     << percent(train_improvement()) << ")";
  if (best_test)
    os << ", test " << fixed(*initial_test, 4) << " -> " << fixed(*best_test, 4) << " (improvement "
       << percent(*test_improvement()) << ")";
  os << "; " << evaluations << " evaluations in " << fixed(elapsed_s, 1) << " s (" << algorithm << ", metric "
     << metric << ")";
  return os.str();
}

std::string Summary::FullReport() const {
  std::ostringstream os;
  os << "# Tuning report: " << filter << "\n\n" << BriefReport() << "\n\n";
  os << "| setting | value |\n|---|---|\n";
  os << "| metric | " << metric << " (weights " << join_numbers(weights) << "; mean over trials, degrees) |\n";
  os << "| algorithm | " << algorithm << " |\n";
  os << "| initial attitude | " << init << " |\n";
  os << "| seed | " << seed << " |\n";
  os << "| evaluation budget | " << max_evals << " |\n";
  os << "| time budget | " << fixed(max_time_s, 1) << " s |\n";
  os << "| evaluations | " << evaluations << " (global " << global_evaluations << ", local " << local_evaluations
     << ", invalid " << invalid_evaluations << ") |\n";
  os << "| elapsed | " << fixed(elapsed_s, 2) << " s |\n";
  if (!global_termination.empty()) os << "| global phase ended | " << global_termination << " |\n";
  if (!local_termination.empty()) os << "| local phase ended | " << local_termination << " |\n";
  os << "| train trials | " << join(train_trials, ", ") << " |\n";
  if (!test_trials.empty()) os << "| test trials | " << join(test_trials, ", ") << " |\n";

  os << "\n## Objective\n\n| set | defaults | tuned | improvement |\n|---|---:|---:|---:|\n";
  os << "| train | " << fixed(initial_train, 6) << " | " << fixed(best_train, 6) << " | "
     << percent(train_improvement()) << " |\n";
  if (best_test)
    os << "| test | " << fixed(*initial_test, 6) << " | " << fixed(*best_test, 6) << " | "
       << percent(*test_improvement()) << " |\n";

  os << "\n## Per trial\n\n| set | trial | defaults | tuned |\n|---|---|---:|---:|\n";
  auto rows = [&](const char* set, const std::vector<std::string>& names, const std::vector<double>& a,
                  const std::vector<double>& b) {
    for (std::size_t i = 0; i < names.size(); ++i)
      os << "| " << set << " | " << names[i] << " | " << (i < a.size() ? fixed(a[i], 4) : "invalid") << " | "
         << (i < b.size() ? fixed(b[i], 4) : "invalid") << " |\n";
  };
  rows("train", train_trials, initial_train_per_trial, best_train_per_trial);
  rows("test", test_trials, initial_test_per_trial, best_test_per_trial);

  os << "\n## Parameters\n\n| parameter | free | default | tuned | search range | scale | unit |\n"
        "|---|---|---:|---:|---|---|---|\n";
  for (const auto& spec : best.schema()) {
    const auto it = std::find_if(free_parameters.begin(), free_parameters.end(),
                                 [&](const SearchDimension& d) { return d.name == spec.name; });
    const bool is_free = it != free_parameters.end();
    os << "| " << spec.name << " | " << (is_free ? "yes" : "no") << " | " << format_exact(initial.get(spec.name))
       << " | " << format_exact(best.get(spec.name)) << " | "
       << (is_free ? "[" + format_exact(it->lower) + ", " + format_exact(it->upper) + "]" : std::string("fixed"))
       << " | " << (spec.scale == ParamScale::kLog ? "log" : "linear") << (spec.discrete() ? ", integer" : "")
       << " | " << spec.unit << " |\n";
  }
  return os.str();
}

std::string Summary::TraceCsv() const {
  std::ostringstream os;
  os << "evaluation,objective,best,elapsed_s,phase\n";
  for (const auto& e : trace)
    os << e.evaluation << "," << format_exact(e.objective) << "," << format_exact(e.best) << ","
       << fixed(e.elapsed_s, 4) << "," << e.phase << "\n";
  return os.str();
}

std::string Summary::BestIni() const {
  std::ostringstream os;
  os << "afckf tune: filter " << filter << ", metric " << metric << " (weights " << join_numbers(weights)
     << "), init " << init << "\n";
  os << "algorithm " << algorithm << ", max evals " << max_evals << ", max time " << fixed(max_time_s, 1)
     << " s, seed " << seed << "\n";
  os << "train objective: defaults " << format_exact(initial_train) << ", tuned " << format_exact(best_train) << " ("
     << train_trials.size() << " trials: " << join(train_trials, " ") << ")\n";
  if (best_test)
    os << "test objective: defaults " << format_exact(*initial_test) << ", tuned " << format_exact(*best_test)
       << " (" << test_trials.size() << " trials: " << join(test_trials, " ") << ")\n";
  os << evaluations << " evaluations in " << fixed(elapsed_s, 1) << " s";
  return best.to_ini(os.str());
}

CrossValidationSummary cross_validate(const FilterInfo& filter, const std::vector<const Trial*>& trials, int folds,
                                      const TunerOptions& options) {
  if (folds < 2 || static_cast<std::size_t>(folds) > trials.size())
    throw std::invalid_argument("--folds " + std::to_string(folds) + ": needs 2 <= K <= number of trials (" +
                                std::to_string(trials.size()) + ")");
  CrossValidationSummary cv;
  cv.folds = folds;
  for (int k = 0; k < folds; ++k) {
    std::vector<const Trial*> train, heldout;
    for (std::size_t i = 0; i < trials.size(); ++i)
      (static_cast<int>(i % static_cast<std::size_t>(folds)) == k ? heldout : train).push_back(trials[i]);
    TunerOptions fold_options = options;
    fold_options.progress_label = options.progress_label + (options.progress_label.empty() ? "" : " ") + "fold " +
                                  std::to_string(k + 1) + "/" + std::to_string(folds);
    cv.runs.push_back(tune(filter, train, heldout, fold_options));
    cv.mean_initial_heldout += *cv.runs.back().initial_test / folds;
    cv.mean_best_heldout += *cv.runs.back().best_test / folds;
  }
  return cv;
}

std::string CrossValidationSummary::Report() const {
  std::ostringstream os;
  os << "## " << folds << "-fold cross-validation over trials (trial i in fold i mod " << folds << ")\n\n";
  os << "| fold | held-out trials | train defaults | train tuned | held-out defaults | held-out tuned |\n"
        "|---:|---|---:|---:|---:|---:|\n";
  for (std::size_t k = 0; k < runs.size(); ++k) {
    const Summary& r = runs[k];
    os << "| " << k + 1 << " | " << join(r.test_trials, ", ") << " | " << fixed(r.initial_train, 4) << " | "
       << fixed(r.best_train, 4) << " | " << fixed(*r.initial_test, 4) << " | " << fixed(*r.best_test, 4) << " |\n";
  }
  const double gain = mean_initial_heldout != 0.0 ? (mean_initial_heldout - mean_best_heldout) / mean_initial_heldout
                                                  : 0.0;
  os << "\nMean held-out objective: defaults " << fixed(mean_initial_heldout, 4) << ", tuned "
     << fixed(mean_best_heldout, 4) << " (improvement " << percent(gain) << ")\n";
  return os.str();
}

}  // namespace afckf::tuning
