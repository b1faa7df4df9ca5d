# The instruments of `platehand hil`'s world over its JSON-over-HTTP test interface
# (cpp-httplib, nlohmann-json): the JSON codec (shared with the server), params, the
# HAL instrument driver. Non-RT.
add_library(platehand_drivers_hil_instrument_json STATIC hil_instrument_json.cpp)
target_include_directories(platehand_drivers_hil_instrument_json PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(platehand_drivers_hil_instrument_json PUBLIC platehand_hal nlohmann_json::nlohmann_json)
if(NOT PLATEHAND_FUZZ)
  find_package(PkgConfig REQUIRED)
  pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)
  add_library(platehand_drivers_hil_instrument STATIC hil_instrument_params.cpp hil_instrument_driver.cpp)
  target_include_directories(platehand_drivers_hil_instrument PUBLIC ${PROJECT_SOURCE_DIR})
  target_link_libraries(platehand_drivers_hil_instrument
    PUBLIC platehand_drivers_hil_instrument_json platehand_hal platehand_rt platehand_config_reader Threads::Threads
    PkgConfig::HTTPLIB)
  # Its entry in the device table (tools/bringup).
  add_library(platehand_drivers_hil_instrument_entry STATIC hil_instrument_entry.cpp)
  target_link_libraries(platehand_drivers_hil_instrument_entry PUBLIC platehand_drivers_hil_instrument platehand_drivers_entry)
endif()
