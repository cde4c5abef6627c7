// The scenario suite: every registered filter runs the same synthetic scenarios (wrong
// start, gyro bias, turn with a gyro scale error, magnetic disturbance, no magnetometer),
// each against its own row of one threshold table. A new filter needs no edit here: without
// a row it runs every scenario against the generic default row (kDefaultRow) and each check
// WARNs that a row should be added. Its own row, once measured, pins it tighter.
//
// The thresholds are the values each filter gave when its row was written (kept in the row
// as `measured`) with a margin of about 1.5×, so a change that makes a filter markedly worse
// fails. To re-measure after a deliberate change: `afckf_tests "[measure]" -s` prints them.
//
// The suite is callable over any filter or registry (filter_scenarios.hpp); the test cases
// here run it over the builtin registry, one test case per scenario.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include "afckf/core/metrics.hpp"
#include "afckf/core/runner.hpp"
#include "afckf/core/synthetic.hpp"
#include "afckf/filters/builtin.hpp"
#include "afckf_test_support.hpp"
#include "filter_scenarios.hpp"

using namespace afckf;

namespace {

// ---------------------------------------------------------------------------------------
// The threshold table.

/// One threshold: the largest error (deg) the filter may show in a scenario, and what it
/// showed when the row was written. A scenario the filter is not designed for is "not
/// applicable", with the reason.
struct Limit {
  double max_deg = std::numeric_limits<double>::quiet_NaN();
  double measured_deg = std::numeric_limits<double>::quiet_NaN();
  const char* not_applicable = nullptr;  ///< why the scenario does not apply, or null

