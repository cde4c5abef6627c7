# afckf::output: the checked file writers (atomic replace with renameat2, staging folders,
# removal of temporaries on SIGINT/SIGTERM/SIGHUP) and the writers of core's formats. The
# command line's machinery, kept out of afckf::core so that a program that links a filter
# links none of it. Needs core alone (POSIX and Linux system calls).
add_library(afckf_output
  src/output.cpp
  src/writers.cpp
)
target_link_libraries(afckf_output
  PUBLIC afckf_core
  PRIVATE afckf_options)
afckf_export_part(afckf_output output)
