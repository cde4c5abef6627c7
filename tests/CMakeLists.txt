find_package(Catch2 2 REQUIRED)
include(Catch)

# One test executable; one source file per unit under test.
add_executable(afckf_tests
  main.cpp
  test_rotation.cpp
  test_text.cpp
  test_parallel.cpp
  test_params.cpp
  test_io_csv.cpp
  test_io_ini.cpp
  test_output.cpp
  test_io_broad.cpp
  test_metrics.cpp
  test_statistics.cpp
  test_runner.cpp
  test_evaluation.cpp
  test_conformance.cpp
  test_contract.cpp
  test_reference_filters.cpp
  test_valenti.cpp
  test_roetenberg.cpp
  test_mekf.cpp
  test_madgwick.cpp
  test_mahony.cpp
  test_butterworth.cpp
  test_vqf.cpp
  test_filter_scenarios.cpp
  test_adding_an_estimator.cpp
  test_afckf.cpp
  test_afckf_accel_correction.cpp
  test_afckf_gradient_step.cpp
  test_afckf_ekf.cpp
  test_afckf_bias.cpp
  test_afckf_yaw.cpp
  test_cli.cpp
  test_trial_source.cpp
  test_plot.cpp
  test_calibration.cpp
  test_identification.cpp
  test_tuning.cpp
  test_tune_options.cpp
  test_group_cv.cpp
  test_no_allocation.cpp
  test_step_timing.cpp
  test_report.cpp
  test_experiments.cpp
  test_comparison.cpp
  test_sim_physics.cpp
  test_sim_sensors.cpp
  test_sim_sweep.cpp
  test_sim_keys.cpp
  test_sim_handheld.cpp
  test_sweep.cpp
  test_readme.cpp
)
# The worked example of docs/estimator-contract.md ("Adding an estimator"): a filter written
# as those in filters/ are, compiled into the tests only (not into the product) and
# registered in a local registry by test_adding_an_estimator.cpp.
target_sources(afckf_tests PRIVATE ${PROJECT_SOURCE_DIR}/docs/examples/tilt_complementary.cpp)
target_include_directories(afckf_tests PRIVATE ${PROJECT_SOURCE_DIR}/docs/examples)
find_package(HDF5 REQUIRED COMPONENTS C CXX)
target_link_libraries(afckf_tests PRIVATE afckf_core afckf_output afckf_io afckf_filters Catch2::Catch2 hdf5::hdf5_cpp hdf5::hdf5 afckf_options)
# Per-step timing code of bench/ (test_step_timing.cpp).
target_link_libraries(afckf_tests PRIVATE afckf_bench_timing)
# Tuning (test_tuning.cpp).
target_link_libraries(afckf_tests PRIVATE afckf_tuning)
# Identification (test_identification.cpp, test_calibration.cpp) on simulated flights.
target_link_libraries(afckf_tests PRIVATE afckf_identification afckf_sim)
# Table writers and the paper/broad commands (test_report.cpp, test_experiments.cpp).
target_link_libraries(afckf_tests PRIVATE afckf_experiments)
target_compile_definitions(afckf_tests PRIVATE
  AFCKF_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  AFCKF_CLI_PATH="$<TARGET_FILE:afckf>")
add_dependencies(afckf_tests afckf)
# GCC 12 under -fsanitize=address reports -Wmaybe-uninitialized falsely inside <regex>, which
# Catch2's runner (main.cpp) instantiates: the instrumentation confuses its flow analysis.
# Only there, only then; every other warning stays an error, and the normal build keeps this one.
if(AFCKF_SANITIZE AND CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  target_compile_options(afckf_tests PRIVATE -Wno-maybe-uninitialized)
endif()

# Each TEST_CASE becomes a CTest test, so `ctest -j` spreads them over the cores. A test
# whose BROAD data are absent exits with 77 (test_support.hpp, require_broad_data), which
# CTest reports as skipped rather than passed.
# --warn NoTests: a name that matches no test case fails instead of passing with nothing run
# (CMake splits a name at `;`, and each half would match nothing: names hold none).
catch_discover_tests(afckf_tests WORKING_DIRECTORY ${PROJECT_SOURCE_DIR} EXTRA_ARGS --warn NoTests
  PROPERTIES ENVIRONMENT AFCKF_SKIP_EXIT_CODE=77 SKIP_RETURN_CODE 77)

# docs/parameters.md is `afckf filters --markdown` (the filters' schemas and the simulator's
# keys): the first test fails when the committed file differs from the output; the second
# checks that an edited copy is reported as differing (so the first can fail).
add_test(NAME params_doc_matches_afckf_filters_markdown
  COMMAND ${CMAKE_COMMAND} -DAFCKF=$<TARGET_FILE:afckf> -DDOC=${PROJECT_SOURCE_DIR}/docs/parameters.md
          -DACTUAL=${CMAKE_CURRENT_BINARY_DIR}/parameters.generated.md -P ${CMAKE_CURRENT_SOURCE_DIR}/check_parameters_doc.cmake)
add_test(NAME params_doc_check_reports_an_edited_file
  COMMAND ${CMAKE_COMMAND} -DAFCKF=$<TARGET_FILE:afckf> -DDOC=${PROJECT_SOURCE_DIR}/docs/parameters.md
          -DACTUAL=${CMAKE_CURRENT_BINARY_DIR}/parameters.generated.edited-check.md -DEXPECT_MISMATCH=ON
          -P ${CMAKE_CURRENT_SOURCE_DIR}/check_parameters_doc.cmake)

# scripts/get-broad.sh offline against the shared BROAD copy (skipped, exit 77, without it).
set(AFCKF_TEST_BROAD_DIR "${PROJECT_SOURCE_DIR}/../shared/data/broad")
if(DEFINED ENV{AFCKF_BROAD_DIR})
  set(AFCKF_TEST_BROAD_DIR "$ENV{AFCKF_BROAD_DIR}")
elseif(DEFINED ENV{AFCKF_SHARED_DIR})
  set(AFCKF_TEST_BROAD_DIR "$ENV{AFCKF_SHARED_DIR}/data/broad")
endif()
add_test(NAME get_broad_checks_checksums_offline
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/test_get_broad.sh ${PROJECT_SOURCE_DIR} ${AFCKF_TEST_BROAD_DIR})
set_tests_properties(get_broad_checks_checksums_offline PROPERTIES SKIP_RETURN_CODE 77)

# The README's first-hour examples (examples/first-hour/NAME.sh), each run as written in a
# fresh folder with afckf on PATH, and the files each must write (run_example.sh).
function(afckf_readme_example name)
  add_test(NAME readme_example_${name}
    COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/run_example.sh ${PROJECT_SOURCE_DIR} $<TARGET_FILE_DIR:afckf>
            ${AFCKF_TEST_BROAD_DIR} ${name} ${ARGN})
  set_tests_properties(readme_example_${name} PROPERTIES SKIP_RETURN_CODE 77)
endfunction()
afckf_readme_example(own_csv my_recording.csv estimates/no_truth.vqf.csv)
afckf_readme_example(broad data/broad/trials.json results/broad/README.md results/broad/results.json
                     results/broad/group_means_total.png)
afckf_readme_example(simulated)
afckf_readme_example(errors_over_time errors.png "traces/*.trace.png" traces/15_undisturbed_fast_translation_A.compare.png)
afckf_readme_example(tune_held_out tuned/madgwick.ini tuned/madgwick.report.md)
