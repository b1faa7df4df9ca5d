# cli.probe_json (tests/tools/cli_checks.cmake includes this with its helpers: run_expect,
# expect_contains, json_number).
# The detector's own spec, on the ideal world (the study profile's compliant arm stops later).
run_expect(0 probe --trials 12 --seed 3 --profile ideal --json)
json_number("${LAST_OUT}" trials trials)
json_number("${LAST_OUT}" misses misses)
json_number("${LAST_OUT}" p95 contact_error_mm p95)
json_number("${LAST_OUT}" delay detection_delay_ms max)
json_number("${LAST_OUT}" force peak_force_n_max)
if(NOT trials EQUAL 12 OR NOT misses EQUAL 0)
  message(FATAL_ERROR "probe: trials ${trials} misses ${misses}")
endif()
if(p95 GREATER 0.1 OR delay GREATER 3 OR force GREATER 15)
  message(FATAL_ERROR "probe out of spec: p95 ${p95} mm, delay ${delay} ms, force ${force} N")
endif()
