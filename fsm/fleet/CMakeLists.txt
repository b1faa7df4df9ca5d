# The fleet's master control, apart from any wire: assignment, reservations, lost robots.
add_library(platehand_fleet STATIC fleet_master.cpp)
target_include_directories(platehand_fleet PUBLIC ${PROJECT_SOURCE_DIR})
