# CiA 402 gripper over CANopen: codec (shared with the simulated drive), params, HAL driver.
add_library(platehand_drivers_canopen_gripper STATIC canopen_codec.cpp gripper_params.cpp gripper_driver.cpp)
target_include_directories(platehand_drivers_canopen_gripper PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(platehand_drivers_canopen_gripper PUBLIC platehand_drivers_can platehand_hal platehand_rt platehand_config_reader)

# Its entry in the device table (tools/bringup).
if(NOT PLATEHAND_FUZZ)
  add_library(platehand_drivers_canopen_gripper_entry STATIC canopen_gripper_entry.cpp)
  target_link_libraries(platehand_drivers_canopen_gripper_entry PUBLIC platehand_drivers_canopen_gripper platehand_drivers_entry)
endif()
