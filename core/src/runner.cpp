#include "afckf/core/runner.hpp"
#include "afckf/core/error.hpp"

#include <stdexcept>

namespace afckf {

InitMode parse_init_mode(const std::string& text) {
  if (text == "first") return InitMode::kFirstSample;
  if (text == "truth") return InitMode::kTruth;
  throw Error("the initial attitude (init) must be 'first' or 'truth', got '" + text + "'");
}

Quat attitude_from_acc_mag(const Vec3& acc, const Vec3& mag, bool use_mag) {
  if (!usable_vector(acc)) return Quat::Identity();
  const Vec3 up_body = acc.normalized();  // specific force points up at rest
  Vec3 east_body;
  const Vec3 mag_horizontal = use_mag && usable_vector(mag) ? Vec3(mag - mag.dot(up_body) * up_body) : Vec3::Zero();
  if (usable_vector(mag_horizontal, 1e-9 * (1.0 + mag.norm()))) {
    // Horizontal field points north; east = north × up.
    const Vec3 north_body = mag_horizontal.normalized();
    east_body = north_body.cross(up_body);
  } else {
    // No heading information: choose the east axis closest to body x (heading 0 for a
    // level body), falling back to body y when x is nearly vertical.
    Vec3 ref = Vec3::UnitX();
    if (std::abs(up_body.x()) > 0.9) ref = Vec3::UnitY();
    east_body = (ref - ref.dot(up_body) * up_body).normalized();
    if (ref == Vec3::UnitY()) east_body = east_body.cross(up_body);  // y-ref is north: east = north × up
  }
  const Vec3 north_body = up_body.cross(east_body);
  // Rows of R (earth ← body) are the earth axes expressed in the body frame.
  Mat3 r;
  r.row(0) = east_body.transpose();
  r.row(1) = north_body.transpose();
  r.row(2) = up_body.transpose();
  return from_rotation_matrix(r);
}

Quat initial_attitude(const Trial& trial, InitMode mode) {
  if (trial.samples.empty()) throw Error(trial.name + ": trial has no samples");
  if (mode == InitMode::kTruth) {
    if (!trial.has_truth())
      throw Error(trial.name + ": starting at the truth (init truth) needs ground truth in the trial");
    return trial.truth.front();
  }
  // The first sample with a usable accelerometer reading (and the last fresh magnetometer
  // sample up to then: a magnetometer reading is used whenever one is given).
  Vec3 mag = Vec3::Zero();
  bool have_mag = false;
  for (const auto& s : trial.samples) {
    if (s.mag_fresh && usable_vector(s.mag)) {
      mag = s.mag;
      have_mag = true;
    }
    if (usable_vector(s.acc)) return attitude_from_acc_mag(s.acc, mag, have_mag);
  }
  return Quat::Identity();
}

std::vector<Quat> run_estimator(Estimator& estimator, const Trial& trial, InitMode mode) {
  return run_estimator(estimator, trial, initial_attitude(trial, mode), start_of(mode));
}

std::vector<Quat> run_estimator(Estimator& estimator, const Trial& trial, const Quat& q0, Start start) {
  estimator.reset(q0, start);
  std::vector<Quat> out;
  out.reserve(trial.size());
  for (const auto& s : trial.samples) {
    estimator.update(s);
    out.push_back(estimator.attitude());
  }
  return out;
}

std::vector<Quat> run_estimator(Estimator& estimator, const Trial& trial, const Quat& q0, Start start,
                                DiagnosticTrace& trace) {
  const auto signals = estimator.diagnostic_signals();
  trace.signals.assign(signals.begin(), signals.end());
  trace.values.assign(trial.size() * signals.size(), 0.0);
  estimator.reset(q0, start);
  std::vector<Quat> out;
  out.reserve(trial.size());
  for (std::size_t i = 0; i < trial.size(); ++i) {
    estimator.update(trial.samples[i]);
    out.push_back(estimator.attitude());
    if (!signals.empty())
      estimator.read_diagnostics(std::span<double>(trace.values.data() + i * signals.size(), signals.size()));
  }
  return out;
}

Trial without_magnetometer(const Trial& trial) {
  Trial out = trial;
  out.name = trial.name + "_nomag";
  for (MargSample& s : out.samples) {
    s.mag = Vec3::Zero();
    s.mag_fresh = false;
  }
  out.sensor.has_mag = false;
  out.sensor.mag_rate_hz = 0.0;
  out.sensor.mag_noise = 0.0;
  out.sensor.earth_field_enu = Vec3::Zero();
  out.sensor.field_norm = 0.0;
  return out;
}

std::size_t DiagnosticTrace::index(const std::string& name) const {
  std::string known;
  for (std::size_t i = 0; i < signals.size(); ++i) {
    if (name == signals[i].name) return i;
    known += (i ? ", " : "") + std::string(signals[i].name);
  }
  throw Error("no diagnostic signal '" + name +
                              "'; published: " + (known.empty() ? std::string("none") : known));
}

std::vector<Quat> run_filter(const FilterInfo& info, const ParamSet& params, const Trial& trial, InitMode mode) {
  auto estimator = info.make(params, trial.sensor);
  return run_estimator(*estimator, trial, mode);
}

}  // namespace afckf
