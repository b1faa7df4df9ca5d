# cli.wires (tests/tools/cli_checks.cmake includes this with its helpers: run_expect,
# expect_contains, json_number).
# The study's robot over its wires, each answered by its simulated device side in this
# process: arms over ABB EGM (UDP + protobuf), grippers over Modbus TCP, the base over
# MiR's REST API. First the refusals, then one pick and one place on the real clock.
set(B ${CMAKE_CURRENT_BINARY_DIR}/wires_checks)
file(REMOVE_RECURSE ${B})
file(MAKE_DIRECTORY ${B})
file(WRITE ${B}/egm_virtual.yaml "drivers: {r1: {type: abb_egm, peer: sim}}\n")
run_expect(3 config check --config ${B}/egm_virtual.yaml)
expect_contains("${LAST_ERR}" "drivers.r1.peer")
expect_contains("${LAST_ERR}" "loop.clock: real")
file(WRITE ${B}/no_model.yaml "loop: {clock: real}\ndrivers: {r2_gripper: {type: onrobot, peer: sim, params: {host: 10.0.0.9}}}\n")
run_expect(3 config check --config ${B}/no_model.yaml)
expect_contains("${LAST_ERR}" "drivers.r2_gripper.params.model")
file(WRITE ${B}/no_user.yaml "drivers: {base: {type: mir, params: {host: 10.0.0.9, password: x}}}\n")
run_expect(3 config check --config ${B}/no_user.yaml)
expect_contains("${LAST_ERR}" "drivers.base.params.user")
file(WRITE ${B}/egm_probe.yaml "loop: {clock: real}\ndrivers: {r1: {type: abb_egm, peer: sim}}\n")
run_expect(3 probe --config ${B}/egm_probe.yaml --trials 1)
expect_contains("${LAST_ERR}" "drivers.r1.type")
# A real arm with a simulated sensor on it: refused, naming the device.
file(WRITE ${B}/real_arm_sim_ft.yaml "loop: {clock: real}\ndrivers: {r1: {type: abb_egm, peer: external, params: {port: 36510}}}\n")
run_expect(3 config check --config ${B}/real_arm_sim_ft.yaml)
expect_contains("${LAST_ERR}" "drivers.r1_ft.type")
expect_contains("${LAST_ERR}" "real arm")
# The world in platehand hil's process: nothing here may be simulated, and the clock is real.
file(WRITE ${B}/hil_sim_arm.yaml "loop: {clock: real}\ndrivers: {instruments: {type: hil, peer: external}}\n")
run_expect(3 config check --config ${B}/hil_sim_arm.yaml)
expect_contains("${LAST_ERR}" "drivers.r1.type")
expect_contains("${LAST_ERR}" "platehand hil")
file(WRITE ${B}/hil_virtual.yaml "drivers: {instruments: {type: hil, peer: external}}\n")
run_expect(3 config check --config ${B}/hil_virtual.yaml)
expect_contains("${LAST_ERR}" "loop.clock")
# A real device on the virtual clock, which cannot pause it: refused, naming its key.
foreach(device "r1_ft: {type: robotous_rft, peer: external}" "base: {type: mir, peer: external, params: {user: u, password: p}}"
               "r2: {type: abb_egm, peer: external}")
  file(WRITE ${B}/external_virtual.yaml "drivers: {${device}}\n")
  run_expect(3 config check --config ${B}/external_virtual.yaml)
  string(REGEX MATCH "^[a-z0-9_]+" name "${device}")
  expect_contains("${LAST_ERR}" "drivers.${name}.peer")
  expect_contains("${LAST_ERR}" "loop.clock: real")
endforeach()
file(WRITE ${B}/hil_all.yaml "loop: {clock: real}\ndrivers:\n  r1: {type: abb_egm, peer: external}\n  r2: {type: abb_egm, peer: external}\n  r1_ft: {type: robotous_rft, peer: external}\n  r1_gripper: {type: onrobot, peer: external, params: {model: 2fg7}}\n  r2_gripper: {type: onrobot, peer: external, params: {model: rg2}}\n  camera: {type: stream, params: {url: 'http://127.0.0.1:9/x'}}\n  base: {type: mir, peer: external, params: {user: u, password: p}}\n  instruments: {type: hil, peer: external}\n")
run_expect(0 config check --config ${B}/hil_all.yaml)
run_expect(2 run --config ${B}/hil_all.yaml --runs 2)
expect_contains("${LAST_ERR}" "--runs")
file(WRITE ${B}/stream_no_url.yaml "drivers: {camera: {type: stream}}\n")
run_expect(3 config check --config ${B}/stream_no_url.yaml)
expect_contains("${LAST_ERR}" "drivers.camera.params.url")
# platehand hil's own inputs: a bad fault script and a bad sim.hil key name their key.
function(expect_bad_fault_script name entry what)
  file(WRITE ${B}/faults_${name}.yaml "faults:\n  - ${entry}\n")
  run_expect(3 hil --faults ${B}/faults_${name}.yaml --duration 1)
  expect_contains("${LAST_ERR}" "${what}")
