# System identification with Ceres (`afckf identify`): sensor calibration and the AFCKF's
# centrifugal constants (eq. 13) from recorded data.
find_package(Ceres REQUIRED)

add_library(afckf_identification
  src/common.cpp
  src/support.cpp
  src/noise.cpp
  src/gyro.cpp
  src/acc.cpp
  src/spin.cpp
  src/mag.cpp
  src/identify.cpp
)
target_include_directories(afckf_identification PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(afckf_identification PUBLIC afckf_core Ceres::ceres PRIVATE afckf_options)
add_library(afckf::identification ALIAS afckf_identification)
set_target_properties(afckf_identification PROPERTIES EXPORT_NAME identification)
install(TARGETS afckf_identification EXPORT afckfTargets)
install(DIRECTORY include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})

