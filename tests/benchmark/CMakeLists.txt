# Benchmarks (opt-in: SIDESTEP_BUILD_BENCHMARKS, the "bench" preset).
find_package(benchmark REQUIRED)
find_package(fcl REQUIRED)
find_package(orocos_kdl REQUIRED)

add_executable(bench_core bench_core.cpp)
target_link_libraries(bench_core PRIVATE sidestep::core benchmark::benchmark fcl ${orocos_kdl_LIBRARIES})
target_include_directories(bench_core PRIVATE ${PROJECT_SOURCE_DIR}/tests ${orocos_kdl_INCLUDE_DIRS})
sidestep_warnings(bench_core)

# One control cycle on fixed inputs, for valgrind callgrind instruction counts.
add_executable(cycle_once cycle_once.cpp)
target_link_libraries(cycle_once PRIVATE sidestep::core)
target_include_directories(cycle_once PRIVATE ${PROJECT_SOURCE_DIR}/tests)
sidestep_warnings(cycle_once)

# One set minimum or every distance, scalar or batch, for callgrind.
add_executable(distance_once distance_once.cpp)
target_link_libraries(distance_once PRIVATE sidestep::core)
target_include_directories(distance_once PRIVATE ${PROJECT_SOURCE_DIR}/tests)
sidestep_warnings(distance_once)
