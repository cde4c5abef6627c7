#include "filter.hpp"

#include <pybind11/stl.h>

#include <algorithm>
#include <span>
#include <vector>

#include "afckf/core/error.hpp"
#include "afckf/core/io.hpp"
#include "afckf/core/runner.hpp"
#include "afckf/core/text.hpp"
#include "afckf/filters/builtin.hpp"

namespace afckf::python {

namespace {

py::array_t<double> wxyz(const Quat& q) {
  py::array_t<double> out(4);
  double* p = out.mutable_data();
  p[0] = q.w();
  p[1] = q.x();
  p[2] = q.y();
  p[3] = q.z();
  return out;
}

Quat quat_argument(const py::object& q, const std::string& name) {
  const std::vector<double> v = real_vector(q, name + " (w, x, y, z)", 4);
  return Quat(v[0], v[1], v[2], v[3]);
}

}  // namespace

py::list registry_list() {
  py::list out;
  for (const FilterInfo& f : builtin_registry().all()) {
    py::list params;
    for (const ParamSpec& p : f.schema) {
      py::dict d;
      d["name"] = p.name;
      d["kind"] = to_string(p.kind);
      d["default"] = param_value(p, p.default_value);
      d["lower"] = p.lower;
      d["upper"] = p.upper;
      d["lower_open"] = p.lower_open;
      d["upper_open"] = p.upper_open;
      d["scale"] = p.scale == ParamScale::kLog ? "log" : "linear";
      d["unit"] = p.unit;
      d["meaning"] = p.meaning;
      d["tunable"] = p.tunable;
      d["choices"] = p.choices;
      py::object input = py::none();
      for (const FilterInput& i : f.inputs)
        if (i.param == p.name) input = py::str(to_string(i.quantity));
      d["input"] = input;
      params.append(d);
    }
    py::dict d;
    d["name"] = f.name;
    d["description"] = f.description;
    d["reference"] = f.reference;
    d["uses_magnetometer"] = f.uses_magnetometer();
    d["params"] = params;
    out.append(d);
  }
  return out;
}

Filter::Filter(const std::string& name, std::optional<double> imu_rate_hz, const py::dict& params,
               const py::dict& sensor, const py::object& params_file)
    : info_(&builtin_registry().get(name)) {
  ParamSet values = info_->defaults();
  if (!params_file.is_none()) values.apply_ini_file(path_text(params_file));
  apply_params(values, params);
  sensor_ = sensor_from_dict(sensor, {}, &mag_scale_);
  if (imu_rate_hz) {
    if (sensor.contains("imu_rate_hz") && sensor_.imu_rate_hz != *imu_rate_hz)
      throw Error("imu_rate_hz = " + format_exact(*imu_rate_hz) +
                  " and sensor['imu_rate_hz'] = " + format_exact(sensor_.imu_rate_hz) + " disagree; give it once");
    py::dict rate;
    rate["imu_rate_hz"] = *imu_rate_hz;
    sensor_ = sensor_from_dict(rate, sensor_);  // the same checks as a sensor key
  }
  estimator_ = info_->make(values, sensor_);  // throws "<filter>: <reason>" when invalid
  params_ = info_->resolve(values, sensor_);
}

void Filter::reset(const py::object& q0) {
  // A q0 given is the attitude at the next sample; none is nothing known (an estimated
  // identity start, as a fresh filter's).
  const Quat q = q0.is_none() ? Quat::Identity() : quat_argument(q0, "q0");
  std::lock_guard lock(mutex_);
  estimator_->reset(q, q0.is_none() ? Start::kEstimated : Start::kGiven);
  steps_ = 0;
  last_t_s_ = std::numeric_limits<double>::quiet_NaN();
}

py::array_t<double> Filter::attitude() const {
  std::lock_guard lock(mutex_);
  return wxyz(estimator_->attitude());
}

py::array_t<double> Filter::update(const py::object& gyr, const py::object& acc, const py::object& mag,
                                   const py::object& mag_fresh, const py::object& t) {
  const std::vector<double> g = real_vector(gyr, "gyr", 3), a = real_vector(acc, "acc", 3);
  MargSample s;
  s.gyr = Vec3(g[0], g[1], g[2]);
  s.acc = Vec3(a[0], a[1], a[2]);
  if (!mag.is_none()) {
    const std::vector<double> m = real_vector(mag, "mag", 3);
    s.mag = Vec3(m[0], m[1], m[2]) * mag_scale_;  // µT, as the filter was built for
  }
  s.mag_fresh = mag_fresh.is_none() ? !mag.is_none() : is_true(mag_fresh);
  const std::optional<double> stamp = t.is_none() ? std::nullopt : std::optional(real_value(t, "t"));
  std::lock_guard lock(mutex_);
  s.t = stamp ? *stamp : default_time(steps_);
  // A stamp that is not finite or not after the previous update's since reset is the
  // caller's mistake, refused as the CSV reader refuses it (a filter would take a nominal
  // step for it, silently).
  if (const std::string why = time_stamp_problem(s.t, last_t_s_); !why.empty())
    throw Error("t (update " + std::to_string(steps_) + " since reset" +
                (stamp ? "" : ", the default updates since reset / imu_rate_hz") + "): " + why);
  estimator_->update(s);
  ++steps_;
  last_t_s_ = s.t;
  return wxyz(estimator_->attitude());
}

py::list Filter::diagnostic_signals() const { return described_list(estimator_->diagnostic_signals()); }

py::object Filter::run(const py::object& gyr_obj, const py::object& acc_obj, const py::object& mag_obj,
                       const py::object& fresh_obj, const py::object& t_obj, const py::object& q0_obj,
                       bool diagnostics) {
  const RealArray gyr = real_array(gyr_obj, "gyr", -1, 3);
  const py::ssize_t n = gyr.shape(0);
  const RealArray acc = real_array(acc_obj, "acc", n, 3);
  std::optional<RealArray> mag, t;
  std::optional<BoolArray> fresh;
  if (!mag_obj.is_none()) mag = real_array(mag_obj, "mag", n, 3);
  if (!fresh_obj.is_none()) fresh = bool_array(fresh_obj, "mag_fresh", n);
  if (!t_obj.is_none()) {
    t = real_array(t_obj, "t", n, 0);
    // Every stamp, before the filter sees any (time_stamp_problem: finite, increasing).
    const double* stamps = t->data();
    for (py::ssize_t i = 0; i < n; ++i)
      check_time_stamp(stamps[i], i > 0 ? stamps[i - 1] : std::numeric_limits<double>::quiet_NaN(), "t",
                       static_cast<std::size_t>(i));
  }
  const std::optional<Quat> q0 = q0_obj.is_none() ? std::nullopt : std::optional(quat_argument(q0_obj, "q0"));

  py::array_t<double> out({n, py::ssize_t{4}});
  const Arrays in{gyr.data(),
                  acc.data(),
                  mag ? mag->data() : nullptr,
                  fresh ? fresh->data() : nullptr,
                  t ? t->data() : nullptr,
                  static_cast<std::size_t>(n)};
  double* q_out = out.mutable_data();
  // The diagnostics: one (N,) array per signal, in the estimator's order, each value read after
  // the sample's update as core's DiagnosticTrace records them (runner.hpp).
  const std::span<const DiagnosticSignal> signals = estimator_->diagnostic_signals();
  std::vector<py::array_t<double>> columns;
  std::vector<double*> trace;
  columns.reserve(diagnostics ? signals.size() : 0);
  if (diagnostics)
    for (std::size_t k = 0; k < signals.size(); ++k) {
      columns.emplace_back(n);
      trace.push_back(columns.back().mutable_data());
    }
  {
    // The arrays stay referenced by this frame, so their buffers outlive the loop.
    py::gil_scoped_release release;
    std::lock_guard lock(mutex_);  // taken without the GIL: a second thread waits here
    run_locked(in, q0, q_out, trace);
  }
  if (!diagnostics) return out;
  py::dict by_name;
  for (std::size_t k = 0; k < signals.size(); ++k) by_name[signals[k].name] = columns[k];
  return py::make_tuple(out, by_name);
}

MargSample Filter::sample(const Arrays& in, std::size_t i) const {
  MargSample s;
  s.t = in.t ? in.t[i] : default_time(i);
  s.gyr = Vec3(in.gyr[3 * i], in.gyr[3 * i + 1], in.gyr[3 * i + 2]);
  s.acc = Vec3(in.acc[3 * i], in.acc[3 * i + 1], in.acc[3 * i + 2]);
  if (in.mag) s.mag = Vec3(in.mag[3 * i], in.mag[3 * i + 1], in.mag[3 * i + 2]) * mag_scale_;  // to µT
  s.mag_fresh = in.fresh ? in.fresh[i] : in.mag != nullptr;
  return s;
}

/// `--init first`: initial_attitude itself, on the samples up to the first usable
/// accelerometer reading (all it looks at), so a long run copies no trial.
Quat Filter::first_sample_attitude(const Arrays& in) const {
  Trial prefix;
  prefix.sensor = sensor_;
  for (std::size_t i = 0; i < in.n; ++i) {
    prefix.samples.push_back(sample(in, i));
    if (usable_vector(prefix.samples.back().acc)) break;
  }
  return initial_attitude(prefix, InitMode::kFirstSample);
}

/// run_estimator's loop (reset, then update and attitude per sample) over the arrays. The
/// samples are gathered a block at a time before the block is filtered: a sample built
/// just before the update that reads it costs up to 25 ns more per sample (madgwick 105
/// against 83 ns, measured), as the loads wait on the stores just made.
void Filter::run_locked(const Arrays& in, const std::optional<Quat>& q0, double* q_out,
                        const std::vector<double*>& trace) {
  if (in.n == 0) return;
  if (q0) estimator_->reset(*q0, Start::kGiven);
  else estimator_->reset(first_sample_attitude(in), Start::kEstimated);
  std::vector<double> row(trace.size());  // one sample's diagnostics
  constexpr std::size_t kBlock = 256;
  std::vector<MargSample> block(std::min(kBlock, in.n));
  for (std::size_t start = 0; start < in.n; start += kBlock) {
    const std::size_t end = std::min(in.n, start + kBlock);
    for (std::size_t i = start; i < end; ++i) block[i - start] = sample(in, i);
    for (std::size_t i = start; i < end; ++i) {
      estimator_->update(block[i - start]);
      const Quat q = estimator_->attitude();
      q_out[4 * i] = q.w();
      q_out[4 * i + 1] = q.x();
      q_out[4 * i + 2] = q.y();
      q_out[4 * i + 3] = q.z();
      if (!trace.empty()) {
        estimator_->read_diagnostics(row);
        for (std::size_t k = 0; k < row.size(); ++k) trace[k][i] = row[k];
      }
    }
  }
  steps_ = in.n;
  last_t_s_ = in.t ? in.t[in.n - 1] : default_time(in.n - 1);
}

}  // namespace afckf::python
