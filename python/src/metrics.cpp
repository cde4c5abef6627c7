// metrics(): core's scoring of estimates (score_estimates) over NumPy arrays, as
// `afckf eval --format json` reports it; errors(): core's per-sample error angles, as
// `afckf eval --trace` writes them.
#include <pybind11/stl.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <iterator>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include "afckf/core/error.hpp"
#include "afckf/core/io.hpp"
#include "afckf/core/metrics.hpp"
#include "afckf/core/rotation.hpp"
#include "afckf/core/text.hpp"
#include "bindings.hpp"
#include "conversions.hpp"

namespace afckf::python {

namespace {

/// A metric value as `afckf eval --format json` writes it: a number, or null (None) when not finite.
py::object json_number(double v) { return std::isfinite(v) ? py::object(py::float_(v)) : py::object(py::none()); }

/// afckf::Error naming row i of `name` unless it is a unit quaternion within `tolerance`;
/// with `nan_allowed`, a row with a non-finite component passes (a failed estimate, which the
/// metrics count, metrics.hpp).
void check_quaternion_row(const double* q, py::ssize_t i, const char* name, bool nan_allowed) {
  const Quat quat(q[0], q[1], q[2], q[3]);
  const bool finite = quat.coeffs().allFinite();
  if (!finite && nan_allowed) return;
  if (finite && std::abs(quat.norm() - 1.0) <= kTruthNormTolerance) return;
  throw Error(std::string(name) + "[" + std::to_string(i) + "] = (" + format_exact(q[0]) + ", " + format_exact(q[1]) +
              ", " + format_exact(q[2]) + ", " + format_exact(q[3]) + ")" +
              (finite ? " has norm " + format_exact(quat.norm()) : std::string(" is not finite")) +
              ": expected a unit quaternion w, x, y, z (norm 1 within " + format_exact(kTruthNormTolerance) + ")");
}

}  // namespace

py::dict metrics_py(const py::object& est_obj, const py::object& ref_obj, const py::object& mask_obj) {
  const RealArray est = real_array(est_obj, "q_est", -1, 4);
  const py::ssize_t n = est.shape(0);
  const RealArray ref = real_array(ref_obj, "q_ref", n, 4);
  std::optional<BoolArray> mask;
  if (!mask_obj.is_none()) mask = bool_array(mask_obj, "eval_mask", n);
  const double *e = est.data(), *r = ref.data();
  const bool* m = mask ? mask->data() : nullptr;
  // The samples that count: a reference must be a unit quaternion there (a trial's truth may
  // be NaN where it marks none); an estimate too, or NaN: a filter that failed there.
  for (py::ssize_t i = 0; i < n; ++i)
    if (m == nullptr || m[i]) {
      check_quaternion_row(r + 4 * i, i, "q_ref", false);
      check_quaternion_row(e + 4 * i, i, "q_est", true);
    }
  ErrorMetrics result;
  {
    py::gil_scoped_release release;
    // Core's scoring of estimates (what every command's evaluation uses), over copies of the
    // arrays; a reference row is read only where the mask marks it.
    std::vector<Quat> estimates, references;
    std::vector<std::uint8_t> evaluated;
    estimates.reserve(static_cast<std::size_t>(n));
    references.reserve(static_cast<std::size_t>(n));
    for (py::ssize_t i = 0; i < n; ++i) {
      estimates.emplace_back(e[4 * i], e[4 * i + 1], e[4 * i + 2], e[4 * i + 3]);
      references.emplace_back(r[4 * i], r[4 * i + 1], r[4 * i + 2], r[4 * i + 3]);
      if (m != nullptr) evaluated.push_back(m[i] ? 1 : 0);
    }
    result = score_estimates(estimates, references, evaluated);
  }
  // The keys of metrics_json (experiments/src/common/cli_common.cpp) and the CSV's columns:
  // metric_fields() names every metric once.
  py::dict d;
  d["status"] = metrics_status(result);
  d["samples"] = result.samples;
  d["failed_samples"] = result.failed_samples;
  for (const MetricField& f : metric_fields()) d[f.name] = json_number(f.value(result));
  return d;
}

py::list metric_fields_py() { return described_list(metric_fields()); }

py::dict errors_py(const py::object& est_obj, const py::object& ref_obj) {
  const RealArray est = real_array(est_obj, "q_est", -1, 4);
  const py::ssize_t n = est.shape(0);
  const RealArray ref = real_array(ref_obj, "q_ref", n, 4);
  const double *e = est.data(), *r = ref.data();
  // A row with a non-finite component (a failed estimate, a truth gap) has no error: NaN,
  // set here since the arithmetic would not give it (acos(min(1, NaN)) is 0). Any other row
  // must be a unit quaternion.
  for (py::ssize_t i = 0; i < n; ++i) {
    check_quaternion_row(r + 4 * i, i, "q_ref", true);
    check_quaternion_row(e + 4 * i, i, "q_est", true);
  }
  static constexpr const char* kNames[] = {"total", "heading", "inclination", "roll", "pitch", "yaw"};
  std::vector<py::array_t<double>> columns;
  std::vector<double*> out;
  columns.reserve(std::size(kNames));
  for (std::size_t k = 0; k < std::size(kNames); ++k) {
    columns.emplace_back(n);
    out.push_back(columns.back().mutable_data());
  }
  {
    py::gil_scoped_release release;
    for (py::ssize_t i = 0; i < n; ++i) {
      const Quat q(e[4 * i], e[4 * i + 1], e[4 * i + 2], e[4 * i + 3]);
      const Quat q_ref(r[4 * i], r[4 * i + 1], r[4 * i + 2], r[4 * i + 3]);
      double v[6];
      if (q.coeffs().allFinite() && q_ref.coeffs().allFinite()) {
        // core's per-sample errors, in degrees as format_trace_csv writes them.
        const BroadErrors b = broad_errors(q, q_ref);
        const AxisTriple eu = euler_errors(q, q_ref);
        const double rad[6] = {b.total, b.heading, b.inclination, eu.roll, eu.pitch, eu.yaw};
        for (std::size_t k = 0; k < 6; ++k) v[k] = rad[k] * kDegPerRad;
      } else {
        std::fill(v, v + 6, std::numeric_limits<double>::quiet_NaN());
      }
      for (std::size_t k = 0; k < 6; ++k) out[k][i] = v[k];
    }
  }
  py::dict d;
  for (std::size_t k = 0; k < std::size(kNames); ++k) d[kNames[k]] = columns[k];
  return d;
}

}  // namespace afckf::python
