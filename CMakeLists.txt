cmake_minimum_required(VERSION 3.25)
project(afckf VERSION 0.1.0 LANGUAGES C CXX
        DESCRIPTION "Attitude estimation with MARG sensors: the AFCKF and its baselines")

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(AFCKF_NATIVE "Compile with -march=native (off: portable binaries, the default)" OFF)
option(AFCKF_BUILD_TESTS "Build the Catch2 test suite" ON)
option(AFCKF_WERROR "Treat compiler warnings in the project's code as errors" ON)
option(AFCKF_SANITIZE "Compile and link the project's targets with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(AFCKF_BUILD_FUZZERS "Build the libFuzzer targets of tests/fuzz (clang only; implies AFCKF_SANITIZE)" OFF)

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
target_compile_options(afckf_options INTERFACE -Wall -Wextra)
if(AFCKF_WERROR)
  target_compile_options(afckf_options INTERFACE -Werror)
endif()
if(AFCKF_BUILD_FUZZERS)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "AFCKF_BUILD_FUZZERS needs clang's libFuzzer: configure with "
                        "-DCMAKE_C_COMPILER=clang-14 -DCMAKE_CXX_COMPILER=clang++-14 (scripts/fuzz.sh does)")
  endif()
  # Coverage instrumentation (no libFuzzer main) in every project target, so the fuzzers are
  # guided by the code of the readers they call, not only by their own few lines.
  target_compile_options(afckf_options INTERFACE -fsanitize=fuzzer-no-link)
endif()
if(AFCKF_SANITIZE OR AFCKF_BUILD_FUZZERS)
  # Every project target links afckf_options, so they all get the runtime checks; a UB
  # report aborts (no recovery) so that the test that triggered it fails.
  set(afckf_sanitize_flags -fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  target_compile_options(afckf_options INTERFACE ${afckf_sanitize_flags})
  target_link_options(afckf_options INTERFACE ${afckf_sanitize_flags})
endif()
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
if(AFCKF_BUILD_FUZZERS)
  add_subdirectory(tests/fuzz)
endif()
