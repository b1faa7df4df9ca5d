# End-to-end checks of the platehand binary, run by CTest:
#   cmake -DPLATEHAND=<binary> -DSCRIPT=<name> -P cli_checks.cmake
# The helpers are here; each SCRIPT is tests/tools/cli/<name>.cmake.
function(run_expect expected_code)
  execute_process(COMMAND ${PLATEHAND} ${ARGN} RESULT_VARIABLE code OUTPUT_VARIABLE out ERROR_VARIABLE err)
  if(NOT code EQUAL expected_code)
    message(FATAL_ERROR "platehand ${ARGN}: exit ${code}, expected ${expected_code}\nstdout: ${out}\nstderr: ${err}")
  endif()
  set(LAST_OUT "${out}" PARENT_SCOPE)
  set(LAST_ERR "${err}" PARENT_SCOPE)
endfunction()

function(expect_contains text what)
  string(FIND "${text}" "${what}" pos)
  if(pos EQUAL -1)
    message(FATAL_ERROR "expected '${what}' in:\n${text}")
  endif()
endfunction()

function(json_number json out)
  string(JSON value GET "${json}" ${ARGN})
  set(${out} "${value}" PARENT_SCOPE)
endfunction()

# Each check is its own file beside this one: tests/tools/cli/<SCRIPT>.cmake.
set(check ${CMAKE_CURRENT_LIST_DIR}/cli/${SCRIPT}.cmake)
if(NOT EXISTS ${check})
  message(FATAL_ERROR "unknown SCRIPT ${SCRIPT} (no ${check})")
endif()
include(${check})
