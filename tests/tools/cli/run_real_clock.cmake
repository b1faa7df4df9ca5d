# cli.run_real_clock (tests/tools/cli_checks.cmake includes this with its helpers: run_expect,
# expect_contains, json_number).
# loop.clock: real on a one-step lab: about the simulated time in wall time, with the
# loop statistics (missed cycles within a few percent even on a loaded CI machine).
file(READ ${SOURCE_DIR}/../config/default/robot.yaml robot)
string(REPLACE "clock: virtual" "clock: real" robot "${robot}")
file(WRITE ${CMAKE_CURRENT_BINARY_DIR}/real_robot.yaml "${robot}")
file(READ ${SOURCE_DIR}/../config/default/lab.yaml lab)
string(REGEX REPLACE "\nprotocol:.*$" "\nprotocol:\n  - {station: storage, action: pick}\n" lab "${lab}")
file(WRITE ${CMAKE_CURRENT_BINARY_DIR}/pick_lab.yaml "${lab}")
string(TIMESTAMP t0 "%s")
run_expect(0 run --json --quiet --config ${CMAKE_CURRENT_BINARY_DIR}/real_robot.yaml --lab ${CMAKE_CURRENT_BINARY_DIR}/pick_lab.yaml)
string(TIMESTAMP t1 "%s")
json_number("${LAST_OUT}" clock loop clock)
json_number("${LAST_OUT}" missed loop missed_fraction)
json_number("${LAST_OUT}" sim sim_time_s)
math(EXPR wall "${t1} - ${t0}")
if(NOT clock STREQUAL "real" OR missed GREATER 0.05)
  message(FATAL_ERROR "real-clock run: clock ${clock}, missed fraction ${missed}")
endif()
if(wall LESS 30)
  message(FATAL_ERROR "real-clock run took ${wall} s for ${sim} s of loop time: not real time")
endif()
