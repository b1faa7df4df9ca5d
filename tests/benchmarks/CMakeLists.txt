find_package(benchmark REQUIRED)
# Benchmarks are built by the normal build and run by hand (or `tools/test --bench`);
# they are never timing assertions in the test suite.
function(platehand_benchmark name)
  cmake_parse_arguments(B "" "" "LIBS" ${ARGN})
  add_executable(${name} ${B_UNPARSED_ARGUMENTS})
  target_link_libraries(${name} PRIVATE ${B_LIBS} benchmark::benchmark benchmark::benchmark_main)
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR})
endfunction()
platehand_benchmark(bench_rt_cycle bench_rt_cycle.cpp LIBS platehand_app)
platehand_benchmark(bench_geometry bench_geometry.cpp LIBS platehand_geometry)
if(PLATEHAND_BUILD_VISION)
  platehand_benchmark(bench_vision bench_vision.cpp LIBS platehand_drivers_sim_camera)
endif()
