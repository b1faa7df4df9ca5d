find_package(GTest REQUIRED)
include(GoogleTest)

# platehand_test(<name> <source...> LIBS <libs...> [LABELS <labels...>])
function(platehand_test name)
  cmake_parse_arguments(T "" "" "LIBS;LABELS" ${ARGN})
  add_executable(${name} ${T_UNPARSED_ARGUMENTS})
  target_link_libraries(${name} PRIVATE ${T_LIBS} GTest::gtest GTest::gtest_main)
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR})
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
  gtest_discover_tests(${name} PROPERTIES LABELS "${T_LABELS}" DISCOVERY_TIMEOUT 60)
endfunction()

platehand_test(hal_test hal/lifecycle_test.cpp hal/stream_monitor_test.cpp hal/command_check_test.cpp
  LIBS platehand_hal LABELS unit)
platehand_test(rt_test rt/clock_test.cpp rt/loop_test.cpp rt/cycle_stats_test.cpp rt/rt_setup_test.cpp rt/invariant_test.cpp
  LIBS platehand_rt LABELS unit)
# Lock-free hand-off and the threaded log: the TSan build runs these.
platehand_test(rt_concurrency_test rt/spsc_ring_test.cpp rt/latest_mailbox_test.cpp rt/stamped_history_test.cpp rt/rt_log_test.cpp
  rt/loop_thread_test.cpp LIBS platehand_rt LABELS concurrency)
# The RT thread under the executor's link (real and virtual clock); TSan runs these too.
platehand_test(executor_test fsm/executor_test.cpp
  LIBS platehand_executor platehand_drivers_sim LABELS concurrency)
platehand_test(geometry_test geometry/se3_test.cpp geometry/trajectory_test.cpp geometry/touch_localization_test.cpp
  geometry/pose_filter_test.cpp geometry/hand_eye_test.cpp geometry/cell_planner_test.cpp
  LIBS platehand_geometry LABELS unit)
platehand_test(sim_test drivers/sim/world/box_contact_test.cpp drivers/sim/world/sim_cell_test.cpp drivers/sim/world/lab_sim_test.cpp
  drivers/sim/world/study_profile_test.cpp
  drivers/sim/in_process/sim_lab_drivers_test.cpp
  LIBS platehand_drivers_sim LABELS unit)
platehand_test(can_test drivers/can/candump_log_test.cpp drivers/can/udp_wire_test.cpp
  drivers/can/memory_and_log_bus_test.cpp drivers/robotous_rft/rft_test.cpp drivers/canopen_gripper/canopen_test.cpp
  LIBS platehand_drivers_sim platehand_drivers_can platehand_fsm LABELS unit)
target_include_directories(can_test SYSTEM PRIVATE ${MSGPACK_CXX_INCLUDE_DIR})
target_compile_definitions(can_test PRIVATE MSGPACK_NO_BOOST MSGPACK_DEFAULT_API_VERSION=3)
# Needs a kernel with PF_CAN and a vcan: built here, run in the qemu guest by tools/vcan-guest.
add_executable(socketcan_guest_test drivers/can/socketcan_guest_test.cpp)
target_link_libraries(socketcan_guest_test PRIVATE platehand_drivers_can GTest::gtest GTest::gtest_main)
target_include_directories(socketcan_guest_test PRIVATE ${PROJECT_SOURCE_DIR})
set_target_properties(socketcan_guest_test PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)

# python-can 4.1 as the peer, in an isolated network namespace (loopback only).
add_test(NAME interop.python_can
  COMMAND unshare -n ${CMAKE_CURRENT_SOURCE_DIR}/tools/in_netns.sh /usr/bin/python3
          ${CMAKE_CURRENT_SOURCE_DIR}/drivers/can/python_can_interop.py --platehand $<TARGET_FILE:platehand>)
set_tests_properties(interop.python_can PROPERTIES LABELS "interop" TIMEOUT 120)

# ABB EGM against the simulated robot controller over loopback UDP (real clock).
platehand_test(egm_test drivers/abb_egm/egm_codec_test.cpp drivers/abb_egm/egm_driver_test.cpp
  LIBS platehand_drivers_sim platehand_drivers_abb_egm platehand_drivers_abb_egm_proto platehand_fsm LABELS network)

