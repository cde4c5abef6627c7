# Results files (results.json) and BROAD's trials.json are read and written with nlohmann/json.
find_package(nlohmann_json 3 REQUIRED)
find_package(Boost REQUIRED COMPONENTS program_options)
find_package(Threads REQUIRED)

# The subcommands live in a library so the tests can reach the table writers directly;
# the `afckf` executable is main.cpp's dispatch table on top of it. Headers are included by
# their folder under src/ ("common/cli_common.hpp", "sweep/sweep.hpp").
add_library(afckf_experiments STATIC
  # common/: options, trial sources and groups, tables, figures and the run record every command shares
  src/common/cli_common.cpp
  src/common/comparison.cpp
  src/common/trial_source.cpp
  src/common/trial_groups.cpp
  src/common/report.cpp
  src/common/plot.cpp
  src/common/figure_style.cpp
  src/common/trace_chart.cpp
  src/common/run_info.cpp
  src/common/metadata.cpp
  src/common/long_table.cpp
  # one folder per command (sweep/ holds merge, which joins a sweep's shards)
  src/filters/cmd_filters.cpp
  src/eval/cmd_eval.cpp
  src/broad/cmd_broad.cpp
  src/broad/broad.cpp
  src/paper/cmd_paper.cpp
  src/paper/paper.cpp
  src/ablate/cmd_ablate.cpp
  src/tune/cmd_tune.cpp
  src/identify/cmd_identify.cpp
  src/simulate/cmd_simulate.cpp
  src/plot/cmd_plot.cpp
  src/sweep/cmd_sweep.cpp
  src/sweep/sweep_definition.cpp
  src/sweep/sweep_units.cpp
  src/sweep/sweep_report.cpp
  src/sweep/cmd_merge.cpp
)
target_include_directories(afckf_experiments PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(afckf_experiments
  PUBLIC afckf_core afckf_output afckf_io afckf_filters Boost::program_options Threads::Threads nlohmann_json::nlohmann_json
  PRIVATE afckf_options)
# The source tree (for its commit), the release and the build type: what --version, the
# metadata of every JSON result (run_info.cpp) and the HDF5 traces' afckf_version record.
target_compile_definitions(afckf_experiments PRIVATE AFCKF_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  AFCKF_VERSION="${PROJECT_VERSION}"
  AFCKF_BUILD_TYPE="$<IF:$<BOOL:${CMAKE_BUILD_TYPE}>,${CMAKE_BUILD_TYPE},unspecified>")
# afckf tune; sim: trial specs simulate in memory (the tools need every part, the simulator
# included, so there is no build without it to switch to).
target_link_libraries(afckf_experiments PUBLIC afckf_tuning afckf_sim)

# afckf identify.
target_link_libraries(afckf_experiments PUBLIC afckf_identification)

# afckf paper: simulated flights and Table V from the same timing code as afckf_bench.
target_link_libraries(afckf_experiments PUBLIC afckf_sim afckf_bench_timing)

add_executable(afckf src/main.cpp)
target_link_libraries(afckf PRIVATE afckf_experiments afckf_options)
install(TARGETS afckf)
