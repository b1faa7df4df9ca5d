# What a driver folder offers the composition root (tools/bringup): the entry contract
# and the `peer: sim` interfaces the simulated world implements.
add_library(platehand_drivers_entry STATIC driver_entry.cpp)
target_include_directories(platehand_drivers_entry PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(platehand_drivers_entry PUBLIC platehand_hal platehand_rt platehand_config nlohmann_json::nlohmann_json)

add_subdirectory(can)
add_subdirectory(robotous_rft)
add_subdirectory(canopen_gripper)
add_subdirectory(abb_egm)
add_subdirectory(onrobot)
add_subdirectory(mir)
add_subdirectory(hil_instrument)
add_subdirectory(vda5050)
add_subdirectory(sim)  # the simulated world and its ends (the camera's parts with vision)
if(PLATEHAND_BUILD_VISION)
  add_subdirectory(opencv_camera)
endif()