# OnRobot grippers: libmodbus client against the simulated Compute Box's libmodbus server.
platehand_test(onrobot_test drivers/onrobot/onrobot_test.cpp
  LIBS platehand_drivers_sim platehand_drivers_onrobot LABELS network)

# MiR REST: cpp-httplib client against the simulated MiR's cpp-httplib server.
platehand_test(mir_test drivers/mir/mir_test.cpp
  LIBS platehand_drivers_sim platehand_drivers_mir LABELS network)

if(PLATEHAND_BUILD_VISION)
  # The HIL wires of ours: the instrument interface and the wrist camera as MJPEG, over loopback.
  platehand_test(hil_wires_test drivers/hil_instrument/hil_test.cpp drivers/opencv_camera/frame_stamp_test.cpp
    LIBS platehand_drivers_sim platehand_drivers_hil_instrument platehand_drivers_sim_camera platehand_drivers_opencv_camera
    LABELS network)
endif()

platehand_test(scheduler_test fsm/scheduler_test.cpp LIBS platehand_scheduler LABELS unit)
platehand_test(fsm_test fsm/contact_detector_test.cpp fsm/touch_routine_test.cpp fsm/station_fsm_test.cpp
  LIBS platehand_fsm platehand_session LABELS unit)
platehand_test(config_test config/robot_config_test.cpp config/lab_config_test.cpp config/schema_test.cpp config/batch_config_test.cpp
  LIBS platehand_config platehand_drivers_sim LABELS unit)
platehand_test(service_test tools/service/custody_journal_test.cpp
  LIBS platehand_service LABELS unit)
platehand_test(lab_service_test tools/service/lab_service_test.cpp
  LIBS platehand_service LABELS concurrency)
platehand_test(lab_service_batch_test tools/service/lab_service_batch_test.cpp
  LIBS platehand_service LABELS service)
platehand_test(bringup_test tools/bringup/device_table_test.cpp
  LIBS platehand_bringup LABELS unit)
platehand_test(cycle_test tools/session/determinism_test.cpp
  LIBS platehand_session LABELS unit)

if(PLATEHAND_BUILD_VISION)
  platehand_test(lab_test tools/session/lab_session_test.cpp tools/session/lab_batch_refusal_test.cpp LIBS platehand_session LABELS lab)
  # Whole batches of plates: 70-300 s each under ASan, over the executor, world and batch
  # code that lab_test's and the refusal tests' runs cover there (label scenario: the
  # release suite runs them, the sanitizer stage leaves them out).
  platehand_test(lab_batch_test tools/session/lab_batch_test.cpp LIBS platehand_session LABELS scenario)
  platehand_test(stag_test geometry/stag_test.cpp LIBS platehand_session LABELS unit)
  if(PLATEHAND_BUILD_VISION_SWEEPS)
    platehand_test(vision_test geometry/marker_test.cpp LIBS platehand_session platehand_drivers_opencv_camera LABELS vision)
    platehand_test(lab_stag_test tools/session/lab_session_stag_test.cpp LIBS platehand_session LABELS vision)
  endif()
endif()

# The operator-new counter replaces global new/delete: not under sanitizers, which own them.
if(PLATEHAND_SANITIZE STREQUAL "")
  platehand_test(allocation_test tools/allocation_test.cpp LIBS platehand_session LABELS unit)
endif()

# The binary's commands, end to end: exit codes and JSON fields.
add_test(NAME cli.probe_json
  COMMAND ${CMAKE_COMMAND} -DPLATEHAND=$<TARGET_FILE:platehand> -DSCRIPT=probe_json
          -P ${CMAKE_CURRENT_SOURCE_DIR}/tools/cli_checks.cmake)
add_test(NAME cli.bad_arguments
  COMMAND ${CMAKE_COMMAND} -DPLATEHAND=$<TARGET_FILE:platehand> -DSCRIPT=bad_arguments
          -DSOURCE_DIR=${CMAKE_CURRENT_SOURCE_DIR} -P ${CMAKE_CURRENT_SOURCE_DIR}/tools/cli_checks.cmake)
