# The station executor: the controller's main job, over the HAL only. It links no driver
# (tests/tools/layering_test checks this and the includes).
add_library(platehand_executor STATIC
  controller_link.cpp
  job_runner.cpp
  touch_localizer.cpp
  station_executor.cpp
  executor_motion.cpp
  executor_localize.cpp
  executor_handover.cpp
)
target_include_directories(platehand_executor PUBLIC ${PROJECT_SOURCE_DIR})
target_include_directories(platehand_executor SYSTEM PUBLIC ${OpenCV_INCLUDE_DIRS})
target_link_libraries(platehand_executor PUBLIC platehand_fsm platehand_hal platehand_rt platehand_geometry platehand_geometry_marker
                                                platehand_config)
