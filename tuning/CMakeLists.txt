# Tuning with NLopt: any registered filter's parameters against ground truth.
find_package(NLopt REQUIRED)
find_package(Threads REQUIRED)

add_library(afckf_tuning
  src/format.cpp
  src/metric.cpp
  src/nlopt_phase.cpp
  src/objective.cpp
  src/report.cpp
  src/search_space.cpp
  src/tuner.cpp
)
# find_package(NLopt) may have found the C package (target NLopt::nlopt)
# rather than the C++ one (NLopt::nlopt_cxx); nlopt.hpp only needs the C library, so use
# whichever of the two is there, the C++ one first.
if(TARGET NLopt::nlopt_cxx)
  set(AFCKF_NLOPT_TARGET NLopt::nlopt_cxx)
else()
  set(AFCKF_NLOPT_TARGET NLopt::nlopt)
endif()
target_link_libraries(afckf_tuning
  PUBLIC afckf_core afckf_filters
  PRIVATE ${AFCKF_NLOPT_TARGET} Threads::Threads afckf_options)
afckf_export_part(afckf_tuning tuning)