foreach(check localize evals run run_real_clock vision stag can config wires batch)
  add_test(NAME cli.${check}
    COMMAND ${CMAKE_COMMAND} -DPLATEHAND=$<TARGET_FILE:platehand> -DSCRIPT=${check}
            -DSOURCE_DIR=${CMAKE_CURRENT_SOURCE_DIR} -P ${CMAKE_CURRENT_SOURCE_DIR}/tools/cli_checks.cmake)
endforeach()
set_tests_properties(cli.probe_json cli.bad_arguments cli.localize cli.evals cli.config PROPERTIES LABELS "cli")
# Whole protocols through the binary: under ASan each takes 1-4 minutes (cli.run 222 s),
# and the code they drive is the lab, executor and driver code whose own tests ASan runs.
# The release suite runs them; the sanitizer stage leaves out the label "scenario".
set_tests_properties(cli.run cli.run_real_clock cli.vision cli.stag cli.can cli.batch PROPERTIES LABELS "cli;scenario")
# A real-clock pick and place over the wires: the release suite runs it, the sanitizer
# builds (whose drivers' own tests do run) leave it out.
set_tests_properties(cli.wires PROPERTIES LABELS "cli;slow")

# The experiments' statistics on results with trials that released nothing.
add_test(NAME cli.experiment_stats
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/tools/experiment_stats_test.py $<TARGET_FILE:platehand>
                 ${PROJECT_SOURCE_DIR} ${CMAKE_CURRENT_BINARY_DIR}/experiment_stats)
set_tests_properties(cli.experiment_stats PROPERTIES LABELS "cli;scenario")

# Hardware in the loop end to end: platehand hil serving the world on every wire, platehand
# run driving it from another process, each case in a network namespace of its own.
foreach(case e2e recover mir_abort ft_stop gripper kill holding batch)
  add_test(NAME hil.${case}
           COMMAND unshare -n ${CMAKE_CURRENT_SOURCE_DIR}/tools/in_netns.sh /usr/bin/python3
                   ${CMAKE_CURRENT_SOURCE_DIR}/drivers/sim/hil/hil_test.py $<TARGET_FILE:platehand> ${PROJECT_SOURCE_DIR}
                   ${CMAKE_CURRENT_BINARY_DIR}/hil_${case} ${case})
  set_tests_properties(hil.${case} PROPERTIES LABELS "hil;slow" TIMEOUT 400)
endforeach()

# The boot service end to end (tests/tools/service/serve_test.py with its harness and page case;
# -B: no __pycache__ in the source tree; Debian's /usr/bin/python3 with
# python3-prometheus-client; the page case drives Debian's chromium). The page case keeps
# its screenshots in build/tests/serve_page/ as artifacts.
foreach(case notify stall health api custody torn page fault)
  add_test(NAME serve.${case}
           COMMAND /usr/bin/python3 -B ${CMAKE_CURRENT_SOURCE_DIR}/tools/service/serve_test.py $<TARGET_FILE:platehand>
                   ${CMAKE_CURRENT_BINARY_DIR}/serve_${case} ${case})
  set_tests_properties(serve.${case} PROPERTIES LABELS "service" TIMEOUT 300)
endforeach()
# The whole API and the browser page: 100+ s each under ASan (see "scenario" above).
set_tests_properties(serve.api serve.page PROPERTIES LABELS "service;scenario")
find_program(SYSTEMD_ANALYZE systemd-analyze)
if(SYSTEMD_ANALYZE)
  add_test(NAME serve.unit_verifies COMMAND ${SYSTEMD_ANALYZE} verify ${CMAKE_BINARY_DIR}/tools/verify/platehand.service)
  set_tests_properties(serve.unit_verifies PROPERTIES LABELS "service")
endif()

if(PLATEHAND_BUILD_BENCHMARKS AND PLATEHAND_SANITIZE STREQUAL "")
  add_subdirectory(benchmarks)
endif()

