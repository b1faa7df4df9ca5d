# A batch of plates run on the robot: the scheduler's choices carried out by the station
# executor. Non-RT.
add_library(platehand_batch STATIC batch_runner.cpp)
target_include_directories(platehand_batch PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(platehand_batch PUBLIC platehand_executor platehand_scheduler platehand_config)
