add_library(platehand_fsm STATIC
  contact_detector.cpp
  touch_routine.cpp
  touch_cycle.cpp
  arm_move_cycle.cpp
  controller_cycle.cpp
  station_fsm.cpp
)
target_include_directories(platehand_fsm PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(platehand_fsm PUBLIC platehand_hal platehand_geometry platehand_rt)

add_subdirectory(scheduler)
add_subdirectory(fleet)

if(PLATEHAND_BUILD_VISION)
  add_subdirectory(executor)
  add_subdirectory(batch)
endif()
