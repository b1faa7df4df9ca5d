# The built-in defaults are the YAML files in default/, compiled in so the binary needs
# no arguments and the files stay the single source of truth.
file(READ ${CMAKE_CURRENT_SOURCE_DIR}/default/robot.yaml PLATEHAND_DEFAULT_ROBOT_YAML)
file(READ ${CMAKE_CURRENT_SOURCE_DIR}/default/lab.yaml PLATEHAND_DEFAULT_LAB_YAML)
file(READ ${CMAKE_CURRENT_SOURCE_DIR}/default/mockup_lab.yaml PLATEHAND_MOCKUP_LAB_YAML)
file(READ ${CMAKE_CURRENT_SOURCE_DIR}/default/schema.yaml PLATEHAND_SCHEMA_YAML)
configure_file(builtin_files.cpp.in ${CMAKE_CURRENT_BINARY_DIR}/builtin_files.cpp @ONLY)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS default/robot.yaml default/lab.yaml default/mockup_lab.yaml default/schema.yaml)

# The typed YAML reader alone: drivers parse their own params with it.
add_library(platehand_config_reader STATIC yaml_reader.cpp)
target_include_directories(platehand_config_reader PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(platehand_config_reader PUBLIC yaml-cpp)

add_library(platehand_config STATIC
  robot_config.cpp
  lab_config.cpp
  batch_config.cpp
  schema.cpp
  ${CMAKE_CURRENT_BINARY_DIR}/builtin_files.cpp
)
target_include_directories(platehand_config PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(platehand_config PUBLIC platehand_config_reader yaml-cpp platehand_geometry platehand_rt)