  bool applies() const { return not_applicable == nullptr; }
};

constexpr Limit at_most(double max_deg, double measured_deg) { return {max_deg, measured_deg, nullptr}; }
constexpr Limit not_applicable(const char* why) {
  return {std::numeric_limits<double>::quiet_NaN(), std::numeric_limits<double>::quiet_NaN(), why};
}

/// What a filter does with the field turned by 30° about the vertical, norm and dip kept
/// (disturbance_heading_errors): judged by its signed heading error ψ̄ (estimate − truth,
/// deg), mean over the last 5 s of the 20 s disturbance. Trusting the turned field means
/// believing the body turned the other way: ψ̄ → −30°. Rejecting it keeps ψ̄ near 0. The
/// bands are ±kResponseBandDeg around those two values; a filter that follows, then runs
/// past the field, or one still on its way after 20 s, has its own class.
enum class Response {
  kIgnoresField,      ///< the magnetometer is not read: |ψ̄| within the filter's own drift (1°)
  kFollows,           ///< |ψ̄ + 30| ≤ band: settled on the turned field
  kRejects,           ///< |ψ̄| ≤ band: kept the true heading
  kFollowsSlowly,     ///< between the two bands: on its way to the field after 20 s
  kOvershoots,        ///< past the field, −30 − 16 ≤ ψ̄ < −30 − band
  kFollowsOrRejects,  ///< either of the two bands (the default row: nothing asks a generic filter to reject)
};

/// Half-width of the follow and reject bands, deg. A filter whose heading time constant is
/// τ is 30·exp(−15 s/τ) short of the turned field 15 s after the turn: under 5° for τ up to
/// 8 s, so any follower of the general MARG kind (τ of a second or so) is in the band with
/// room for its own heading error and noise; and a rejecting filter keeps more than 5/6 of
/// the truth. The two bands are 20° apart, so no filter is in both.
constexpr double kResponseBandDeg = 5.0;

struct Row {
  const char* filter;
  Limit wrong_start;           ///< total error over the last 5 s after a 30° wrong start at rest
  Limit gyro_bias;             ///< total error from 30 s on with a 1 °/s gyro bias
  Limit turn;                  ///< heading error 10 s after a 90° turn, gyro z scale 0.95
  Limit disturbance;           ///< heading error while the horizontal field is turned 30°
  Limit after_disturbance;     ///< heading error from 15 s after the disturbance ends
  Limit no_magnetometer_tilt;  ///< inclination error after 15 s from a 21° wrong start, 6D trial
  Response response;           ///< what it does with the turned field (Response)
};

// Measured when the rows were written; limit about 1.5× the measured value (at most 5° over
// it for errors of tens of degrees). Columns: wrong start, gyro bias, turn, during the
// disturbance, after it, tilt without magnetometer, and the response to the turned field.
// The response is the design of each filter, not a measured number (what was measured,
// ψ̄ over 25-30 s on 2026-12-22, in brackets): gyro does not read the field (−0.02); accmag
// is memoryless and follows at once (−30.0); valenti, madgwick, mahony, afckf and
// afckf_paper have no test that can tell this disturbance from a turn (valenti and afckf
// gate on the field's norm or dip, which it keeps; madgwick and mahony have no gate), so
// they follow within their heading time constant (−33.2, −30.0, −30.2, −29.7, −29.9);
// roetenberg's Gauss-Markov disturbance state takes the field change the gyro does not
// confirm and keeps the heading (−2.0); vqf accepts the field through its slow heading
// correction (τ_mag) and is still on its way after 20 s (−18.5); mekf follows and then runs
// past the field by ten degrees (−41.6), because the z gyro bias it learns while gyro and
// field disagree turns it on: a flaw of its design, kept visible here (kOvershoots), not a
// behaviour to preserve.
const Row kRows[] = {
    {"gyro", not_applicable("integration alone has no reference to recover a wrong start from"),
     not_applicable("no bias estimate: the error grows by 1 deg/s"),
     at_most(6.8, 4.53),     // the 5% scale error stays: the scenario needs a reference
     at_most(0.045, 0.029),  // ignores the magnetometer: its own noise drift only
     at_most(0.12, 0.075), not_applicable("integration alone has no reference to recover a wrong tilt from"),
     Response::kIgnoresField},
    // Memoryless: every error is that of one noisy sample, and it follows the disturbed field.
    {"accmag", at_most(8.9, 5.90), at_most(9.3, 6.20), at_most(7.2, 4.74), at_most(41, 35.7), at_most(9.3, 6.18),
     at_most(1.9, 1.22), Response::kFollows},
    // With this noise the bias is not learnt (its estimator runs only when the sensors look
    // steady, |a| within 0.1 m/s² of g); it follows the disturbance and, with magnetometer
    // gain 0.01, is still 26° off 15-30 s after it ends.
    {"valenti", at_most(0.46, 0.304), at_most(28, 22.1), at_most(0.36, 0.238), at_most(44, 38.9), at_most(31, 25.9),
     at_most(0.087, 0.058), Response::kFollows},
    // Heading through a slow, disturbance-guarded channel: the disturbance is mostly
    // rejected, and the turn's scale error mostly stays 10 s after the turn.
    {"roetenberg", at_most(1.8, 1.17), at_most(4.2, 2.75), at_most(6.7, 4.41), at_most(3.3, 2.14), at_most(2.2, 1.41),
     at_most(0.067, 0.044), Response::kRejects},
    // No disturbance rejection: it follows the field and comes back.
    {"madgwick", at_most(0.52, 0.344), at_most(1.1, 0.693), at_most(0.40, 0.266), at_most(36, 30.2),
     at_most(0.51, 0.338), at_most(0.54, 0.356), Response::kFollows},
    {"mahony", at_most(0.28, 0.183), at_most(0.67, 0.446), at_most(0.30, 0.198), at_most(37, 32.0),
     at_most(0.41, 0.269), at_most(0.20, 0.127), Response::kFollows},
    // Both follow a disturbance that keeps the field's norm and dip. The wrong start (0.134
    // before the start-up, alignment_s): the start-up turns the heading with each tilt
    // correction, as for a heading read from the magnetometer through the start tilt (what
    // `--init first` gives); this start is an arbitrary 30° rotation, and the heading it is
    // turned by is taken out by the κ₄ blend over the next seconds.
    {"afckf", at_most(0.73, 0.486), at_most(0.22, 0.148), at_most(0.48, 0.319), at_most(35, 30.0), at_most(1.6, 1.06),
     at_most(0.17, 0.113), Response::kFollows},
    {"afckf_paper", at_most(6.9, 4.57), at_most(3.6, 2.38), at_most(0.090, 0.060), at_most(35, 30.0),
     at_most(0.48, 0.314), at_most(0.96, 0.638), Response::kFollows},
    // Heading through τ_mag = 9 s: the turn's scale error mostly stays 10 s after the turn,
    // the turned field (same norm and dip, so not a detectable disturbance) is followed
    // slowly, and slowly left. The start from the first samples removes a wrong start at once.
    {"vqf", at_most(0.065, 0.0428), at_most(0.36, 0.237), at_most(2.9, 1.93), at_most(28, 20.0), at_most(8.6, 5.73),
     at_most(0.11, 0.0711), Response::kFollowsSlowly},
    // Heading through the Kalman gain of a slow, noise-weighted magnetometer channel: the
    // turn's scale error is still 1 deg off after 10 s, it follows a disturbance that keeps
    // the field's norm and dip (its field-adaptive noise cannot see one), and the z bias it
    // learnt meanwhile makes the return slow. Since the prefilter of (4) has τ_f = 3 s (was
    // 1 s, where these three were 0.204, 5.95 and 0.068) f lags the drift of a bias not yet
    // learnt by 3 s: the 1 °/s bias, the return and the wrong 6D start are slower
    // (mekf.hpp, acc_prefilter_tau_s, says why the longer τ_f is still the default).
    {"mekf", at_most(0.21, 0.140), at_most(0.66, 0.442), at_most(1.8, 1.15), at_most(46, 44.5), at_most(20, 14.6),
     at_most(0.59, 0.390), Response::kOvershoots},
};

// The generic default row: the limits for a registered filter that has no row yet (a new
// filter runs the whole suite with no other edit, and each check WARNs that a row should be
// added). They are what any working MARG attitude filter (gyro integration corrected by
// gravity and by the horizontal magnetic direction, at a time constant of the order of a
// second) meets on these scenarios, set from the three general-purpose MARG filters above:
// about twice the worst measured value of madgwick, mahony and afckf in each column, rounded
// up, set when the afckf had alignment_s = 0, acc_lowpass_tau_s = 1 s and the raw gate (wrong
// start 0.344 madgwick, gyro bias 0.693 madgwick, turn 0.273 afckf, after the disturbance 1.32
// afckf, tilt without magnetometer 0.590 afckf); the measured values now are the worst of the
// rows (wrong start 0.486 afckf, turn 0.319 afckf, after 1.06 afckf, tilt without
// magnetometer 0.356 madgwick), each still under the limit. During the disturbance
// all three follow the turned field (about 30 deg; mahony 32.0): nothing asks a generic
// filter to reject it, so the limit is that worst value plus 8 deg, and its response may be
// either (kFollowsOrRejects): one that overshoots, turns the wrong way or is still between
// the two after 20 s fails. A filter designed for less (no reference,
// no magnetometer) gets its own row with "not applicable" entries.
constexpr Row kDefaultRow = {"(default row)",   at_most(0.75, 0.486), at_most(1.5, 0.693), at_most(0.6, 0.319),
                             at_most(40, 32.0), at_most(2.75, 1.06),  at_most(1.25, 0.356),
                             Response::kFollowsOrRejects};
/// The filters the default row is derived from (their worst measured value per column).
constexpr const char* kDefaultRowFrom[] = {"madgwick", "mahony", "afckf"};

/// The row of `filter`, or none.
const Row* row_of(const std::string& filter) {
  for (const Row& r : kRows)
    if (filter == r.filter) return &r;
  return nullptr;
}

/// The row `filter` is held to: its own, or the default row.
const Row& row_for(const std::string& filter) {
  const Row* row = row_of(filter);
  return row ? *row : kDefaultRow;
}

/// Whether the filter can be told to ignore the magnetometer (a `use_magnetometer` switch).
bool has_magnetometer_switch(const FilterInfo& info) { return info.uses_magnetometer(); }

// ---------------------------------------------------------------------------------------
// The scenarios. Each returns the one number its column bounds, in degrees.

SyntheticOptions noisy_options(double duration_s) {
  SyntheticOptions o;
  o.duration_s = duration_s;
  o.rate_hz = 200.0;
  test::realistic_noise(o);
  return o;
}

/// A slow body-segment wobble about every axis.
Vec3 slow_wobble(double t) { return Vec3(0.2 * std::sin(0.7 * t), 0.15 * std::cos(0.5 * t), 0.3 * std::sin(0.3 * t)); }

/// The conformance every scenario checks, whatever the row: each estimate finite and of
/// unit norm.
void check_conformance(const std::vector<Quat>& est, const Trial& trial) {
  std::size_t bad = 0, first_bad = est.size();
  for (std::size_t i = 0; i < est.size(); ++i)
    if (!est[i].coeffs().allFinite() || std::abs(est[i].norm() - 1.0) > 1e-6)
      if (bad++ == 0) first_bad = i;
  INFO("trial " << trial.name << ": first non-finite or non-unit estimate at sample " << first_bad);
  CHECK(est.size() == trial.size());
  CHECK(bad == 0);
}

/// Runs the filter from q0: given when it is the true first attitude (`--init truth`), else
/// an estimate (a wrong start, as `--init first` gives one).
std::vector<Quat> run(const FilterInfo& info, const Trial& trial, const Quat& q0) {
  auto estimator = info.make(info.defaults(), trial.sensor);
  const bool truth = trial.has_truth() && q0.coeffs() == trial.truth.front().coeffs();
  std::vector<Quat> est = run_estimator(*estimator, trial, q0, truth ? Start::kGiven : Start::kEstimated);
  check_conformance(est, trial);
  return est;
}

/// Largest error of kind `which` over samples with from_s ≤ t < to_s, degrees.
double max_error_deg(const Trial& t, const std::vector<Quat>& est, double from_s, double to_s,
                     double BroadErrors::*which) {
  double worst = 0.0;
  for (std::size_t i = 0; i < t.size(); ++i)
    if (t.samples[i].t >= from_s && t.samples[i].t < to_s)
      worst = std::max(worst, broad_errors(est[i], t.truth[i]).*which);
  return worst * kDegPerRad;
}

constexpr double kForever = 1e9;

/// 30 s at rest, noisy sensors, started 30° off about an axis with tilt and heading parts.
double wrong_start_error(const FilterInfo& info) {
  SyntheticOptions o = noisy_options(30.0);
  o.initial_attitude = quat_from_euler(10 * kRadPerDeg, -5 * kRadPerDeg, 40 * kRadPerDeg);
  const Trial t = make_synthetic_trial(o);
  const Quat wrong = quat_multiply(t.truth.front(), quat_exp(Vec3(1, 1, 1).normalized() * 30 * kRadPerDeg));
  return max_error_deg(t, run(info, t, wrong), 25.0, kForever, &BroadErrors::total);
}

/// A 1 °/s gyro bias: 20 s at rest, then 40 s of slow wobble, from the true start.
double gyro_bias_error(const FilterInfo& info) {
  SyntheticOptions o = noisy_options(60.0);
  o.initial_attitude = quat_from_euler(0.1, 0.05, -0.7);
  o.gyro_bias_rad_s = Vec3(0.6, -0.48, 0.64) * kRadPerDeg;  // |bias| = 1 °/s
  o.body_rate_rad_s = [](double t) { return t < 20.0 ? Vec3::Zero().eval() : slow_wobble(t); };
  const Trial t = make_synthetic_trial(o);
  return max_error_deg(t, run(info, t, t.truth.front()), 30.0, kForever, &BroadErrors::total);
}

/// 90° about the vertical in 10 s (t = 5..15 s), then rest to 30 s, nearly level; the gyro
/// z reads 5% low, so integration alone ends about 4.5° short.
double turn_heading_error(const FilterInfo& info) {
  SyntheticOptions o = noisy_options(30.0);
  o.initial_attitude = quat_from_euler(0.05, -0.05, 0.3);
  o.body_rate_rad_s = [](double t) { return (t > 5.0 && t <= 15.0) ? Vec3(0, 0, kPi / 20) : Vec3::Zero(); };
  Trial t = make_synthetic_trial(o);
  for (auto& s : t.samples) s.gyr.z() *= 0.95;
  REQUIRE(rotation_angle(quat_multiply(quat_conjugate(t.truth.front()), t.truth.back())) * kDegPerRad ==
          Approx(90.0).margin(0.01));
  return max_error_deg(t, run(info, t, t.truth.front()), 25.0, kForever, &BroadErrors::heading);
}

struct DisturbanceErrors {
  double during_deg = 0.0, after_deg = 0.0;
  double settled_signed_deg = 0.0;  ///< ψ̄: mean signed heading error over 25-30 s (Response)
};

/// BROAD's heading error (metrics.hpp: the rotation of q_est ⊗ q_ref* about the vertical,
/// 2·atan(|z|/|w|)) with its sign, radians: positive when the estimate is turned
/// anticlockwise (about up) from the truth.
double signed_heading_error(const Quat& estimate, const Quat& truth) {
  const Quat e = canonical(quat_multiply(estimate, quat_conjugate(truth)));
  return 2.0 * std::atan2(e.z(), e.w());
}

/// Slow wobble for 60 s; from 10 s to 30 s the horizontal field is turned by 30° about up
/// (norm and dip unchanged: only the dynamics tell it from a heading change).
DisturbanceErrors disturbance_heading_errors(const FilterInfo& info) {
  SyntheticOptions o = noisy_options(60.0);
  o.initial_attitude = quat_from_euler(0.1, -0.05, 0.7);
  o.body_rate_rad_s = slow_wobble;
  const Vec3 field = o.earth_field_enu_uT;
  const Vec3 turned = Eigen::AngleAxisd(30 * kRadPerDeg, Vec3::UnitZ()) * field;
  o.mag_disturbance_enu = [field, turned](double t) {
    return (t >= 10.0 && t < 30.0) ? Vec3(turned - field) : Vec3::Zero().eval();
  };
  const Trial t = make_synthetic_trial(o);
  const auto est = run(info, t, t.truth.front());
  double sum = 0.0;
  int n = 0;
  for (std::size_t i = 0; i < t.size(); ++i)
    if (t.samples[i].t >= 25.0 && t.samples[i].t < 30.0) {
      sum += signed_heading_error(est[i], t.truth[i]);
      ++n;
    }
  return {max_error_deg(t, est, 10.0, 30.0, &BroadErrors::heading),
          max_error_deg(t, est, 45.0, kForever, &BroadErrors::heading), sum / n * kDegPerRad};
}

/// A 6D trial (no magnetometer) with motion on every axis, started 21° off; the tilt must
/// converge (the heading cannot).
SyntheticOptions no_magnetometer_options() {
  SyntheticOptions o = noisy_options(20.0);
  o.body_rate_rad_s = [](double t) { return Vec3(0.3 * std::sin(t), 0.2 * std::cos(0.7 * t), 0.4); };
  return o;
}
const Vec3 kNoMagStartError(0.2, -0.1, 0.3);

double no_magnetometer_tilt_error(const FilterInfo& info) {
  const Trial t = without_magnetometer(make_synthetic_trial(no_magnetometer_options()));
  const Quat q0 = quat_multiply(t.truth.front(), quat_exp(kNoMagStartError));
  return max_error_deg(t, run(info, t, q0), 15.0, kForever, &BroadErrors::inclination);
}

/// Checks `value` against the limit of `filter`'s row (its own, else the default row, with
/// a WARN to add one). A column that is not applicable bounds nothing (the scenario still
/// ran, for the conformance checks and a finite value).
void check_limit(const std::string& filter, const char* scenario, Limit Row::*column, double value) {
  const bool own_row = row_of(filter) != nullptr;
  const Limit& limit = row_for(filter).*column;
  if (!own_row)
    WARN(filter << " has no row in the threshold table of tests/test_filter_scenarios.cpp: " << scenario << " " << value
                << " deg checked against the default row's " << limit.max_deg
                << " deg; add a row (`afckf_tests \"[measure]\" -s` prints the values)");
  INFO(filter << ", " << scenario << ": " << value << " deg (limit " << limit.max_deg << ", measured "
              << limit.measured_deg << " when the row was written" << (own_row ? ")" : "; default row)"));
  CHECK(std::isfinite(value));
  if (limit.applies()) CHECK(value <= limit.max_deg);
}

bool bitwise_equal(const std::vector<Quat>& a, const std::vector<Quat>& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(Quat)) == 0;
}

}  // namespace

