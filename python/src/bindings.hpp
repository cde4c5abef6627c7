#pragma once
// The functions afckf_module.cpp binds (beside filter.hpp's Filter and registry_list), each
// calling the C++ the command line calls; their docstrings are in afckf_module.cpp.

#include <pybind11/pybind11.h>

#include <string>

namespace afckf::python {

namespace py = pybind11;

// trials.cpp
py::dict read_trial_py(const py::object& path_obj);
py::dict simulate_py(const std::string& scenario, const py::object& seed_obj, const py::object& duration,
                     const py::kwargs& keys);
py::list scenarios_py();

// metrics.cpp
py::dict metrics_py(const py::object& est_obj, const py::object& ref_obj, const py::object& mask_obj);
py::list metric_fields_py();
py::dict errors_py(const py::object& est_obj, const py::object& ref_obj);

// version.cpp: __version__, __commit__
void add_version(py::module_& m);

// tune.cpp
py::dict tune_py(const std::string& filter, const py::object& train_obj, const py::object& test_obj,
                 const std::string& metric, const py::object& weights, const std::string& algorithm, int max_evals,
                 double max_time, double global_fraction, const py::object& seed, unsigned threads,
                 const std::string& init, const py::object& fix, const py::object& free, const py::object& bounds,
                 int folds);

}  // namespace afckf::python
