# afckf::core: types, rotations, the estimator contract and registry, parameters, metrics,
# the runner, calibration, the project's CSV (read, and formatted as text) and the record of
# the run's inputs. Needs Eigen alone; writes no file (the writers are afckf::output's,
# core/output/, which scripts/test.sh checks core does not reference).
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(Threads REQUIRED)

add_library(afckf_core
  src/params.cpp
  src/registry.cpp
  src/io_common.cpp
  src/inputs.cpp
  src/io_csv.cpp
  src/metrics.cpp
  src/statistics.cpp
  src/runner.cpp
  src/evaluation.cpp
  src/synthetic.cpp
  src/calibration.cpp
  src/text.cpp
  src/parallel.cpp
  src/progress.cpp
)
target_compile_features(afckf_core PUBLIC cxx_std_20)
target_link_libraries(afckf_core
  PUBLIC Eigen3::Eigen Threads::Threads
  PRIVATE afckf_options)
afckf_export_part(afckf_core core)
