# Pure math on Eigen: no I/O, no OpenCV. RT-safe where it runs in the cycle.
add_library(platehand_geometry STATIC
  se3.cpp
  trajectory.cpp
  touch_localization.cpp
  pose_filter.cpp
  handover.cpp
  hand_eye.cpp
  touch_plan.cpp
)
target_include_directories(platehand_geometry PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(platehand_geometry PUBLIC Eigen3::Eigen)
