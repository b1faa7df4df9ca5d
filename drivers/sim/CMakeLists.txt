add_library(platehand_drivers_sim STATIC
  box_contact.cpp
  sim_cell.cpp
  sim_drivers.cpp
  sim_instrument.cpp
  placement_judge.cpp
)
target_include_directories(platehand_drivers_sim PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(platehand_drivers_sim PUBLIC platehand_hal platehand_rt PkgConfig::CCD)
