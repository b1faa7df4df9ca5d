# MiR 250 over its REST API (cpp-httplib, nlohmann-json, OpenSSL's SHA-256 for the
# credentials): the JSON codec (shared with the simulated MiR), params, the HAL base driver.
find_package(OpenSSL REQUIRED)
add_library(platehand_drivers_mir_json STATIC mir_json.cpp)
target_include_directories(platehand_drivers_mir_json PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(platehand_drivers_mir_json PUBLIC nlohmann_json::nlohmann_json PRIVATE OpenSSL::Crypto)
if(NOT PLATEHAND_FUZZ)
  find_package(PkgConfig REQUIRED)
  pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)
  add_library(platehand_drivers_mir STATIC mir_params.cpp mir_driver.cpp)
  target_include_directories(platehand_drivers_mir PUBLIC ${PROJECT_SOURCE_DIR})
  target_link_libraries(platehand_drivers_mir
    PUBLIC platehand_drivers_mir_json platehand_hal platehand_rt platehand_config platehand_geometry Threads::Threads PkgConfig::HTTPLIB)
  # Its entry in the device table (tools/bringup).
  add_library(platehand_drivers_mir_entry STATIC mir_entry.cpp)
  target_link_libraries(platehand_drivers_mir_entry PUBLIC platehand_drivers_mir platehand_drivers_entry)
endif()
