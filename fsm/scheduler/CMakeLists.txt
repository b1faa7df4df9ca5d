# The batch scheduler: non-RT, pure functions over the lab's state.
add_library(platehand_scheduler STATIC
  lab_model.cpp
  scheduler.cpp
  schedule.cpp
  lab_from_config.cpp
  action_times.cpp
)
target_include_directories(platehand_scheduler PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(platehand_scheduler PUBLIC platehand_config)
