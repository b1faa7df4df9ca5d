add_library(platehand_drivers_sim STATIC
  box_contact.cpp
  sim_cell.cpp
  sim_drivers.cpp
  device_thread.cpp
  sim_instrument.cpp
  sim_params.cpp
  sim_world.cpp
  sim_lab_drivers.cpp
  placement_judge.cpp
)
target_include_directories(platehand_drivers_sim PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(platehand_drivers_sim PUBLIC platehand_hal platehand_rt platehand_config platehand_geometry PkgConfig::CCD)

# Device sides of the CAN devices, answering from the simulated world.
target_sources(platehand_drivers_sim PRIVATE rft_device.cpp cia402_drive.cpp)
target_link_libraries(platehand_drivers_sim PUBLIC platehand_drivers_robotous_rft platehand_drivers_canopen_gripper)

# The device side of ABB EGM: a simulated robot controller streaming the cell's arm.
target_sources(platehand_drivers_sim PRIVATE egm_robot.cpp)
target_link_libraries(platehand_drivers_sim PUBLIC platehand_drivers_abb_egm)

# The device side of the OnRobot grippers: a simulated Compute Box (libmodbus server).
target_sources(platehand_drivers_sim PRIVATE onrobot_device.cpp)
target_link_libraries(platehand_drivers_sim PUBLIC platehand_drivers_onrobot)

# The device side of the MiR REST API (cpp-httplib server).
find_package(PkgConfig REQUIRED)
pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)
target_sources(platehand_drivers_sim PRIVATE mir_device.cpp http_listener.cpp)
target_link_libraries(platehand_drivers_sim PUBLIC platehand_drivers_mir PkgConfig::HTTPLIB)

# The device side of the HIL instrument interface (cpp-httplib server).
target_sources(platehand_drivers_sim PRIVATE instrument_server.cpp)
target_link_libraries(platehand_drivers_sim PUBLIC platehand_drivers_hil_instrument_json)
