# libFuzzer targets for every wire decoder (clang only: tools/build fuzz; tools/fuzz runs them).
foreach(target fuzz_rft_reply fuzz_canopen fuzz_udp_datagram fuzz_candump_line fuzz_egm_message fuzz_onrobot_status fuzz_mir_json
               fuzz_hil_instrument_json fuzz_frame_stamp)
  add_executable(${target} ${target}.cpp)
  target_compile_options(${target} PRIVATE -fsanitize=fuzzer,address,undefined)
  target_link_options(${target} PRIVATE -fsanitize=fuzzer,address,undefined)
  set_target_properties(${target} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/fuzz)
endforeach()
target_link_libraries(fuzz_rft_reply PRIVATE platehand_drivers_robotous_rft)
target_link_libraries(fuzz_canopen PRIVATE platehand_drivers_canopen_gripper)
target_link_libraries(fuzz_udp_datagram PRIVATE platehand_drivers_can)
target_link_libraries(fuzz_candump_line PRIVATE platehand_drivers_can)
target_link_libraries(fuzz_egm_message PRIVATE platehand_drivers_abb_egm)
target_link_libraries(fuzz_onrobot_status PRIVATE platehand_drivers_onrobot_codec)
target_link_libraries(fuzz_mir_json PRIVATE platehand_drivers_mir_json)
target_link_libraries(fuzz_hil_instrument_json PRIVATE platehand_drivers_hil_instrument_json)
# The frame stamp codec has no OpenCV; its directory's other targets do, so its one source is built here.
target_sources(fuzz_frame_stamp PRIVATE ${PROJECT_SOURCE_DIR}/drivers/opencv_camera/frame_stamp.cpp)
target_include_directories(fuzz_frame_stamp PRIVATE ${PROJECT_SOURCE_DIR})
