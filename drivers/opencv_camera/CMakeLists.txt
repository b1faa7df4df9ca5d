# A capture time carried in a frame's pixels (no OpenCV: the MJPEG server and the stream camera share it).
add_library(platehand_drivers_frame_stamp STATIC frame_stamp.cpp)
target_include_directories(platehand_drivers_frame_stamp PUBLIC ${PROJECT_SOURCE_DIR})

# OpenCV camera sources (V4L2, video file, image folder) and the capture thread. Non-RT.
add_library(platehand_drivers_opencv_camera STATIC frame_source.cpp capture_thread.cpp camera_params.cpp stream_camera.cpp)
target_include_directories(platehand_drivers_opencv_camera PUBLIC ${PROJECT_SOURCE_DIR})
target_include_directories(platehand_drivers_opencv_camera SYSTEM PUBLIC ${OpenCV_INCLUDE_DIRS})
target_link_libraries(platehand_drivers_opencv_camera PUBLIC platehand_hal platehand_rt platehand_config_reader platehand_drivers_frame_stamp opencv_core opencv_imgproc
                                                              opencv_imgcodecs opencv_videoio)

# Its entry in the device table (tools/bringup).
add_library(platehand_drivers_opencv_camera_entry STATIC opencv_camera_entry.cpp)
target_link_libraries(platehand_drivers_opencv_camera_entry PUBLIC platehand_drivers_opencv_camera platehand_drivers_entry)