// ---------------------------------------------------------------------------------------
// The suite, over any filter (filter_scenarios.hpp).

namespace afckf::test {

bool has_threshold_row(const std::string& filter) { return row_of(filter) != nullptr; }

void check_wrong_start(const FilterInfo& info) {
  INFO("filter " << info.name);
  check_limit(info.name, "wrong start", &Row::wrong_start, wrong_start_error(info));
}

void check_gyro_bias(const FilterInfo& info) {
  INFO("filter " << info.name);
  check_limit(info.name, "gyro bias", &Row::gyro_bias, gyro_bias_error(info));
}

void check_turn(const FilterInfo& info) {
  INFO("filter " << info.name);
  check_limit(info.name, "turn", &Row::turn, turn_heading_error(info));
}

void check_magnetic_disturbance(const FilterInfo& info) {
  INFO("filter " << info.name);
  const DisturbanceErrors e = disturbance_heading_errors(info);
  check_limit(info.name, "during the disturbance", &Row::disturbance, e.during_deg);
  check_limit(info.name, "after the disturbance", &Row::after_disturbance, e.after_deg);
  // The response (Response): where the heading settled, 15-20 s after the field turned.
  const double psi = e.settled_signed_deg, band = kResponseBandDeg;
  const bool follows = std::abs(psi + 30.0) <= band, rejects = std::abs(psi) <= band;
  INFO("mean signed heading error over 25-30 s " << psi << " deg (the field turned by 30 deg: -30 follows it, 0 "
                                                 << "rejects it)");
  switch (row_for(info.name).response) {
    case Response::kIgnoresField: CHECK(std::abs(psi) <= 1.0); break;
    case Response::kFollows: CHECK(follows); break;
    case Response::kRejects: CHECK(rejects); break;
    case Response::kFollowsSlowly:
      CHECK(psi < -band);
      CHECK(psi > -30.0 + band);
      break;
    case Response::kOvershoots:
      CHECK(psi < -30.0 - band);
      CHECK(psi >= -30.0 - 16.0);
      break;
    case Response::kFollowsOrRejects: CHECK((follows || rejects)); break;
  }
}

void check_no_magnetometer_tilt(const FilterInfo& info) {
  INFO("filter " << info.name);
  check_limit(info.name, "no magnetometer", &Row::no_magnetometer_tilt, no_magnetometer_tilt_error(info));
}

void check_held_magnetometer_ignored(const FilterInfo& info) {
  // A 10 Hz magnetometer held between fresh samples; garbage in the held value between
  // fresh samples must give exactly the same estimates.
  INFO("filter " << info.name);
  SyntheticOptions o = noisy_options(10.0);
  o.mag_every = 10;
  o.body_rate_rad_s = slow_wobble;
  const Trial t = make_synthetic_trial(o);
  Trial garbage = t;
  for (auto& s : garbage.samples)
    if (!s.mag_fresh) s.mag = Vec3(100, -300, 7);
  CHECK(bitwise_equal(run(info, t, t.truth.front()), run(info, garbage, t.truth.front())));
}

void check_unusable_magnetometer_ignored(const FilterInfo& info) {
  INFO("filter " << info.name);
  SyntheticOptions o = noisy_options(10.0);
  o.body_rate_rad_s = slow_wobble;
  const Trial t = make_synthetic_trial(o);
  Trial none = t, unusable = t;
  for (auto& s : none.samples) {
    s.mag.setZero();
    s.mag_fresh = false;
  }
  for (std::size_t i = 0; i < unusable.size(); ++i)
    unusable.samples[i].mag = i % 2 ? Vec3(std::numeric_limits<double>::quiet_NaN(), 0, 0)
                                    : Vec3(std::numeric_limits<double>::infinity(), 1, 1);
  const Quat q0 = quat_multiply(t.truth.front(), quat_exp(kNoMagStartError));
  CHECK(bitwise_equal(run(info, unusable, q0), run(info, none, q0)));
}

bool check_magnetometer_switch(const FilterInfo& info) {
  if (!has_magnetometer_switch(info)) return false;
  INFO("filter " << info.name);
  const Trial marg = make_synthetic_trial(no_magnetometer_options());
  const Trial six = without_magnetometer(marg);
  const Quat q0 = quat_multiply(marg.truth.front(), quat_exp(kNoMagStartError));
  ParamSet off = info.defaults();
  off.set("use_magnetometer", 0.0);
  const auto switched_off = run_estimator(*info.make(off, marg.sensor), marg, q0, Start::kEstimated);
  check_conformance(switched_off, marg);
  CHECK(bitwise_equal(switched_off, run(info, six, q0)));
  // And the switch does something: with it on the heading is corrected.
  const auto on = run(info, marg, q0);
  CHECK(broad_errors(on.back(), marg.truth.back()).heading * kDegPerRad <
        broad_errors(switched_off.back(), marg.truth.back()).heading * kDegPerRad - 5.0);
  return true;
}

void run_filter_scenarios(const FilterInfo& info) {
  check_wrong_start(info);
  check_gyro_bias(info);
  check_turn(info);
  check_magnetic_disturbance(info);
  check_no_magnetometer_tilt(info);
  check_held_magnetometer_ignored(info);
  check_unusable_magnetometer_ignored(info);
  check_magnetometer_switch(info);
}

void run_filter_scenarios(const Registry& registry) {
  for (const FilterInfo& info : registry.all()) run_filter_scenarios(info);
}

void print_scenario_values(const FilterInfo& info) {
  const DisturbanceErrors d = disturbance_heading_errors(info);
  std::printf(
      "%-12s wrong_start %8.4f  gyro_bias %8.4f  turn %8.4f  disturbance %8.4f  after %8.4f  no_mag_tilt %8.4f  "
      "settled_signed %8.3f\n",
      info.name.c_str(), wrong_start_error(info), gyro_bias_error(info), turn_heading_error(info), d.during_deg,
      d.after_deg, no_magnetometer_tilt_error(info), d.settled_signed_deg);
}

}  // namespace afckf::test