# The fleet's master control (assignment, reservations, lost robots), apart from any wire.
platehand_test(fleet_master_test fsm/fleet_master_test.cpp LIBS platehand_fleet LABELS unit)
# VDA 5050: the codec and the AGV's order handling; then every message kind platehand
# sends, checked against the official 2.0.0 schemas by Debian's python3-jsonschema.
platehand_test(vda5050_test drivers/vda5050/vda5050_messages_test.cpp drivers/vda5050/agv_order_fsm_test.cpp
  drivers/vda5050/agv_endpoint_test.cpp LIBS platehand_drivers_vda5050_mqtt LABELS unit)
# The MQTT client on Debian's mosquitto: hooks on the client's own thread, so a hook may
# take a lock held around health() and publish (the deadlock fleet.page found).
add_executable(mqtt_client_test drivers/vda5050/mqtt_client_broker_test.cpp)
target_link_libraries(mqtt_client_test PRIVATE platehand_drivers_vda5050_mqtt GTest::gtest GTest::gtest_main)
target_include_directories(mqtt_client_test PRIVATE ${PROJECT_SOURCE_DIR})
set_target_properties(mqtt_client_test PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
add_test(NAME vda5050.mqtt_client
         COMMAND /usr/bin/python3 -B ${CMAKE_CURRENT_SOURCE_DIR}/drivers/vda5050/with_broker.py $<TARGET_FILE:mqtt_client_test>)
set_tests_properties(vda5050.mqtt_client PROPERTIES LABELS "interop" TIMEOUT 180)
add_executable(vda5050_corpus_writer drivers/vda5050/corpus_writer.cpp)
target_link_libraries(vda5050_corpus_writer PRIVATE platehand_drivers_vda5050)
target_include_directories(vda5050_corpus_writer PRIVATE ${PROJECT_SOURCE_DIR})
set_target_properties(vda5050_corpus_writer PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
add_test(NAME vda5050.schema_peer
         COMMAND ${CMAKE_COMMAND} -E env bash -c
                 "d=$(mktemp -d) && trap 'rm -rf $d' EXIT && $0 $d && /usr/bin/python3 -B $1 $2 $d --expect state=15 --expect connection=3 --expect factsheet=1 --expect visualization=2 --expect order=4 --expect instantActions=6"
                 $<TARGET_FILE:vda5050_corpus_writer> ${CMAKE_CURRENT_SOURCE_DIR}/drivers/vda5050/schema_peer.py
                 ${PROJECT_SOURCE_DIR}/drivers/vda5050/schemas)
set_tests_properties(vda5050.schema_peer PROPERTIES LABELS "interop")
# The AGV endpoint on Debian's mosquitto (loopback, this test's own config), driven by a
# master control on python3-paho-mqtt that checks every message against the schemas.
# Release and ASan run it; TSan does not (label interop, not network): Debian's Paho is
# not built with TSan, which then reports inside it (static recursive mutexes, shared_ptr
# counts it cannot see), and suppressing those hides too much.
add_executable(vda5050_agv_wire_peer drivers/vda5050/agv_wire_peer.cpp)
target_link_libraries(vda5050_agv_wire_peer PRIVATE platehand_fleet_scripted_agv)
target_include_directories(vda5050_agv_wire_peer PRIVATE ${PROJECT_SOURCE_DIR})
set_target_properties(vda5050_agv_wire_peer PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
add_test(NAME vda5050.mqtt_peer
         COMMAND /usr/bin/python3 -B ${CMAKE_CURRENT_SOURCE_DIR}/drivers/vda5050/mqtt_peer_test.py
                 $<TARGET_FILE:vda5050_agv_wire_peer> ${PROJECT_SOURCE_DIR}/drivers/vda5050/schemas)
set_tests_properties(vda5050.mqtt_peer PROPERTIES LABELS "interop" TIMEOUT 180)
# `platehand fleet` as master control of two such AGVs on mosquitto: a batch carried by
# both, and one robot killed while it holds a plate (tests/tools/fleet/fleet_peer_test.py).
add_test(NAME fleet.two_robots
         COMMAND /usr/bin/python3 -B ${CMAKE_CURRENT_SOURCE_DIR}/tools/fleet/fleet_peer_test.py $<TARGET_FILE:platehand>
                 $<TARGET_FILE:vda5050_agv_wire_peer> ${PROJECT_SOURCE_DIR}/drivers/vda5050/schemas)
set_tests_properties(fleet.two_robots PROPERTIES LABELS "interop" TIMEOUT 400)
# `platehand eval fleet-load`: the master's share of a core under 20 simulated robots' state
# at 1 Hz (tests/tools/fleet/fleet_load_test.py).
add_test(NAME fleet.load
         COMMAND /usr/bin/python3 -B ${CMAKE_CURRENT_SOURCE_DIR}/tools/fleet/fleet_load_test.py $<TARGET_FILE:platehand>)
set_tests_properties(fleet.load PROPERTIES LABELS "interop" TIMEOUT 300)
# `platehand fleet --listen`: its API and status page (chromium) over the same two AGVs
# (tests/tools/fleet/fleet_page_test.py); the screenshot stays in build/tests/fleet_page/.
add_test(NAME fleet.page
         COMMAND /usr/bin/python3 -B ${CMAKE_CURRENT_SOURCE_DIR}/tools/fleet/fleet_page_test.py $<TARGET_FILE:platehand>
                 $<TARGET_FILE:vda5050_agv_wire_peer> ${CMAKE_CURRENT_BINARY_DIR}/fleet_page)
set_tests_properties(fleet.page PROPERTIES LABELS "interop" TIMEOUT 400)
# `platehand serve --vda5050`: the boot service as a VDA 5050 AGV, its picks and drops run
# as its own jobs in the built-in lab (tests/tools/fleet/serve_vda5050_test.py).
add_test(NAME fleet.serve_agv
         COMMAND /usr/bin/python3 -B ${CMAKE_CURRENT_SOURCE_DIR}/tools/fleet/serve_vda5050_test.py $<TARGET_FILE:platehand>
                 ${PROJECT_SOURCE_DIR}/drivers/vda5050/schemas)
set_tests_properties(fleet.serve_agv PROPERTIES LABELS "interop" TIMEOUT 600)
# The master control and serve as its AGV, end to end, over a TLS broker that asks every
# client for a certificate (tests/tools/fleet/fleet_tls_test.py).
add_test(NAME fleet.tls
         COMMAND /usr/bin/python3 -B ${CMAKE_CURRENT_SOURCE_DIR}/tools/fleet/fleet_tls_test.py $<TARGET_FILE:platehand>)
# A whole protocol through the binary: "scenario", so the ASan stage leaves it to the release one.
set_tests_properties(fleet.tls PROPERTIES LABELS "interop;scenario" TIMEOUT 600)

# No drivers/ include outside drivers/ and tools/, no driver library linked below them.
add_test(NAME layering.no_driver_below_tools
         COMMAND ${CMAKE_COMMAND} -DSOURCE_DIR=${PROJECT_SOURCE_DIR} -DGRAPH=${CMAKE_BINARY_DIR}/platehand_link_graph.txt
                 -P ${PROJECT_SOURCE_DIR}/tests/tools/layering_check.cmake)
set_tests_properties(layering.no_driver_below_tools PROPERTIES LABELS unit)

# docs/configuration.md's reference is generated from the schema; drift fails.
add_test(NAME docs.readme_config_reference
         COMMAND ${CMAKE_COMMAND} -DSOURCE_DIR=${PROJECT_SOURCE_DIR} -DPLATEHAND=$<TARGET_FILE:platehand>
                 -P ${PROJECT_SOURCE_DIR}/tests/tools/readme_schema_check.cmake)
set_tests_properties(docs.readme_config_reference PROPERTIES LABELS unit)

# A fresh build has no timings of its own, and ctest -j then starts the tests in the order
# above; these costs (about their seconds on the 2-core CI machine) start the longest
# first, so they overlap the many short ones instead of trailing them.
foreach(cost_entry hil.batch=180 hil.recover=140 hil.e2e=110 hil.gripper=100 hil.holding=60 hil.mir_abort=55
                   cli.run_real_clock=55 cli.wires=40 serve.page=30 cli.batch=26 hil.ft_stop=23)
  string(REPLACE "=" ";" cost_pair ${cost_entry})
  list(GET cost_pair 0 cost_test)
  list(GET cost_pair 1 cost_seconds)
  set_tests_properties(${cost_test} PROPERTIES COST ${cost_seconds})
endforeach()
