add_library(afckf_core
  src/params.cpp
  src/registry.cpp
  src/io_common.cpp
  src/output.cpp
  src/io_csv.cpp
  src/io_broad.cpp
  src/metrics.cpp
  src/runner.cpp
  src/synthetic.cpp
  src/calibration.cpp
  src/text.cpp
  src/parallel.cpp
  src/progress.cpp
)
target_include_directories(afckf_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(afckf_core
  PUBLIC Eigen3::Eigen
  PRIVATE afckf_options hdf5::hdf5_cpp hdf5::hdf5)
target_compile_features(afckf_core PUBLIC cxx_std_20)
find_package(Threads REQUIRED)
target_link_libraries(afckf_core PUBLIC Threads::Threads)
