add_library(platehand_hal STATIC
  lifecycle.cpp
  stream_monitor.cpp
  command_check.cpp
  instrument.cpp
)
target_include_directories(platehand_hal PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(platehand_hal PUBLIC Eigen3::Eigen)
