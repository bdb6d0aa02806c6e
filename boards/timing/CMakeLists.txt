# sidestep-rt-timing: worst-case timing of the control step (see README).
# Header-only: the host's copies serve a cross build too.
find_package(CLI11 REQUIRED NO_CMAKE_FIND_ROOT_PATH)
find_package(nlohmann_json REQUIRED NO_CMAKE_FIND_ROOT_PATH)
add_executable(sidestep-rt-timing rt_timing.cpp)
target_link_libraries(sidestep-rt-timing PRIVATE sidestep::core sidestep::hal sidestep::alloc_counter sidestep::cli)
sidestep_warnings(sidestep-rt-timing)
sidestep_sanitize(sidestep-rt-timing)
install(TARGETS sidestep-rt-timing RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR} COMPONENT cell)

# The short run of CI: asserts only what is stable on a shared VM (zero
# allocations, exact bookkeeping, no step error, compute p99 far below the
# period) and records the rest in the JSON.
if(SIDESTEP_BUILD_TESTS AND NOT SIDESTEP_SANITIZE AND NOT CMAKE_CROSSCOMPILING)
  add_test(NAME timing.rt_short
           COMMAND sidestep-rt-timing --seconds 20 --check
                   --json ${PROJECT_BINARY_DIR}/results/rt-timing.json)
  set_tests_properties(timing.rt_short PROPERTIES LABELS timing TIMEOUT 120)
  file(MAKE_DIRECTORY ${PROJECT_BINARY_DIR}/results)
endif()
