# Simulated wrist camera (renders pixels); OpenCV-linked, non-RT.
add_library(platehand_drivers_sim_camera STATIC sim_camera.cpp sim_camera_driver.cpp)
target_include_directories(platehand_drivers_sim_camera PUBLIC ${PROJECT_SOURCE_DIR})
target_include_directories(platehand_drivers_sim_camera SYSTEM PUBLIC ${OpenCV_INCLUDE_DIRS})
target_link_libraries(platehand_drivers_sim_camera PUBLIC platehand_geometry_marker platehand_drivers_sim opencv_imgproc)
