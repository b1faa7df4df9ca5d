# Robotous RFT force/torque sensor over CAN: protocol codec (shared with the simulated
# device), params, and the HAL driver.
add_library(platehand_drivers_robotous_rft STATIC rft_codec.cpp rft_params.cpp rft_driver.cpp)
target_include_directories(platehand_drivers_robotous_rft PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(platehand_drivers_robotous_rft PUBLIC platehand_drivers_can platehand_hal platehand_rt platehand_config_reader Eigen3::Eigen)

# Its entry in the device table (tools/bringup).
if(NOT PLATEHAND_FUZZ)
  add_library(platehand_drivers_robotous_rft_entry STATIC robotous_rft_entry.cpp)
  target_link_libraries(platehand_drivers_robotous_rft_entry PUBLIC platehand_drivers_robotous_rft platehand_drivers_entry)
endif()
