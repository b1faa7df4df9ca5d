# Simulated wrist camera (renders pixels); OpenCV-linked, non-RT.
add_library(platehand_drivers_sim_camera STATIC sim_camera.cpp sim_camera_driver.cpp)
target_include_directories(platehand_drivers_sim_camera PUBLIC ${PROJECT_SOURCE_DIR})
target_include_directories(platehand_drivers_sim_camera SYSTEM PUBLIC ${OpenCV_INCLUDE_DIRS})
target_link_libraries(platehand_drivers_sim_camera PUBLIC platehand_geometry_marker platehand_drivers_sim opencv_imgproc)

# The simulated wrist camera served as MJPEG over HTTP (platehand hil's camera).
find_package(PkgConfig REQUIRED)
pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)
target_sources(platehand_drivers_sim_camera PRIVATE mjpeg_server.cpp)
target_link_libraries(platehand_drivers_sim_camera PUBLIC opencv_imgcodecs PkgConfig::HTTPLIB Threads::Threads
                                                           platehand_drivers_frame_stamp)
