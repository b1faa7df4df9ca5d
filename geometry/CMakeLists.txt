# Pure math on Eigen (and libccd for the planner's collision checks): no I/O, no OpenCV.
# RT-safe where it runs in the cycle.
add_library(platehand_geometry STATIC
  se3.cpp
  trajectory.cpp
  touch_localization.cpp
  touch_fit.cpp
  touch_fit_quality.cpp
  pose_filter.cpp
  handover.cpp
  hand_eye.cpp
  touch_plan.cpp
  cell_planner.cpp
)
target_include_directories(platehand_geometry PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(platehand_geometry PUBLIC Eigen3::Eigen PRIVATE PkgConfig::CCD)

# Marker detection and pose: its own OpenCV-linked target. Nothing RT links it.
if(PLATEHAND_BUILD_VISION)
  # The STag codebooks (marker/stag/HD*.txt, MIT) are embedded as text.
  foreach(hd 11 13 15 17 19 21 23)
    set(stag_file ${CMAKE_CURRENT_SOURCE_DIR}/marker/stag/HD${hd}.txt)
    file(READ ${stag_file} STAG_HD${hd})
    set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${stag_file})
  endforeach()
  configure_file(marker/stag_codebooks.cpp.in ${CMAKE_CURRENT_BINARY_DIR}/stag_codebooks.cpp @ONLY)
  add_library(platehand_geometry_marker STATIC
    marker/camera_model.cpp
    marker/edge_refine.cpp
    marker/marker_detector.cpp
    marker/stag.cpp
    marker/stag_detector.cpp
    marker/stag_edges.cpp
    marker/stag_pose.cpp
    ${CMAKE_CURRENT_BINARY_DIR}/stag_codebooks.cpp
  )
  target_include_directories(platehand_geometry_marker PUBLIC ${PROJECT_SOURCE_DIR})
  target_include_directories(platehand_geometry_marker SYSTEM PUBLIC ${OpenCV_INCLUDE_DIRS})
  target_link_libraries(platehand_geometry_marker PUBLIC platehand_geometry platehand_hal opencv_core opencv_imgproc
                                                opencv_calib3d opencv_aruco)
endif()