// ---------------------------------------------------------------------------------------
// The builtin registry, one test case per scenario.

TEST_CASE("filter scenarios: the threshold table is consistent with the registry", "[scenarios]") {
  const Registry& registry = builtin_registry();
  for (const FilterInfo& info : registry.all())
    if (!row_of(info.name))
      WARN("no row for " << info.name
                         << " in the threshold table of tests/test_filter_scenarios.cpp: it is held "
                            "to the default row; add one");
  for (const Row& r : kRows) {
    INFO("row " << r.filter);
    CHECK(registry.contains(r.filter));  // a row for a filter that no longer exists
    CHECK(std::count_if(std::begin(kRows), std::end(kRows),
                        [&](const Row& o) { return std::strcmp(o.filter, r.filter) == 0; }) == 1);
    for (const Limit Row::*column : {&Row::wrong_start, &Row::gyro_bias, &Row::turn, &Row::disturbance,
                                     &Row::after_disturbance, &Row::no_magnetometer_tilt}) {
      const Limit& l = r.*column;
      if (!l.applies()) {
        CHECK(std::strlen(l.not_applicable) > 0);
        continue;
      }
      // A threshold is the measured value with a margin, not a bound that cannot fail.
      CHECK(l.max_deg >= l.measured_deg);
      CHECK(l.max_deg <= 2.0 * l.measured_deg + 0.05);
    }
  }
}