endfunction()
expect_bad_fault_script(bad "{at_s: 2, egm_drop: {arm: r3, ms: 10}}" "faults[0].egm_drop.arm")
expect_bad_fault_script(two "{at_s: 2, on: plate_sealer.start_run, mir_abort: {}}" "faults[0].at_s")
expect_bad_fault_script(call "{on: plate_sealer.dance, mir_abort: {}}" "dance")
expect_bad_fault_script(after "{at_s: 2, after_s: 1, mir_abort: {}}" "faults[0].after_s")
expect_bad_fault_script(after_neg "{on: plate_sealer.docked, after_s: -1, camera_freeze: {ms: 10}}" "faults[0].after_s")
file(WRITE ${B}/hil_port.yaml "sim: {hil: {mir_port: 70000}}\n")
run_expect(3 hil --config ${B}/hil_port.yaml --duration 1)
expect_contains("${LAST_ERR}" "sim.hil.mir_port")
file(WRITE ${B}/hil_gripper.yaml "sim: {hil: {r2_gripper: robotiq}}\n")
run_expect(3 hil --config ${B}/hil_gripper.yaml --duration 1)
expect_contains("${LAST_ERR}" "sim.hil.r2_gripper")
file(WRITE ${B}/hil_map.yaml "sim: {hil: {map_error_mm: 80}}\n")
run_expect(3 hil --config ${B}/hil_map.yaml --duration 1)
expect_contains("${LAST_ERR}" "sim.hil.map_error_mm")
# A world nobody drove has no placement to vouch for: exit 1, saying so; its truth is the
# lab file off by the default map error.
run_expect(1 hil --duration 1)
expect_contains("${LAST_OUT}" "no placement happened")
expect_contains("${LAST_OUT}" "truth of plate_sealer")
# The MiR over REST on the virtual clock: the whole CMC protocol, deterministic.
file(WRITE ${B}/mir.yaml "drivers: {base: {type: mir, peer: sim, params: {user: platehand, password: platehand}}}\n")
run_expect(0 run --config ${B}/mir.yaml --json --quiet)
json_number("${LAST_OUT}" completed completed)
if(NOT completed EQUAL 1)
  message(FATAL_ERROR "CMC protocol with the base over MiR REST did not complete:\n${LAST_OUT}")
endif()
# Everything on its wire, real clock: one pick, one place, scored by the referee.
file(READ ${SOURCE_DIR}/../config/default/robot.yaml robot)
string(REPLACE "clock: virtual" "clock: real" robot "${robot}")
# The simulated controllers share this loaded 2-core machine with the loop and the other
# tests: their world thread, at normal priority, has gaps a robot controller's own
# computer does not (up to 30 ms measured alone; beyond 50 ms beside a virtual-clock
# session's flat-out RT thread, which failed a fresh-clone run at 3fe9c4c), so the
# streams' stale bound is 150 ms here. That is also loop.stale_after_ms, the bound of R1's
# simulated F/T stream (the same world thread stamps it), which every R1 move watches: at
# its 3 ms default a fresh-clone run (beebcc4) had every move of a touch end stale_stream.
# The bounds themselves are the hil.* and driver tests'.
string(REPLACE "  stale_after_ms: 3.0 " "  stale_after_ms: 150 " robot "${robot}")
if(NOT robot MATCHES "\n  stale_after_ms: 150 ")
  message(FATAL_ERROR "robot.yaml's loop.stale_after_ms line changed: this test no longer sets its bound")
endif()
string(REPLACE "  r1: {type: sim}" "  r1: {type: abb_egm, peer: sim, params: {stale_after_ms: 150}}" robot "${robot}")
string(REPLACE "  r2: {type: sim}" "  r2: {type: abb_egm, peer: sim, params: {stale_after_ms: 150}}" robot "${robot}")
string(REPLACE "  r1_gripper: {type: sim}" "  r1_gripper: {type: onrobot, peer: sim, params: {model: 2fg7}}" robot "${robot}")
string(REPLACE "  r2_gripper: {type: sim}" "  r2_gripper: {type: onrobot, peer: sim, params: {model: rg2}}" robot "${robot}")
string(REPLACE "  base: {type: sim}" "  base: {type: mir, peer: sim, params: {user: platehand, password: platehand}}" robot "${robot}")
file(WRITE ${B}/wires_robot.yaml "${robot}")
file(READ ${SOURCE_DIR}/../config/default/lab.yaml lab)
string(REGEX REPLACE "\nprotocol:.*$" "\nprotocol:\n  - {station: storage, action: pick}\n  - {station: plate_sealer, action: place}\n" lab "${lab}")
# A quicker base (as in tests/drivers/sim/hil/hil_test.py): the wires are under test, not the travel.
string(REPLACE "  speed_mm_s: 400\n" "  speed_mm_s: 1600\n" lab "${lab}")
string(REPLACE "  dock_time_s: 8\n" "  dock_time_s: 3\n" lab "${lab}")
file(WRITE ${B}/short_lab.yaml "${lab}")
run_expect(0 run --json --quiet --config ${B}/wires_robot.yaml --lab ${B}/short_lab.yaml --trace ${B}/trace.txt)
json_number("${LAST_OUT}" completed completed)
json_number("${LAST_OUT}" score runs 0 outcomes 0 score)
json_number("${LAST_OUT}" missed loop missed_fraction)
if(NOT completed EQUAL 1 OR score LESS 1 OR missed GREATER 0.05)
  message(FATAL_ERROR "pick and place over EGM, Modbus and REST: completed ${completed}, score ${score}, missed ${missed}")
endif()
