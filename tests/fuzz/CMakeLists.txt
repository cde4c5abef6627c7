# libFuzzer targets (scripts/fuzz.sh builds and runs them): one executable per input format,
# since libFuzzer drives one entry point per binary. With AFCKF_BUILD_FUZZERS=ON and clang;
# the top-level CMakeLists then compiles every project target with ASan, UBSan and
# libFuzzer's coverage instrumentation, so the readers these link are checked and guided too.
# Without it (the ordinary build with tests), each target is built with replay_main.cpp and
# ctest replays the kept inputs of regressions/.

find_package(HDF5 REQUIRED COMPONENTS C)

# The targets and the libraries each reads through (TARGET=LIB,LIB): one list for the
# fuzzers and their replays.
set(afckf_fuzz_targets
  csv_trial=afckf_core
  broad_hdf5=afckf_io
  hdf5_links=afckf_io,hdf5::hdf5
  params_ini=afckf_core,afckf_filters
  calibration_ini=afckf_core
  trial_spec=afckf_experiments
  trials_json=afckf_experiments
  sweep_folder=afckf_experiments
  script_names=afckf_experiments)

foreach(_entry IN LISTS afckf_fuzz_targets)
  string(REPLACE "=" ";" _parts "${_entry}")
  list(GET _parts 0 _target)
  list(GET _parts 1 _libs)
  string(REPLACE "," ";" _libs "${_libs}")
  if(AFCKF_BUILD_FUZZERS)
    # A fuzz target: libFuzzer's main and its instrumentation at link time.
    add_executable(fuzz_${_target} fuzz_${_target}.cpp)
    target_include_directories(fuzz_${_target} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
    target_link_libraries(fuzz_${_target} PRIVATE afckf_options ${_libs})
    target_compile_options(fuzz_${_target} PRIVATE -fsanitize=fuzzer)
    target_link_options(fuzz_${_target} PRIVATE -fsanitize=fuzzer)
  else()
    # The ordinary build: the same target with replay_main.cpp, run by ctest over
    # regressions/TARGET/ (every finding of a fuzz run and every hand-made reproducer of a
    # reported defect is kept there), so CI checks them without clang or fuzzing.
    add_executable(afckf_replay_${_target} fuzz_${_target}.cpp replay_main.cpp)
    target_include_directories(afckf_replay_${_target} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
    target_link_libraries(afckf_replay_${_target} PRIVATE afckf_options ${_libs})
    set(_inputs ${CMAKE_CURRENT_SOURCE_DIR}/regressions/${_target})
    if(_target STREQUAL "broad_hdf5")  # and the hostile files written at test time, below
      list(APPEND _inputs ${CMAKE_CURRENT_BINARY_DIR}/broad_regressions)
    endif()
    add_test(NAME fuzz_regressions_${_target} COMMAND afckf_replay_${_target} ${_inputs})
    # Each input is small; a minute means a hang (one of the defects these inputs guard).
    set_tests_properties(fuzz_regressions_${_target} PROPERTIES TIMEOUT 60 LABELS fuzz_regressions)
  endif()
endforeach()

# Synthetic BROAD-layout trials and hostile variants of them (external storage and links,
# a virtual dataset, an unwritten dataset, odd rates and types): written by a test of their
# own before the broad_hdf5 replay reads them, and by scripts/fuzz.sh into that target's seeds.
add_executable(afckf_fuzz_broad_regressions make_broad_regressions.cpp)
target_link_libraries(afckf_fuzz_broad_regressions PRIVATE afckf_options hdf5::hdf5)
if(NOT AFCKF_BUILD_FUZZERS)
  add_test(NAME fuzz_regressions_broad_hdf5_files COMMAND afckf_fuzz_broad_regressions ${CMAKE_CURRENT_BINARY_DIR}/broad_regressions)
  set_tests_properties(fuzz_regressions_broad_hdf5_files PROPERTIES FIXTURES_SETUP broad_regression_files)
  # libhdf5's own leaks on a refused file, as in scripts/fuzz.sh (matters under --sanitize).
  set_tests_properties(fuzz_regressions_broad_hdf5 PROPERTIES FIXTURES_REQUIRED broad_regression_files
    ENVIRONMENT "LSAN_OPTIONS=suppressions=${CMAKE_CURRENT_SOURCE_DIR}/hdf5.lsan.supp:print_suppressions=0")
endif()

# Writes the small HDF5 seeds fuzz.sh cuts from the published BROAD files.
if(NOT AFCKF_BUILD_FUZZERS)
  return()
endif()
add_executable(afckf_fuzz_broad_seed make_broad_seed.cpp)
target_link_libraries(afckf_fuzz_broad_seed PRIVATE afckf_options hdf5::hdf5)
