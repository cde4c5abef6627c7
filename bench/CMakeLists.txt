# Google Benchmark per-step timing (the paper's Table V). See README "## Benchmarks".
find_package(benchmark REQUIRED)

# The measurement code shared by `afckf_bench` and `afckf paper` (Table V): header-only.
add_library(afckf_bench_timing INTERFACE)
target_include_directories(afckf_bench_timing INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(afckf_bench_timing INTERFACE afckf_core benchmark::benchmark)

add_executable(afckf_bench
  src/main.cpp
  src/afckf_parts_benchmarks.cpp
)
target_link_libraries(afckf_bench PRIVATE
  afckf_bench_timing afckf_filters afckf_core benchmark::benchmark afckf_options)
# The damaged-rotor flight comes from the simulator when it is part of the build.
if(TARGET afckf_sim)
  target_link_libraries(afckf_bench PRIVATE afckf_sim)
  target_compile_definitions(afckf_bench PRIVATE AFCKF_HAVE_SIM)
endif()