TEST_CASE("filter scenarios: the default row is what the general MARG filters achieve, with a margin", "[scenarios]") {
  CHECK_FALSE(row_of(kDefaultRow.filter));
  for (const Limit Row::*column : {&Row::wrong_start, &Row::gyro_bias, &Row::turn, &Row::disturbance,
                                   &Row::after_disturbance, &Row::no_magnetometer_tilt}) {
    const Limit& d = kDefaultRow.*column;
    REQUIRE(d.applies());  // a generic MARG filter is expected to handle every scenario
    double worst = 0.0;
    for (const char* name : kDefaultRowFrom) {
      INFO("reference filter " << name);
      const Row* r = row_of(name);
      REQUIRE(r);
      REQUIRE((r->*column).applies());
      worst = std::max(worst, (r->*column).measured_deg);
    }
    INFO("default limit " << d.max_deg << " deg, recorded worst " << d.measured_deg << ", worst of the rows " << worst);
    CHECK(d.measured_deg == Approx(worst).epsilon(0.01));
    // Looser than every one of them, yet a bound that can fail.
    CHECK(d.max_deg > worst);
    CHECK(d.max_deg <= 2.2 * worst + 10.0);
  }
}

TEST_CASE("filter scenarios: converges from a 30 degree wrong start at rest", "[scenarios]") {
  for (const FilterInfo& info : builtin_registry().all()) test::check_wrong_start(info);
}

