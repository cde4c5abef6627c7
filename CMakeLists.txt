cmake_minimum_required(VERSION 3.25)
project(afckf VERSION 0.1.0 LANGUAGES C CXX
        DESCRIPTION "Attitude estimation with MARG sensors: the AFCKF and its baselines")

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(AFCKF_NATIVE "Compile with -march=native (off: portable binaries, the default)" OFF)
option(AFCKF_BUILD_TESTS "Build the Catch2 test suite" ON)
option(AFCKF_BUILD_PYTHON "Build the Python module afckf (pybind11; fails naming what to install when missing)" ON)

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(Ceres REQUIRED)
find_package(NLopt REQUIRED)
find_package(benchmark REQUIRED)
find_package(Boost REQUIRED COMPONENTS program_options)
find_package(HDF5 REQUIRED COMPONENTS C CXX)
find_package(Threads REQUIRED)

# Project-wide compile settings live on an interface target that each project target links
# privately: no global flags, and third-party headers stay SYSTEM (imported targets are).
add_library(afckf_options INTERFACE)
target_compile_features(afckf_options INTERFACE cxx_std_20)
target_compile_options(afckf_options INTERFACE -Wall -Wextra -Werror)
if(AFCKF_NATIVE)
  target_compile_options(afckf_options INTERFACE -march=native)
endif()

add_subdirectory(core)
add_subdirectory(filters)
add_subdirectory(sim)
add_subdirectory(identification)
add_subdirectory(tuning)
add_subdirectory(experiments)
add_subdirectory(bench)
if(AFCKF_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(AFCKF_BUILD_PYTHON)
  add_subdirectory(python)
endif()
