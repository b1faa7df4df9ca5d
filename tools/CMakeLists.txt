# The composition root for devices: the device table over every driver folder's entry.
add_library(platehand_bringup STATIC bringup/device_table.cpp)
target_include_directories(platehand_bringup PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(platehand_bringup PUBLIC platehand_config platehand_drivers_entry platehand_drivers_sim platehand_drivers_sim_camera
                                               platehand_drivers_abb_egm_entry platehand_drivers_onrobot_entry
                                               platehand_drivers_canopen_gripper_entry platehand_drivers_robotous_rft_entry
                                               platehand_drivers_mir_entry platehand_drivers_opencv_camera_entry
                                               platehand_drivers_hil_instrument_entry platehand_geometry_marker)

# A session: the lab (world, drivers, RT thread, executor) or the touch rig, composed for
# the binary and the tests. Not RT-critical glue.
find_package(ZLIB REQUIRED)
add_library(platehand_session STATIC
  session/sim_touch_session.cpp
  session/lab_session.cpp
  cli/args.cpp
)
target_include_directories(platehand_session PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(platehand_session PUBLIC platehand_bringup platehand_config platehand_fsm platehand_geometry platehand_drivers_sim
                                               platehand_rt platehand_executor platehand_batch nlohmann_json::nlohmann_json ZLIB::ZLIB)

# The boot service's controller (`platehand serve`): the job queue and its controller
# thread, the job API, custody, events, status and metrics. No HTTP here.
add_library(platehand_service STATIC
  service/custody_journal.cpp
  service/lab_service.cpp
  service/service_jobs.cpp
  service/service_custody.cpp
  service/service_status.cpp
  service/event_bus.cpp
)
target_include_directories(platehand_service PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(platehand_service PUBLIC platehand_session platehand_scheduler)

# `platehand fleet`: the master control's decisions (fsm/fleet) on a VDA 5050 broker.
# Simulated VDA 5050 robots' actions (eval fleet-load, the wire tests' AGV).
add_library(platehand_fleet_scripted_agv STATIC fleet/scripted_agv.cpp)
target_include_directories(platehand_fleet_scripted_agv PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(platehand_fleet_scripted_agv PUBLIC platehand_drivers_vda5050_mqtt)
add_library(platehand_fleet_link STATIC fleet/fleet_link.cpp fleet/service_agv.cpp)
target_include_directories(platehand_fleet_link PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(platehand_fleet_link PUBLIC platehand_fleet platehand_drivers_vda5050_mqtt platehand_scheduler platehand_config platehand_service)

# serve: systemd's notify protocol and the HTTP API (Debian's libsystemd-dev, libcpp-httplib-dev).
find_package(PkgConfig REQUIRED)
pkg_check_modules(SYSTEMD REQUIRED IMPORTED_TARGET libsystemd)
pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)
# The status page is one self-contained HTML file compiled into the binary.
file(READ ${CMAKE_CURRENT_SOURCE_DIR}/cli/status_page.html PLATEHAND_STATUS_PAGE)
configure_file(cli/status_page.cpp.in ${CMAKE_CURRENT_BINARY_DIR}/status_page.cpp @ONLY)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS cli/status_page.html)
# platehand fleet's page, the same way.
file(READ ${CMAKE_CURRENT_SOURCE_DIR}/cli/fleet_page.html PLATEHAND_FLEET_PAGE)
configure_file(cli/fleet_page.cpp.in ${CMAKE_CURRENT_BINARY_DIR}/fleet_page.cpp @ONLY)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS cli/fleet_page.html)

add_executable(platehand
  cli/main.cpp
  cli/cmd_probe.cpp
  cli/cmd_latency.cpp
  cli/cmd_localize.cpp
  cli/cmd_eval.cpp
  cli/profile_option.cpp
  cli/opencv_handeye.cpp
  cli/cmd_eval_markers.cpp
  cli/eval_markers_modes.cpp
  cli/cmd_detect.cpp
  cli/cmd_sim_render_board.cpp
  cli/cmd_calibrate_camera.cpp
  cli/cmd_calibrate.cpp
  cli/cmd_sim.cpp
  cli/cmd_handeye.cpp
  cli/cmd_run.cpp
  cli/cmd_config.cpp
  cli/cmd_serve.cpp
  cli/cmd_ctl.cpp
  ${CMAKE_CURRENT_BINARY_DIR}/status_page.cpp
  ${CMAKE_CURRENT_BINARY_DIR}/fleet_page.cpp
  cli/cmd_experiment.cpp
  cli/cmd_experiment_throughput.cpp
  cli/can_common.cpp
  cli/cmd_can.cpp
  cli/cmd_ft.cpp
  cli/cmd_gripper.cpp
  cli/cmd_sim_can_device.cpp
  cli/cmd_eval_can_stream.cpp
  cli/cmd_eval_schedule.cpp
  cli/schedule_gantt.cpp
  cli/cmd_hil.cpp
  cli/cmd_fleet.cpp
  cli/cmd_eval_fleet_load.cpp
)
target_link_libraries(platehand PRIVATE platehand_session platehand_service platehand_fleet_link platehand_fleet_scripted_agv platehand_drivers_sim_hil platehand_scheduler yaml-cpp platehand_geometry_marker platehand_drivers_sim_camera
                                        platehand_drivers_opencv_camera opencv_core opencv_calib3d opencv_imgcodecs
                                        PkgConfig::SYSTEMD PkgConfig::HTTPLIB)
target_include_directories(platehand SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
target_compile_definitions(platehand PRIVATE PLATEHAND_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
# The version and the commit, for `platehand --version` (configure time; "unknown" outside git).
execute_process(COMMAND git -C ${PROJECT_SOURCE_DIR} rev-parse --short=12 HEAD OUTPUT_VARIABLE PLATEHAND_GIT_COMMIT
                OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET RESULT_VARIABLE git_rc)
if(NOT git_rc EQUAL 0 OR PLATEHAND_GIT_COMMIT STREQUAL "")
  set(PLATEHAND_GIT_COMMIT "unknown")
endif()
set_property(SOURCE cli/main.cpp cli/cmd_handeye.cpp cli/cmd_experiment.cpp APPEND PROPERTY COMPILE_DEFINITIONS
             PLATEHAND_VERSION="${PROJECT_VERSION}" PLATEHAND_GIT_COMMIT="${PLATEHAND_GIT_COMMIT}")

# `cmake --install build --prefix P`: the binary in P/bin, the statistics script beside
# the default configs in P/share/platehand (the binary finds the script there).
install(TARGETS platehand RUNTIME DESTINATION bin)
install(PROGRAMS experiment_stats.py latency_plot.py DESTINATION share/platehand)
install(FILES ${PROJECT_SOURCE_DIR}/config/default/robot.yaml ${PROJECT_SOURCE_DIR}/config/default/lab.yaml
              ${PROJECT_SOURCE_DIR}/config/default/mockup_lab.yaml DESTINATION share/platehand/config)

# The boot service: the unit, the service user (systemd-sysusers) and, once, the configs
# in /etc/platehand and the API token.
set(PLATEHAND_CONFIG_DIR "/etc/platehand" CACHE PATH "Where the installed service reads robot.yaml, lab.yaml and api-token")
set(PLATEHAND_BINARY "${CMAKE_INSTALL_PREFIX}/bin/platehand")
configure_file(systemd/platehand.service.in ${CMAKE_CURRENT_BINARY_DIR}/platehand.service @ONLY)
# The same unit naming the build tree's binary, for `systemd-analyze verify` in the tests.
set(PLATEHAND_BINARY_INSTALLED "${PLATEHAND_BINARY}")
set(PLATEHAND_BINARY "${CMAKE_RUNTIME_OUTPUT_DIRECTORY}/platehand")
file(MAKE_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR}/verify)
configure_file(systemd/platehand.service.in ${CMAKE_CURRENT_BINARY_DIR}/verify/platehand.service @ONLY)
set(PLATEHAND_BINARY "${PLATEHAND_BINARY_INSTALLED}")
configure_file(systemd/install_configs.cmake.in ${CMAKE_CURRENT_BINARY_DIR}/install_configs.cmake @ONLY)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/platehand.service DESTINATION lib/systemd/system)
install(FILES systemd/platehand.sysusers DESTINATION lib/sysusers.d RENAME platehand.conf)
install(SCRIPT ${CMAKE_CURRENT_BINARY_DIR}/install_configs.cmake)
