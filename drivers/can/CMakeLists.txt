# CAN transports. RT-safe send/receive; no OpenCV.
# msgpack-cxx is header-only; its CMake target drags in Boost, which the
# MSGPACK_NO_BOOST build does not need, so only the header is looked up.
find_path(MSGPACK_CXX_INCLUDE_DIR msgpack.hpp REQUIRED)
add_library(platehand_drivers_can STATIC
  can_bus.cpp
  error_frames.cpp
  socketcan_bus.cpp
  udp_multicast_protocol.cpp
  udp_multicast_bus.cpp
  candump_log.cpp
  other_buses.cpp
  bus_spec.cpp
)
target_include_directories(platehand_drivers_can PUBLIC ${PROJECT_SOURCE_DIR})
target_include_directories(platehand_drivers_can SYSTEM PRIVATE ${MSGPACK_CXX_INCLUDE_DIR})
target_compile_definitions(platehand_drivers_can PRIVATE MSGPACK_NO_BOOST MSGPACK_DEFAULT_API_VERSION=3)
target_link_libraries(platehand_drivers_can PUBLIC platehand_rt Threads::Threads)
