#pragma once
// Python ⇄ C++ conversions of the module: NumPy arrays checked for shape and dtype, the
// sensor description and trials as dicts, parameter values as Python objects. Everything
// the user gives is checked here, once, so the C++ below sees only valid shapes.

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "afckf/core/params.hpp"
#include "afckf/core/types.hpp"

namespace afckf::python {

namespace py = pybind11;

/// A C-contiguous float64 array, converted (copied) only when the input is not one already.
using RealArray = py::array_t<double, py::array::c_style | py::array::forcecast>;
using BoolArray = py::array_t<bool, py::array::c_style | py::array::forcecast>;

/// `obj` as a C-contiguous float64 array of shape (rows, cols), or (rows,) when cols is 0;
/// rows −1 accepts any number of rows. Integer and floating dtypes convert; any other dtype
/// (complex, bool, strings, objects) raises TypeError, a wrong shape ValueError, both naming
/// `name`.
RealArray real_array(py::handle obj, const std::string& name, py::ssize_t rows, py::ssize_t cols);
/// The same for a flag per sample (bool, or the numbers 0 and 1), shape (rows,); any other
/// number raises afckf.Error naming `name` and the index.
BoolArray bool_array(py::handle obj, const std::string& name, py::ssize_t rows);

/// A path given as str or os.PathLike.
std::string path_text(py::handle path);

/// The seed rule of `afckf simulate --seed` and `tune --seed`: a whole number in [0, 2^53]
/// (any integer, no bool and no float: TypeError; out of range: afckf.Error, naming `name`).
std::uint64_t seed_argument(const py::object& seed, const std::string& name);

/// Python's truth of `obj` (bool(obj)).
bool is_true(py::handle obj);

/// Exactly `n` real numbers from a sequence or array (a quaternion w,x,y,z; a 3-vector).
std::vector<double> real_vector(py::handle obj, const std::string& name, std::size_t n);

/// A float from a Python number (int, float, NumPy scalar); TypeError naming `name` otherwise.
double real_value(py::handle obj, const std::string& name);

/// The SensorDescription fields as a dict (earth_field_enu a 3-tuple), and back: `base` with the
/// keys of `d` set. An unknown key, a value of the wrong type or one the CSV reader would refuse
/// (a rate that is not positive, a negative noise) raises afckf.Error naming the key.
/// `mag_unit` (and `mag_norm_uT`) mean what the CSV header keys mean
/// (magnetometer_scale_to_uT): the magnetometer quantities `d` gives (mag_noise,
/// earth_field_enu, field_norm) are converted to µT, the result says mag_unit "uT", and
/// `*mag_scale_to_uT` (when given) is set to the factor the caller multiplies the readings by
/// (1 when `d` gives no unit: `base` is µT).
py::dict sensor_to_dict(const SensorDescription& s);
SensorDescription sensor_from_dict(const py::dict& d, SensorDescription base = {}, double* mag_scale_to_uT = nullptr);

/// afckf.Error "<name>[<i>]: <why>" (the why quotes the stamp) unless `t` may follow `previous` as a time stamp
/// (time_stamp_problem, io.hpp: finite, strictly after; NaN `previous`: the first).
void check_time_stamp(double t, double previous, const std::string& name, std::size_t i);

/// The text a parameter value gives to ParamSet::apply_assignment, so that a value from Python
/// is read exactly like `--set`: bool → true/false, str as it is, a number → its shortest exact
/// decimal.
std::string param_text(py::handle value, const std::string& name);
/// Applies `params` (name → value) to `values` as the command line's `--set` does
/// (ParamSource::kCommandLine, "params" as the place in messages).
void apply_params(ParamSet& values, const py::dict& params);
/// A parameter value as Python has it: float (real), int (integer), bool (boolean), str (a
/// choice's label).
py::object param_value(const ParamSpec& spec, double value);
/// name → param_value for every parameter of `values`, in schema order.
py::dict params_to_dict(const ParamSet& values);

/// A trial as a dict of NumPy arrays (see read_trial's docstring).
py::dict trial_to_dict(const Trial& trial);
/// A trial from such a dict (or any dict with at least gyr and acc); keys the dict may hold
/// besides those read here (simulate's truth constants, positions) are ignored. `name`
/// names it in messages when the dict has no "name". Its time stamps are checked as the CSV
/// reader checks them, and its magnetometer converted to µT from the sensor's mag_unit.
Trial trial_from_dict(const py::dict& d, const std::string& name);

/// [{"name", "unit", "meaning"}, ...] of a list of descriptions with those members (a
/// filter's DiagnosticSignal, a MetricField), in their order.
template <class Items>
pybind11::list described_list(const Items& items) {
  pybind11::list out;
  for (const auto& item : items) {
    pybind11::dict d;
    d["name"] = item.name;
    d["unit"] = item.unit;
    d["meaning"] = item.meaning;
    out.append(d);
  }
  return out;
}

}  // namespace afckf::python
