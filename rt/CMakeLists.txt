add_library(platehand_rt STATIC
  clock.cpp
  cycle_stats.cpp
  loop.cpp
  loop_thread.cpp
  rt_log.cpp
  rt_setup.cpp
)
target_include_directories(platehand_rt PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(platehand_rt PUBLIC platehand_hal Threads::Threads)
