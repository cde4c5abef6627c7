# afckf::io: trials in every format, BROAD's HDF5 files included (the part that needs HDF5).
find_package(HDF5 REQUIRED COMPONENTS C CXX)

add_library(afckf_io
  src/trial.cpp
  src/broad.cpp
  src/trace_hdf5.cpp   # diagnostic traces as HDF5 (afckf eval --trace-format hdf5)
)
target_link_libraries(afckf_io
  PUBLIC afckf_core
  PRIVATE afckf_options hdf5::hdf5_cpp hdf5::hdf5)
afckf_export_part(afckf_io io)
