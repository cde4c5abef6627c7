# 3.20: the first CMake whose FindHDF5 documents the imported targets (hdf5::hdf5,
# hdf5::hdf5_cpp) the BROAD reader links; the Python module's FindPython component
# Development.Module needs 3.18, and nothing else here more than 3.16.
cmake_minimum_required(VERSION 3.20)
project(afckf VERSION 0.1.0 LANGUAGES C CXX
        DESCRIPTION "Attitude estimation with MARG sensors: the AFCKF and its baselines")

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

# The parts. core and filters (the estimators and their registry) need Eigen alone; every
# other part brings its own dependencies and can be switched off. The defaults build
# everything; with all of these OFF, a configure and build needs only Eigen.
option(AFCKF_BUILD_IO "BROAD HDF5 reader, afckf::io (HDF5)" ON)
option(AFCKF_BUILD_SIM "flight and sensor simulator, afckf::sim" ON)
option(AFCKF_BUILD_IDENTIFICATION "calibration from data, afckf::identification (Ceres)" ON)
option(AFCKF_BUILD_TUNING "parameter tuning, afckf::tuning (NLopt)" ON)
option(AFCKF_BUILD_BENCH "per-step benchmarks, afckf_bench (Google Benchmark)" ON)
option(AFCKF_BUILD_TOOLS "the afckf command line (needs every part above; Boost.Program_options, nlohmann-json)" ON)
option(AFCKF_BUILD_TESTS "the Catch2 test suite (needs every part)" ON)
option(AFCKF_NATIVE "Compile with -march=native (off: portable binaries, the default)" OFF)
option(AFCKF_BUILD_PYTHON "the Python module afckf (pybind11, NumPy; needs io, sim, tuning)" ON)
option(AFCKF_WERROR "Treat compiler warnings in the project's code as errors" ON)
option(AFCKF_SANITIZE "Compile and link the project's targets with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(AFCKF_BUILD_FUZZERS "Build the libFuzzer targets of tests/fuzz (clang only; implies AFCKF_SANITIZE)" OFF)

# What a part needs of the others, checked here so that a wrong combination fails at once
# with the option to change rather than with a missing target later.
set(_afckf_parts IO SIM IDENTIFICATION TUNING BENCH)
foreach(_needs IN ITEMS TOOLS TESTS)
  if(AFCKF_BUILD_${_needs})
    foreach(_part IN LISTS _afckf_parts)
      if(NOT AFCKF_BUILD_${_part})
        message(FATAL_ERROR "AFCKF_BUILD_${_needs}=ON needs AFCKF_BUILD_${_part}=ON "
                            "(or set AFCKF_BUILD_${_needs}=OFF)")
      endif()
    endforeach()
  endif()
endforeach()
if(AFCKF_BUILD_PYTHON)
  foreach(_part IN ITEMS IO SIM TUNING)
    if(NOT AFCKF_BUILD_${_part})
      message(FATAL_ERROR "AFCKF_BUILD_PYTHON=ON needs AFCKF_BUILD_${_part}=ON (or set AFCKF_BUILD_PYTHON=OFF)")
    endif()
  endforeach()
endif()
if(AFCKF_BUILD_TESTS AND NOT AFCKF_BUILD_TOOLS)
  message(FATAL_ERROR "AFCKF_BUILD_TESTS=ON needs AFCKF_BUILD_TOOLS=ON (the tests run the command line)")
endif()

include(GNUInstallDirs)

# Project-wide compile settings live on an interface target that each project target links
# privately: no global flags, and third-party headers stay SYSTEM (imported targets are).
# It is installed with the libraries only because static libraries name their private
# link dependencies in the exported targets.
add_library(afckf_options INTERFACE)
target_compile_features(afckf_options INTERFACE cxx_std_20)
# Build flags only: the installed (exported) afckf_options carries none to a consumer.
target_compile_options(afckf_options INTERFACE $<BUILD_INTERFACE:-Wall -Wextra>)
if(AFCKF_WERROR)
  target_compile_options(afckf_options INTERFACE $<BUILD_INTERFACE:-Werror>)
endif()
if(AFCKF_BUILD_FUZZERS)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "AFCKF_BUILD_FUZZERS needs clang's libFuzzer: configure with "
                        "-DCMAKE_C_COMPILER=clang-14 -DCMAKE_CXX_COMPILER=clang++-14 (scripts/fuzz.sh does)")
  endif()
  # Coverage instrumentation (no libFuzzer main) in every project target, so the fuzzers are
  # guided by the code of the readers they call, not only by their own few lines.
  target_compile_options(afckf_options INTERFACE $<BUILD_INTERFACE:-fsanitize=fuzzer-no-link>)
