// The Python module `afckf`: the registry, filters run one sample at a time or over whole
// arrays, the readers, the metrics, the simulator and the tuner, each calling the same C++
// the command line calls, so a result in Python is bit for bit the command line's. This file
// is the module's definition and its docstrings; the bindings are in filter.cpp (Filter,
// filters()), trials.cpp (read_trial, simulate, scenarios), metrics.cpp and tune.cpp, the
// conversions of what Python gives in conversions.cpp.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <optional>
#include <string>

#include "afckf/core/error.hpp"
#include "afckf/core/text.hpp"
#include "bindings.hpp"
#include "conversions.hpp"
#include "filter.hpp"

PYBIND11_MODULE(afckf, m) {
  namespace py = pybind11;
  using namespace afckf::python;
  m.doc() = R"doc(Attitude estimation with MARG sensors: the AFCKF, its baselines, the BROAD and CSV
readers, the metrics, the flight simulator and the tuner of the afckf C++ framework.

Quaternions are Hamilton, scalar first [w, x, y, z], body -> ENU; arrays are NumPy
float64, one row per sample. Results equal the command line's bit for bit.

Errors: what the C++ rejects (a file, a parameter, a filter name) raises afckf.Error (a
ValueError) with the message the command line prints after "afckf <command>: error: ";
malformed file contents raise its subclass afckf.InputError. Wrong array shapes raise
ValueError, wrong dtypes TypeError.)doc";

  // InputError registered last: pybind11 tries the translators last registered first, so
  // an InputError is raised as such and every other afckf::Error as Error.
  add_version(m);
  py::register_exception<afckf::Error>(m, "Error", PyExc_ValueError);
  py::register_exception<afckf::InputError>(m, "InputError", m.attr("Error"));
  m.attr("Error").attr("__doc__") = "What was given cannot be used (afckf::Error); the message names what and where.";
  m.attr("InputError").attr("__doc__") =
      "An input file is malformed (afckf::InputError); the message names file, line and column.";

  m.def("filters", &registry_list, R"doc(The registered filters, in registry order.

Returns a list of dicts: name, description, reference, uses_magnetometer (with the
defaults) and params, a list of each parameter's schema: name, kind ("real", "integer",
"boolean", "choice"), default (float, int, bool or a choice's label), lower, upper
(inclusive unless lower_open / upper_open is True), scale ("linear" or "log", how tuning explores it), unit, meaning, tunable
(whether tuning frees it by default), choices (labels of a choice) and input (the sensor
description or calibration quantity it is taken from when not given, or None).)doc");

  py::class_<Filter>(m, "Filter", R"doc(A registered filter, built as the command line builds it.

Filter(name, imu_rate_hz=None, params=None, sensor=None, params_file=None)

name: a registered filter (afckf.filters()); afckf.Error lists them when unknown.
params: {name: value}, applied like `afckf eval --set NAME.name=value` after the defaults
  and params_file: a number, a bool for a boolean, a str in the --set syntax ("true",
  a choice's label). Unknown names and values outside the bounds raise afckf.Error.
params_file: an INI parameter file (what `afckf tune` writes), like --params.
sensor: SensorDescription fields ({name: value}): imu_rate_hz, mag_rate_hz, has_mag,
  gyro_noise_rad_s, acc_noise_m_s2, mag_noise, gyro_range_rad_s, gravity_m_s2,
  earth_field_enu (3 values), field_norm, mag_unit; unknown keys raise afckf.Error.
  Defaults are SensorDescription's (imu_rate_hz 100; a magnetometer at the IMU rate when
  mag_rate_hz is 0; no field norm). A magnetometer reading given to update() or run() is
  used by every 9D filter whatever has_mag says; the parameter use_magnetometer=False is
  the one way to switch it off. A trial's sensor dict (read_trial(...)["sensor"]) gives
  the rates, noise and field norm the filters can use. Parameters the filter takes from
  the sensor description (noise sigmas) follow it unless params give them.
imu_rate_hz: shorthand for sensor["imu_rate_hz"].
sensor["mag_unit"] is the CSV header key's: "uT" (the default), "gauss" (or "G"), "nT",
  "mT", or "normalised" (or "normalized", with sensor["mag_norm_uT"], the uT that a norm of
  1 means). The mag given to update() and run() and the sensor's mag_noise,
  earth_field_enu and field_norm are in it, and converted to uT, which every filter
  assumes: Filter.sensor reports uT. Another unit raises afckf.Error listing these.

The filter starts at identity, as reset() does; run() and reset(q0) set the initial attitude.)doc")
      .def(py::init<const std::string&, std::optional<double>, const py::dict&, const py::dict&, const py::object&>(),
           py::arg("name"), py::arg("imu_rate_hz") = py::none(), py::arg("params") = py::dict(),
           py::arg("sensor") = py::dict(), py::arg("params_file") = py::none())
      .def("__repr__",
           [](const Filter& f) {
             return "afckf.Filter('" + f.name() + "', imu_rate_hz=" + afckf::format_exact(f.sensor().imu_rate_hz) +
                    ", has_mag=" + (f.sensor().has_mag ? "True" : "False") + ")";
           })
      .def_property_readonly("name", &Filter::name, "The registry name.")
      .def_property_readonly(
          "params", [](const Filter& f) { return params_to_dict(f.params()); },
          "{name: value} of every parameter the filter runs with (after the sensor description's inputs).")
      .def_property_readonly(
          "sensor", [](const Filter& f) { return sensor_to_dict(f.sensor()); }, "The sensor description, as a dict.")
      .def_property_readonly("attitude", &Filter::attitude, "The current attitude, [w, x, y, z] (shape (4,)).")
      .def("reset", &Filter::reset, py::arg("q0") = py::none(),
           R"doc(Restarts the filter at attitude q0 = [w, x, y, z] (normalised; identity when unusable).

A q0 given is the attitude at the next sample, as `--init truth` gives it: every filter
holds it from that sample on (a Kalman filter's attitude covariance starts at zero, vqf
starts settled). None (the default) is nothing known: identity, started as each filter's
paper starts from an estimate, free to move quickly to what the first samples say.

The next update() is the first sample: its time step is 0 and its default time stamp 0.)doc")
      .def("update", &Filter::update, py::arg("gyr"), py::arg("acc"), py::arg("mag") = py::none(),
           py::arg("mag_fresh") = py::none(), py::arg("t") = py::none(),
           R"doc(Consumes one sample and returns the attitude after it, [w, x, y, z].

gyr rad/s, acc m/s^2 (specific force), mag in the sensor's mag_unit (None: none), each 3
numbers; mag_fresh: whether mag is a new reading (default: mag is given); t: time stamp,
s (default: number of updates since reset / imu_rate_hz). A stamp that is not finite or
not after the previous update's since reset (or the last of run()) raises afckf.Error, and
the sample is not consumed.)doc")
      .def_property_readonly("diagnostic_signals", &Filter::diagnostic_signals,
                             R"doc(The filter's diagnostic signals: a list of dicts name, unit (SI; "1" when none),
meaning, in the order run(..., diagnostics=True) gives them (the columns `afckf eval
--trace` writes after the errors). Empty for a filter that publishes none.)doc")
      .def("run", &Filter::run, py::arg("gyr"), py::arg("acc"), py::arg("mag") = py::none(),
           py::arg("mag_fresh") = py::none(), py::arg("t") = py::none(), py::arg("q0") = py::none(),
           py::kw_only(), py::arg("diagnostics") = false,
           R"doc(Runs the filter over arrays and returns the attitude after each sample, (N, 4) w, x, y, z.

gyr, acc, mag: (N, 3) arrays (anything convertible to float64: lists, integer or float32
arrays); mag None: no magnetometer. mag_fresh: (N,) flags, bool or 0/1 (default: every
sample fresh when mag is given; another number raises afckf.Error naming the index). t: (N,) time stamps, s (default: i / imu_rate_hz).
A stamp that is not finite or not after the one before raises afckf.Error naming its index and value.
q0: the initial attitude [w, x, y, z], given as `afckf eval --init truth` gives it (every
filter holds it from the first sample on); None starts as `afckf eval --init first` does,
from the first usable accelerometer sample and the last fresh magnetometer sample up to it,
an estimate each filter may revise quickly.

diagnostics=True returns (q, {signal: (N,) values}) instead: the filter's diagnostic
signals (Filter.diagnostic_signals) after each sample, as `afckf eval --trace` writes them
({} for a filter that publishes none); the estimates are the same.

The filter is reset first and keeps its state after the last sample. The GIL is released
while it runs. The result equals `afckf eval --estimates` on the same trial bit for bit.)doc");

  m.def("read_trial", &read_trial_py, py::arg("path"),
        R"doc(Reads a trial: the project's CSV (.csv) or a BROAD HDF5 file (.hdf5, .h5).

Returns a dict: name, source, t (N,), gyr, acc, mag (N, 3), mag_fresh (N,) bool, truth
(N, 4) w, x, y, z or None, eval (N,) bool (True where errors count), sensor (the sensor
description, as Filter's sensor argument takes it) and metadata (other header keys).
Raises afckf.InputError with "<file>:<line>:<column>: ..." on malformed contents, afckf.Error
when the file cannot be read.)doc");

  m.def("metrics", &metrics_py, py::arg("q_est"), py::arg("q_ref"), py::arg("eval_mask") = py::none(),
        R"doc(Error metrics of estimates against a reference, as `afckf eval --format json` gives them.

q_est, q_ref: (N, 4) w, x, y, z; eval_mask: (N,) flags of the samples that count (None:
all; numbers other than 0 and 1 raise afckf.Error). Returns {"status", "samples",
"failed_samples", "roll_rms_deg", "pitch_rms_deg", "yaw_rms_deg", "roll_var_deg2",
"pitch_var_deg2", "yaw_var_deg2", "total_rmse_deg", "heading_rmse_deg",
"inclination_rmse_deg"}: the keys and numbers of one entry of the command's "results" and
the columns of its CSV (a value that is not finite is None, as JSON null). Paper: RMS and
population variance of the Z-Y-X Euler errors, deg; BROAD: total, heading and inclination
RMSE, deg. A marked estimate with a non-finite component is a failed estimate, never a
score: status is then "filter_failed", failed_samples counts them and every metric is None
(status "ok" and failed_samples 0 otherwise). A marked reference or a finite marked
estimate that is no unit quaternion (norm 1 within 1e-3; zero included) raises afckf.Error
naming the array and row. Raises ValueError when no sample is marked.)doc");

  m.def("metric_fields", &metric_fields_py, R"doc(The metrics metrics() reports, in the order of every output.

A list of dicts: name (the key of metrics(), the JSON key and CSV column of `afckf eval`),
unit ("deg", or "deg2" for a variance) and meaning (one line). Roll, pitch and yaw RMS,
their variances (the paper's), then BROAD's total, heading and inclination RMSE.)doc");

  m.def("errors", &errors_py, py::arg("q_est"), py::arg("q_ref"),
        R"doc(Per-sample errors of estimates against a reference, deg, as `afckf eval --trace` writes them.

q_est, q_ref: (N, 4) w, x, y, z. Returns a dict of (N,) arrays: total, heading,
inclination (BROAD: q_err = q_est * conj(q_ref), total 2 acos|w|, heading 2 atan(|z|/|w|),
inclination 2 acos(sqrt(w^2 + z^2))) and roll, pitch, yaw (Z-Y-X Euler est - ref, wrapped
to (-180, 180]). metrics() is their RMS over the samples that count. A row where either
quaternion has a non-finite component (a failed estimate, a gap in the truth) gives NaN; a
finite row that is no unit quaternion (norm 1 within 1e-3) raises afckf.Error naming the
array and row.)doc");

  m.def("simulate", &simulate_py, py::arg("scenario") = "damaged-rotor", py::arg("seed") = 1,
        py::arg("duration") = py::none(), R"doc(A simulated flight, as `afckf simulate` makes it.

simulate(scenario="damaged-rotor", seed=1, duration=None, **keys)

scenario: see afckf.scenarios(); seed: 0 to 2^53; duration: s (the key duration_s);
keys: scenario keys to override (`--set key=value`), numbers, bools or text.
Returns read_trial's dict plus truth_constants ({name: value}: sensor errors, lever arm,
centrifugal constants, flight statistics), position_m and angular_rate_rad_s (N, 3).
The same arguments give bitwise the same flight. Unknown keys raise ValueError listing
the valid ones. The GIL is released while it runs.)doc");

  m.def("scenarios", &scenarios_py, R"doc(The simulator's scenarios, as `afckf simulate --list` prints them.

A list of dicts: name, description and keys, each key a dict of name, default (its text
in that scenario), unit, meaning, kind ("real", "integer", "boolean", "choice") and the
bounds lower and upper (in the unit shown; inclusive unless lower_open / upper_open is
True: "> 0" is lower 0 with lower_open).)doc");

  m.def("tune", &tune_py, py::arg("filter"), py::arg("train"), py::arg("test") = py::none(),
        py::arg("metric") = "paper", py::arg("weights") = py::none(), py::arg("algorithm") = "direct+bobyqa",
        py::arg("max_evals") = 800, py::arg("max_time") = 480.0, py::arg("global_fraction") = 0.6, py::arg("seed") = 1,
        py::arg("threads") = 0u, py::arg("init") = "first", py::arg("fix") = py::none(), py::arg("free") = py::none(),
        py::arg("bounds") = py::none(), py::arg("folds") = 0,
        R"doc(Tunes one filter's parameters against ground truth, as `afckf tune --filter NAME` does.

The arguments are the command's options: train, test: lists of trials, each a path or a
trial dict (read_trial's or simulate's; sim: specs are the command line's); metric:
"paper", "broad-total", "broad-heading-inclination" or "inclination"; weights: "a,b,c" or a
list; algorithm: "GLOBAL+LOCAL", "GLOBAL" or "LOCAL" (direct, crs2, mlsl; bobyqa, sbplx);
max_evals (defaults included), max_time (s), global_fraction, seed, threads (0: all cores),
init ("first" or "truth"), fix ({name: value} or ["name=value"]), free ([names] or "a,b"),
bounds ({name: (lo, hi)} or ["name=LO:HI"]), folds (0, or K >= 2 for cross-validation).

Returns a dict: best and initial ({name: value}, Filter's params form), initial_train,
best_train, initial_test, best_test (None without test trials), their per-trial values,
evaluations and their split, elapsed_s, the phases' terminations, free_parameters, trace
(one dict per evaluation), best_ini (the NAME.ini the command writes), report
(NAME.report.md), brief (the line it prints) and cross_validation (None, or the folds'
results). With the same seed and a run that ends on its evaluation budget the result is
the command's. The GIL is released while it runs.)doc");
}
