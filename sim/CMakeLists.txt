# Flight and sensor simulator for the paper's damaged-rotor and healthy flights: Bebop 2
# rigid-body model with rotor failure, controllers, MARG sensor error models and named
# scenarios.
add_library(afckf_sim
  src/rigid_body.cpp
  src/vehicle.cpp
  src/controllers.cpp
  src/fault_tolerant.cpp
  src/lqr.cpp
  src/sensors.cpp
  src/simulator.cpp
  src/simulate.cpp
  src/calibration_sweep.cpp
)
target_include_directories(afckf_sim PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(afckf_sim PUBLIC afckf_core PRIVATE afckf_options)
add_library(afckf::sim ALIAS afckf_sim)
set_target_properties(afckf_sim PROPERTIES EXPORT_NAME sim)
install(TARGETS afckf_sim EXPORT afckfTargets)
install(DIRECTORY include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})

