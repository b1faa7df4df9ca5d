# OnRobot RG2 / 2FG7 over Modbus TCP (Debian's libmodbus): the register maps and their
# codec (shared with the simulated Compute Box), params, and the HAL gripper driver.
find_package(PkgConfig REQUIRED)
pkg_check_modules(MODBUS REQUIRED IMPORTED_TARGET libmodbus)
add_library(platehand_drivers_onrobot_codec STATIC onrobot_codec.cpp)
target_include_directories(platehand_drivers_onrobot_codec PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(platehand_drivers_onrobot_codec PUBLIC platehand_hal)
if(NOT PLATEHAND_FUZZ)
  add_library(platehand_drivers_onrobot STATIC onrobot_params.cpp onrobot_driver.cpp)
  target_include_directories(platehand_drivers_onrobot PUBLIC ${PROJECT_SOURCE_DIR})
  target_link_libraries(platehand_drivers_onrobot
    PUBLIC platehand_drivers_onrobot_codec platehand_hal platehand_rt platehand_config_reader Threads::Threads
    PkgConfig::MODBUS)
  # Its entry in the device table (tools/bringup).
  add_library(platehand_drivers_onrobot_entry STATIC onrobot_entry.cpp)
  target_link_libraries(platehand_drivers_onrobot_entry PUBLIC platehand_drivers_onrobot platehand_drivers_entry)
endif()
