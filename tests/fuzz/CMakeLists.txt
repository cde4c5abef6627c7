# libFuzzer targets (scripts/fuzz.sh builds and runs them): one executable per input format,
# since libFuzzer drives one entry point per binary. Only with AFCKF_BUILD_FUZZERS=ON and
# clang; the top-level CMakeLists then compiles every project target with ASan, UBSan and
# libFuzzer's coverage instrumentation, so the readers these link are checked and guided too.

find_package(HDF5 REQUIRED COMPONENTS C)

# A fuzz target: libFuzzer's main and its instrumentation at link time.
function(afckf_add_fuzzer name)
  add_executable(${name} ${name}.cpp)
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_link_libraries(${name} PRIVATE afckf_options ${ARGN})
  target_compile_options(${name} PRIVATE -fsanitize=fuzzer)
  target_link_options(${name} PRIVATE -fsanitize=fuzzer)
endfunction()

afckf_add_fuzzer(fuzz_csv_trial afckf_core)
afckf_add_fuzzer(fuzz_broad_hdf5 afckf_io)
afckf_add_fuzzer(fuzz_hdf5_links afckf_io hdf5::hdf5)  # builds its files with HDF5's C API
afckf_add_fuzzer(fuzz_params_ini afckf_core afckf_filters)
afckf_add_fuzzer(fuzz_calibration_ini afckf_core)
afckf_add_fuzzer(fuzz_trial_spec afckf_experiments)
afckf_add_fuzzer(fuzz_trials_json afckf_experiments)
afckf_add_fuzzer(fuzz_sweep_folder afckf_experiments)

# Writes the small HDF5 seeds fuzz.sh cuts from the published BROAD files.
add_executable(afckf_fuzz_broad_seed make_broad_seed.cpp)
target_link_libraries(afckf_fuzz_broad_seed PRIVATE afckf_options hdf5::hdf5)