TEST_CASE("filter scenarios: stays accurate with a constant 1 deg/s gyro bias", "[scenarios]") {
  for (const FilterInfo& info : builtin_registry().all()) test::check_gyro_bias(info);
}

TEST_CASE("filter scenarios: heading after a 90 degree turn with a gyro scale error", "[scenarios]") {
  for (const FilterInfo& info : builtin_registry().all()) test::check_turn(info);
}

TEST_CASE("filter scenarios: heading during and after a 20 s magnetic disturbance (field turned 30 degrees)",
          "[scenarios]") {
  for (const FilterInfo& info : builtin_registry().all()) test::check_magnetic_disturbance(info);
}

TEST_CASE("filter scenarios: tilt converges without a magnetometer (6D trial)", "[scenarios]") {
  for (const FilterInfo& info : builtin_registry().all()) test::check_no_magnetometer_tilt(info);
}

TEST_CASE("filter scenarios: held (not fresh) magnetometer readings are ignored", "[scenarios]") {
  for (const FilterInfo& info : builtin_registry().all()) test::check_held_magnetometer_ignored(info);
}

TEST_CASE("filter scenarios: a fresh but non-finite magnetometer reading counts as no reading", "[scenarios]") {
  for (const FilterInfo& info : builtin_registry().all()) test::check_unusable_magnetometer_ignored(info);
}

TEST_CASE("filter scenarios: use_magnetometer = 0 on a MARG trial is the 6D filter", "[scenarios]") {
  int switches = 0;
  for (const FilterInfo& info : builtin_registry().all())
    if (test::check_magnetometer_switch(info)) ++switches;
  CHECK(switches > 0);
}

TEST_CASE("filter scenarios: the suite runs over a filter of any registry", "[scenarios]") {
  // A registry holding one builtin filter under another name: no row, so the default row.
  Registry local;
  FilterInfo renamed = builtin_registry().get("mahony");
  renamed.name = "mahony_under_another_name";
  local.add(renamed);
  REQUIRE_FALSE(test::has_threshold_row(renamed.name));
  test::run_filter_scenarios(local);
}

TEST_CASE("filter scenarios: print the measured values of every filter", "[.][measure]") {
  for (const FilterInfo& info : builtin_registry().all()) test::print_scenario_values(info);
}