endif()
if(AFCKF_SANITIZE OR AFCKF_BUILD_FUZZERS)
  # Every project target links afckf_options, so they all get the runtime checks; a UB
  # report aborts (no recovery) so that the test that triggered it fails.
  set(afckf_sanitize_flags -fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  target_compile_options(afckf_options INTERFACE "$<BUILD_INTERFACE:${afckf_sanitize_flags}>")
  target_link_options(afckf_options INTERFACE "$<BUILD_INTERFACE:${afckf_sanitize_flags}>")
endif()
if(AFCKF_NATIVE)
  target_compile_options(afckf_options INTERFACE $<BUILD_INTERFACE:-march=native>)
endif()
install(TARGETS afckf_options EXPORT afckfTargets)

# An installed part of the package, called from its folder: afckf::NAME for the other parts
# and for consumers, its headers (the folder's include/) at build and install time, and its
# library and headers installed and exported with the package.
function(afckf_export_part target name)
  add_library(afckf::${name} ALIAS ${target})
  set_target_properties(${target} PROPERTIES EXPORT_NAME ${name})
  target_include_directories(${target} PUBLIC
    $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
    $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
  install(TARGETS ${target} EXPORT afckfTargets)
  install(DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}/include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
endfunction()

add_subdirectory(core)
add_subdirectory(core/output)
add_subdirectory(filters)
foreach(_part IN ITEMS io sim identification tuning bench)
  string(TOUPPER ${_part} _option)
  if(AFCKF_BUILD_${_option})
    if(_part STREQUAL "io")
      add_subdirectory(core/io)
    else()
      add_subdirectory(${_part})
    endif()
  endif()
endforeach()
if(AFCKF_BUILD_TOOLS)
  add_subdirectory(experiments)
endif()
if(AFCKF_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(AFCKF_BUILD_PYTHON)
  add_subdirectory(python)
endif()
# The fuzz targets: libFuzzer executables, or in the ordinary build their replays of
# tests/fuzz/regressions/ (which read through the command line's library, so need the tools).
if(AFCKF_BUILD_FUZZERS OR (AFCKF_BUILD_TESTS AND AFCKF_BUILD_TOOLS AND AFCKF_BUILD_IO))
  add_subdirectory(tests/fuzz)
endif()

# The CMake package: find_package(afckf) gives afckf::core, afckf::output, afckf::filters and whichever
# of afckf::io, afckf::sim, afckf::identification, afckf::tuning were built.
include(CMakePackageConfigHelpers)
set(AFCKF_INSTALL_CMAKEDIR ${CMAKE_INSTALL_LIBDIR}/cmake/afckf)
install(EXPORT afckfTargets NAMESPACE afckf:: DESTINATION ${AFCKF_INSTALL_CMAKEDIR})
configure_package_config_file(cmake/afckfConfig.cmake.in ${CMAKE_CURRENT_BINARY_DIR}/afckfConfig.cmake
                              INSTALL_DESTINATION ${AFCKF_INSTALL_CMAKEDIR})
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/afckfConfigVersion.cmake
                                 COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/afckfConfig.cmake ${CMAKE_CURRENT_BINARY_DIR}/afckfConfigVersion.cmake
        DESTINATION ${AFCKF_INSTALL_CMAKEDIR})
