# ABB Externally Guided Motion: the message set (protoc from Debian's protobuf-compiler),
# the codec shared with the simulated controller, params, and the HAL arm driver.
find_package(Protobuf REQUIRED)
add_library(platehand_drivers_abb_egm_proto STATIC egm.proto)
protobuf_generate(TARGET platehand_drivers_abb_egm_proto LANGUAGE cpp)
target_include_directories(platehand_drivers_abb_egm_proto SYSTEM PUBLIC ${CMAKE_CURRENT_BINARY_DIR} ${Protobuf_INCLUDE_DIRS})
target_link_libraries(platehand_drivers_abb_egm_proto PUBLIC protobuf::libprotobuf)
# Generated code: not ours to warn about.
target_compile_options(platehand_drivers_abb_egm_proto PRIVATE -w)

add_library(platehand_drivers_abb_egm STATIC egm_codec.cpp egm_params.cpp egm_driver.cpp)
target_include_directories(platehand_drivers_abb_egm PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(platehand_drivers_abb_egm
  PUBLIC platehand_hal platehand_rt platehand_config_reader Eigen3::Eigen Threads::Threads
  PRIVATE platehand_drivers_abb_egm_proto)

# Its entry in the device table (tools/bringup).
if(NOT PLATEHAND_FUZZ)
  add_library(platehand_drivers_abb_egm_entry STATIC abb_egm_entry.cpp)
  target_link_libraries(platehand_drivers_abb_egm_entry PUBLIC platehand_drivers_abb_egm platehand_drivers_entry)
endif()
