#pragma once
// afckf.Filter (a registered estimator run one sample at a time or over whole arrays) and
// afckf.filters() (the registry as Python data).

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include <cstddef>
#include <limits>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include "afckf/core/registry.hpp"
#include "afckf/core/types.hpp"
#include "conversions.hpp"

namespace afckf::python {

/// The registered filters with their parameter schemas (see filters()'s docstring).
py::list registry_list();

/// One registered estimator with its parameters and sensor description fixed, as the
/// command line builds it (FilterInfo::make after defaults, a parameter file and --set).
class Filter {
 public:
  Filter(const std::string& name, std::optional<double> imu_rate_hz, const py::dict& params, const py::dict& sensor,
         const py::object& params_file);

  const std::string& name() const { return info_->name; }
  const SensorDescription& sensor() const { return sensor_; }
  const ParamSet& params() const { return params_; }

  void reset(const py::object& q0);
  py::array_t<double> attitude() const;
  py::array_t<double> update(const py::object& gyr, const py::object& acc, const py::object& mag,
                             const py::object& mag_fresh, const py::object& t);
  /// The (N, 4) estimates; with `diagnostics`, the tuple (estimates, {signal: (N,) values}).
  py::object run(const py::object& gyr_obj, const py::object& acc_obj, const py::object& mag_obj,
                 const py::object& fresh_obj, const py::object& t_obj, const py::object& q0_obj, bool diagnostics);
  /// The estimator's diagnostic signals: [{name, unit, meaning}], in the order run() gives them.
  py::list diagnostic_signals() const;

 private:
  struct Arrays {
    const double* gyr;
    const double* acc;
    const double* mag;  // null: none (zero field, never fresh)
    const bool* fresh;  // null: fresh wherever mag is given
    const double* t;    // null: i / imu_rate_hz
    std::size_t n;
  };

  double default_time(std::size_t i) const { return static_cast<double>(i) / sensor_.imu_rate_hz; }
  MargSample sample(const Arrays& in, std::size_t i) const;
  Quat first_sample_attitude(const Arrays& in) const;
  // trace: empty, or one (N,) column per diagnostic signal to fill.
  void run_locked(const Arrays& in, const std::optional<Quat>& q0, double* q_out, const std::vector<double*>& trace);

  const FilterInfo* info_;
  SensorDescription sensor_;
  ParamSet params_;
  std::unique_ptr<Estimator> estimator_;
  std::size_t steps_ = 0;   // updates since the last reset: the default time stamp
  double mag_scale_ = 1.0;  // µT per 1 of the sensor's mag_unit (magnetometer_scale_to_uT)
  // The stamp of the last update, which the next must follow; NaN after reset.
  double last_t_s_ = std::numeric_limits<double>::quiet_NaN();
  mutable std::mutex mutex_;  // run() releases the GIL: one call at a time per filter
};

}  // namespace afckf::python
