# afckf::io: trials in every format, BROAD's HDF5 files included (the part that needs HDF5).
find_package(HDF5 REQUIRED COMPONENTS C CXX)

add_library(afckf_io
  src/trial.cpp
  src/broad.cpp
)
add_library(afckf::io ALIAS afckf_io)
set_target_properties(afckf_io PROPERTIES EXPORT_NAME io)
target_include_directories(afckf_io PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(afckf_io
  PUBLIC afckf_core
  PRIVATE afckf_options hdf5::hdf5_cpp hdf5::hdf5)
install(TARGETS afckf_io EXPORT afckfTargets)
install(DIRECTORY include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
