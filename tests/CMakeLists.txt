# GoogleTest suite, run through ctest. FCL and Orocos KDL are oracles here and
# nowhere else: the core never links them.
# GoogleTest: the installed package on the host; in a cross build, the
# target's package from the find roots (tests/deps.sh unpacks arm64's), else
# compiled for the target from Debian's sources.
if(CMAKE_CROSSCOMPILING)
  find_package(GTest QUIET)
  if(NOT GTest_FOUND)
    set(INSTALL_GTEST OFF CACHE BOOL "" FORCE)
    add_subdirectory(/usr/src/googletest ${CMAKE_CURRENT_BINARY_DIR}/googletest EXCLUDE_FROM_ALL)
    # GCC 12's -Wrestrict false positive on a std::string insert inside
    # GoogleTest's own gtest.cc (aarch64, -O3; GCC bug 105329): not our code.
    if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU" AND TARGET gtest)
      target_compile_options(gtest PRIVATE -Wno-restrict)
    endif()
    if(NOT TARGET GTest::gtest_main)
      add_library(GTest::gtest_main ALIAS gtest_main)
    endif()
  endif()
else()
  find_package(GTest REQUIRED)
endif()
include(GoogleTest)

# Oracles (test-only). Absent in a cross build unless their target-arch
# packages are installed; the oracle tests are then skipped at configure time.
find_package(fcl QUIET)
find_package(orocos_kdl QUIET)

# GoogleTest's header, precompiled once and reused by every test target
# (it is most of a small test's compile time: 2.5 of 3.4 s at -O3). It
# links the core for the core's compile options: gcc takes the options
# recorded in a precompiled header over the including file's, and without
# the core's -ffp-contract=off the tests were compiled with fused
# multiply-adds on aarch64 (their results then differed from the core's
# in the last bits).
add_library(sidestep_test_pch STATIC test_pch.cpp)
target_link_libraries(sidestep_test_pch PRIVATE sidestep::core GTest::gtest)
target_precompile_headers(sidestep_test_pch PRIVATE <gtest/gtest.h>)
sidestep_warnings(sidestep_test_pch)
sidestep_sanitize(sidestep_test_pch)

function(sidestep_test name)
  cmake_parse_arguments(T "SERIAL" "LABEL" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${T_SOURCES})
  target_precompile_headers(${name} REUSE_FROM sidestep_test_pch)
  target_link_libraries(${name} PRIVATE sidestep::core GTest::gtest_main ${T_LIBS})
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_compile_definitions(${name} PRIVATE SIDESTEP_TEST_DATA_DIR="${CMAKE_CURRENT_SOURCE_DIR}/data")
  sidestep_warnings(${name})
  sidestep_sanitize(${name})
  if(NOT T_LABEL)
    set(T_LABEL core)
  endif()
  set(serial FALSE)
  if(T_SERIAL)
    set(serial TRUE)  # timing on the real clock: nothing else runs beside it
  endif()
  gtest_discover_tests(${name} DISCOVERY_MODE PRE_TEST
                       PROPERTIES LABELS ${T_LABEL} RUN_SERIAL ${serial})
endfunction()

# The core's unit tests and oracles. tests/run.sh runs them in the two
# shipped builds, x86_64-ipc and aarch64 (host-release and the sanitizer
# build leave them out: the former runs the simulation's campaigns on the
# same code, the latter the core's fuzz targets).
option(SIDESTEP_UNIT_TESTS "Build the core's unit tests and oracles" ON)
# hal's real-time tests, and on the host their ThreadSanitizer build: with
# the unit tests by default (host-release builds them without the rest).
option(SIDESTEP_HAL_RT_TESTS "Build hal's real-time tests (test_hal_rt, hal.rt_tsan)" ${SIDESTEP_UNIT_TESTS})
if(SIDESTEP_UNIT_TESTS)
if(fcl_FOUND)
  sidestep_test(test_capsule_distance SOURCES test_capsule_distance.cpp LIBS fcl)
  sidestep_test(test_fixtures SOURCES test_fixtures.cpp LIBS fcl)
else()
  message(WARNING "FCL not found: the capsule-distance oracle test is not built")
endif()
if(orocos_kdl_FOUND)
  sidestep_test(test_kinematics SOURCES test_kinematics.cpp LIBS ${orocos_kdl_LIBRARIES})
  target_include_directories(test_kinematics PRIVATE ${orocos_kdl_INCLUDE_DIRS})
else()
  message(WARNING "Orocos KDL not found: the kinematics oracle test is not built")
endif()
sidestep_test(test_geometry_cases SOURCES test_geometry_cases.cpp)
sidestep_test(test_batch_distance SOURCES test_batch_distance.cpp)
sidestep_test(test_control_law SOURCES test_control_law.cpp)
sidestep_test(test_cell SOURCES test_cell.cpp)
sidestep_test(test_safety_io SOURCES test_safety_io.cpp)
sidestep_test(test_repulsion_shaping SOURCES test_repulsion_shaping.cpp)
sidestep_test(test_supervisor SOURCES test_supervisor.cpp)
sidestep_test(test_supervisor_gate SOURCES test_supervisor_gate.cpp)
sidestep_test(test_path_human SOURCES test_path_human.cpp)
sidestep_test(test_body_estimate SOURCES test_body_estimate.cpp)
endif()
# hal's real-time pieces (the SPSC ring, the latest-value mailbox, the
# periodic loop): the stress tests hand over SIDESTEP_STRESS_HANDOVERS
# records between two threads (fewer under qemu-user's translation), and
# host builds run the same file under ThreadSanitizer (test_hal_rt_tsan:
# its verdict on the handovers is the memory-order check; the ring and the
# mailbox are headers, the loop and the UDP seam compiled in with it).
if(SIDESTEP_HAL_RT_TESTS)
  sidestep_test(test_hal_rt SOURCES test_hal_rt.cpp LIBS sidestep::hal LABEL hal)
  if(CMAKE_CROSSCOMPILING_EMULATOR)
    target_compile_definitions(test_hal_rt PRIVATE SIDESTEP_STRESS_HANDOVERS=2000000)
  endif()
  if(NOT CMAKE_CROSSCOMPILING AND NOT SIDESTEP_SANITIZE)
    set(hal_src ${PROJECT_SOURCE_DIR}/hal/src)
    add_executable(test_hal_rt_tsan test_hal_rt.cpp ${hal_src}/periodic_loop.cpp ${hal_src}/posix_clock.cpp
                                    ${hal_src}/posix_udp.cpp ${hal_src}/posix_stream.cpp)
    target_include_directories(test_hal_rt_tsan PRIVATE ${PROJECT_SOURCE_DIR}/hal/include)
    target_compile_definitions(test_hal_rt_tsan PRIVATE SIDESTEP_STRESS_HANDOVERS=1000000 SIDESTEP_TSAN)
    target_compile_options(test_hal_rt_tsan PRIVATE -fsanitize=thread -O1 -g1)
    target_link_options(test_hal_rt_tsan PRIVATE -fsanitize=thread)
    target_link_libraries(test_hal_rt_tsan PRIVATE GTest::gtest_main Threads::Threads)
    sidestep_warnings(test_hal_rt_tsan)
    add_test(NAME hal.rt_tsan COMMAND test_hal_rt_tsan)
    # halt_on_error: the first race report fails the test.
    set_tests_properties(hal.rt_tsan PROPERTIES LABELS hal ENVIRONMENT "TSAN_OPTIONS=halt_on_error=1:exitcode=66")
  endif()
endif()
sidestep_test(test_closed_loop SOURCES test_closed_loop.cpp)
# Not in the sanitizer build: the heap is a property of the code, checked in
# the three optimised builds; under ASan it was the slowest file to compile.
# SIDESTEP_NO_HEAP_TEST=OFF leaves it out of another build (tests/run.sh:
# host-release, whose code the two shipped builds' runs cover).
option(SIDESTEP_NO_HEAP_TEST "Build the no-heap check (test_no_heap)" ON)
# Its float half, a translation unit of 45 s (tests/run.sh leaves it out of
# aarch64: x86_64-ipc checks the float core, aarch64 the double one the cell runs).
option(SIDESTEP_NO_HEAP_FLOAT "The no-heap check in float too" ON)
if(NOT SIDESTEP_SANITIZE AND SIDESTEP_NO_HEAP_TEST)
  set(_no_heap_sources test_no_heap.cpp)
  if(SIDESTEP_NO_HEAP_FLOAT)
    list(APPEND _no_heap_sources test_no_heap_float.cpp)
  endif()
  sidestep_test(test_no_heap SOURCES ${_no_heap_sources} LIBS sidestep::alloc_counter)
endif()
sidestep_test(test_board SOURCES test_board.cpp LIBS sidestep::board sidestep::yaml_cpp LABEL boards)
sidestep_test(test_devices SOURCES test_devices.cpp LIBS sidestep::board sidestep::yaml_cpp sidestep::kuka_fri sidestep::kuka_kst LABEL boards)
sidestep_test(test_cli SOURCES test_cli.cpp LIBS sidestep::cli LABEL boards)
sidestep_test(test_person_sources SOURCES test_person_sources.cpp LIBS sidestep::person_sources sidestep::technaid_can sidestep::polhemus_liberty LABEL boards)
# The campaigns' draw (boards/sim's library; host builds with the simulation).
if(TARGET sidestep_sim)
  sidestep_test(test_campaign SOURCES test_campaign.cpp LIBS sidestep_sim LABEL sim)
  # Every robot link against the same promises, through boards/sim's
  # lockstep worlds (the driver against its emulator over loopback).
  sidestep_test(test_robot_link_conformance SOURCES test_robot_link_conformance.cpp LIBS sidestep_sim LABEL drivers)
endif()

# hal, the SICK TiM driver and the perception pipeline. nlohmann-json is
# header-only and architecture-independent: the host copy serves cross builds.
find_package(nlohmann_json 3 REQUIRED NO_CMAKE_FIND_ROOT_PATH)
# The device tests (hal's seams, every driver, the commissioning tools).
# tests/run.sh runs them in host-debug (ASan + UBSan) and cross-built on
# aarch64 (under qemu-user); host-release runs only their SocketCAN VM
# run (below), x86_64-ipc the core's and the boards' tests and the timing
# check.
option(SIDESTEP_DEVICE_TESTS "Build the hal, driver and tool tests" ON)
if(SIDESTEP_DEVICE_TESTS AND NOT SIDESTEP_BUILD_TOOLS)
  message(FATAL_ERROR "SIDESTEP_DEVICE_TESTS needs the tools they run (SIDESTEP_BUILD_TOOLS=ON)")
endif()
if(SIDESTEP_DEVICE_TESTS)
sidestep_test(test_hal_streams SOURCES test_hal_streams.cpp LIBS sidestep::hal sidestep::alloc_counter util LABEL hal)
sidestep_test(test_can_bus SOURCES test_can_bus.cpp LIBS sidestep::hal sidestep::alloc_counter LABEL hal)
sidestep_test(test_socketcan SOURCES test_socketcan.cpp LIBS sidestep::hal sidestep::technaid_can_emulator
              sidestep::xsens_mti_can_emulator
              nlohmann_json::nlohmann_json sidestep::alloc_counter LABEL hal)
sidestep_test(test_canopen SOURCES test_canopen.cpp
              LIBS sidestep::canopen nlohmann_json::nlohmann_json LABEL drivers)
sidestep_test(test_flexisoft_gcan SOURCES test_flexisoft_gcan.cpp
              LIBS sidestep::flexisoft_gcan_emulator sidestep::alloc_counter LABEL drivers)
sidestep_test(test_canopen_session SOURCES test_canopen_session.cpp
              LIBS sidestep::canopen_emulator sidestep::alloc_counter LABEL drivers)
sidestep_test(test_xsens_xbus_recordings SOURCES test_xsens_xbus_recordings.cpp
              LIBS sidestep::xsens_xbus nlohmann_json::nlohmann_json LABEL drivers)
sidestep_test(test_xsens_xbus_session SOURCES test_xsens_xbus_session.cpp
              LIBS sidestep::xsens_xbus_emulator sidestep::alloc_counter util LABEL drivers)
sidestep_test(test_technaid_can SOURCES test_technaid_can.cpp
              LIBS sidestep::technaid_can_emulator sidestep::alloc_counter LABEL drivers)
sidestep_test(test_xsens_mti_can SOURCES test_xsens_mti_can.cpp
              LIBS sidestep::xsens_mti_can_emulator sidestep::alloc_counter LABEL drivers)
sidestep_test(test_polhemus_liberty SOURCES test_polhemus_liberty.cpp
              LIBS sidestep::polhemus_liberty_emulator sidestep::alloc_counter util LABEL drivers)
sidestep_test(test_hal_udp SOURCES test_hal_udp.cpp LIBS sidestep::hal sidestep::alloc_counter LABEL hal)
sidestep_test(test_sick_tim_recordings SOURCES test_sick_tim_recordings.cpp
              LIBS sidestep::sick_tim nlohmann_json::nlohmann_json LABEL drivers)
sidestep_test(test_sick_tim_framing SOURCES test_sick_tim_framing.cpp LIBS sidestep::sick_tim LABEL drivers)
sidestep_test(test_sick_tim_session SOURCES test_sick_tim_session.cpp LIBS sidestep::sick_tim_emulator sidestep::alloc_counter LABEL drivers)
sidestep_test(test_scan_tool SOURCES test_scan_tool.cpp
              LIBS sidestep::sick_tim_emulator sidestep::scan_scene nlohmann_json::nlohmann_json LABEL drivers)
# In a cross build the tool runs under the same emulator as the tests.
list(JOIN CMAKE_CROSSCOMPILING_EMULATOR " " tool_emulator)
target_compile_definitions(test_scan_tool PRIVATE
  SIDESTEP_SCAN_TOOL="${tool_emulator} $<TARGET_FILE:sidestep-scan>")
add_dependencies(test_scan_tool sidestep-scan)
sidestep_test(test_imu_tool SOURCES test_imu_tool.cpp
              LIBS sidestep::xsens_xbus_emulator sidestep::polhemus_liberty_emulator nlohmann_json::nlohmann_json
                   util LABEL drivers)
target_compile_definitions(test_imu_tool PRIVATE
  SIDESTEP_IMU_TOOL="${tool_emulator} $<TARGET_FILE:sidestep-imu>")
add_dependencies(test_imu_tool sidestep-imu)
sidestep_test(test_kuka_fri_codec SOURCES test_kuka_fri_codec.cpp LIBS sidestep::kuka_fri nlohmann_json::nlohmann_json LABEL drivers)
sidestep_test(test_kuka_fri_link SOURCES test_kuka_fri_link.cpp LIBS sidestep::kuka_fri_emulator sidestep::board sidestep::alloc_counter LABEL drivers)
# hal::start_link, the one start-up of every robot link, against KST and FRI over loopback.
sidestep_test(test_link_start SOURCES test_link_start.cpp LIBS sidestep::kuka_fri_emulator sidestep::kuka_kst_emulator sidestep::board LABEL drivers)
# Real-clock timing at 1 kHz: meaningful natively, not under qemu-user's
# instruction translation (the aarch64 preset), where it is not built.
if(NOT CMAKE_CROSSCOMPILING_EMULATOR)
  sidestep_test(test_kuka_fri_realtime SERIAL SOURCES test_kuka_fri_realtime.cpp LIBS sidestep::kuka_fri_emulator sidestep::board LABEL drivers)
endif()
# The FRI codec against python3-protobuf (the same schema compiled by
# protoc): host builds only, the script runs the host's python.
if(NOT CMAKE_CROSSCOMPILING)
  add_executable(fri_wire fri_wire.cpp)
  target_link_libraries(fri_wire PRIVATE sidestep::kuka_fri_emulator)
  sidestep_warnings(fri_wire)
  sidestep_sanitize(fri_wire)
  # Debian's python3 (python3-protobuf is a Debian package), not another one first on PATH.
  find_program(SIDESTEP_DEBIAN_PYTHON3 python3 PATHS /usr/bin NO_DEFAULT_PATH REQUIRED)
  add_test(NAME fri.protobuf_crosscheck
           COMMAND ${SIDESTEP_DEBIAN_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/fri_protobuf_crosscheck.py
                   $<TARGET_FILE:fri_wire> ${SIDESTEP_FRI_PROTO} 500)
  set_tests_properties(fri.protobuf_crosscheck PROPERTIES LABELS drivers)
  # sidestep-robot against its emulators: exit codes, JSON lines, the jog.
  add_test(NAME tools.sidestep_robot
           COMMAND ${SIDESTEP_DEBIAN_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/robot_tool_check.py
                   $<TARGET_FILE:sidestep-robot>)
  set_tests_properties(tools.sidestep_robot PROPERTIES LABELS drivers RUN_SERIAL TRUE)
endif()
sidestep_test(test_kuka_kst_wire SOURCES test_kuka_kst_wire.cpp LIBS sidestep::kuka_kst_emulator LABEL drivers)
sidestep_test(test_kuka_kst_session SOURCES test_kuka_kst_session.cpp LIBS sidestep::kuka_kst_emulator sidestep::board sidestep::alloc_counter LABEL drivers)
sidestep_test(test_hex SOURCES test_hex.cpp LIBS sidestep::drivers_common LABEL drivers)
sidestep_test(test_drivers_common SOURCES test_drivers_common.cpp LIBS sidestep::drivers_common sidestep::hal LABEL drivers)
endif()
# The same SocketCAN tests on a real kernel CAN stack, in a qemu VM booted
# from Debian's kernel (tests/vm/socketcan_vm.sh; the kernel is unpacked by
# tests/deps.sh's sidestep_vm_kernel). A static binary: the VM's initramfs
# has no libraries for it. Host builds with SIDESTEP_VM_TESTS=ON only
# (tests/run.sh turns it on in host-release). Independent of
# SIDESTEP_DEVICE_TESTS: host-release runs it without the other device tests.
option(SIDESTEP_VM_TESTS "Run the SocketCAN tests inside a qemu VM with a real kernel CAN stack" OFF)
if(SIDESTEP_VM_TESTS AND NOT CMAKE_CROSSCOMPILING AND NOT SIDESTEP_SANITIZE)
  add_executable(test_socketcan_vm test_socketcan.cpp)
  # The allocation counter through the linker's --wrap: a static glibc's
  # malloc cannot be replaced.
  add_library(sidestep_alloc_counter_wrap STATIC ${PROJECT_SOURCE_DIR}/hal/src/alloc_counter.cpp)
  target_include_directories(sidestep_alloc_counter_wrap PUBLIC ${PROJECT_SOURCE_DIR}/hal/include)
  target_compile_definitions(sidestep_alloc_counter_wrap PRIVATE SIDESTEP_ALLOC_WRAP)
  target_compile_options(sidestep_alloc_counter_wrap PRIVATE -Wno-mismatched-new-delete)
  target_link_options(sidestep_alloc_counter_wrap INTERFACE -Wl,--wrap=malloc,--wrap=calloc,--wrap=realloc)
  target_link_libraries(test_socketcan_vm PRIVATE sidestep::hal sidestep::technaid_can_emulator
                                                  sidestep::xsens_mti_can_emulator sidestep_alloc_counter_wrap
                                                  nlohmann_json::nlohmann_json GTest::gtest_main)
  # The commissioning tool's object (boards/tools), linked static for the VM's PATH.
  add_executable(sidestep-imu-vm)
  target_link_libraries(sidestep-imu-vm PRIVATE sidestep_imu_main)
  target_link_options(sidestep-imu-vm PRIVATE -static)
  target_link_options(test_socketcan_vm PRIVATE -static)
  target_include_directories(test_socketcan_vm PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  sidestep_warnings(test_socketcan_vm)
  set(SIDESTEP_VM_KERNEL_DIR "${PROJECT_SOURCE_DIR}/build/deps/vm-kernel" CACHE PATH
      "Debian's linux-image-amd64, unpacked (tests/deps.sh: sidestep_vm_kernel)")
  add_test(NAME hal.socketcan_vm
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/vm/socketcan_vm.sh $<TARGET_FILE:test_socketcan_vm>
                   ${SIDESTEP_VM_KERNEL_DIR} ${CMAKE_CURRENT_BINARY_DIR}/vm-socketcan $<TARGET_FILE:sidestep-imu-vm>)
  set_tests_properties(hal.socketcan_vm PROPERTIES LABELS hal TIMEOUT 300)
  # sidestep-cell and sidestep-world in the same VM: config3's door card
  # with the laser and five Tech-IMUs on vcan0 (tests/vm/cell_vm.sh).
  if(TARGET sidestep-cell AND TARGET sidestep-world)
    find_program(SIDESTEP_DEBIAN_PYTHON3 python3 PATHS /usr/bin NO_DEFAULT_PATH REQUIRED)
    add_test(NAME cell.vm.kst_technaid
             COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/vm/cell_vm.sh $<TARGET_FILE:sidestep-cell>
                     $<TARGET_FILE:sidestep-world> ${CMAKE_CURRENT_SOURCE_DIR}/data/cells/e2e-c3-technaid-kst.yaml
                     ${SIDESTEP_VM_KERNEL_DIR} ${CMAKE_CURRENT_BINARY_DIR}/vm-cell ${PROJECT_SOURCE_DIR}
                     ${SIDESTEP_DEBIAN_PYTHON3})
    # Serial (the VM takes both cores) and first (COST: ctest starts the
    # costliest first): after the other tests they would add their minute
    # and a half to the chain of the end-to-end runs instead of preceding
    # it while the other tests wait.
    set_tests_properties(cell.vm.kst_technaid PROPERTIES LABELS cell RUN_SERIAL TRUE TIMEOUT 360 COST 2000)
    # The safety controller's gateway on vcan0: three faults, each followed
    # by the acknowledge button; the faults' timings are their own tests,
    # cell.fault.*, on the console this run leaves (tests/vm/cell_vm_check.py).
    set(_gateway_vm ${CMAKE_CURRENT_BINARY_DIR}/vm-cell-gateway)
    add_test(NAME cell.vm.kst_gateway
             COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/vm/cell_vm.sh $<TARGET_FILE:sidestep-cell>
                     $<TARGET_FILE:sidestep-world> ${CMAKE_CURRENT_SOURCE_DIR}/data/cells/e2e-c3-gateway-kst.yaml
                     ${SIDESTEP_VM_KERNEL_DIR} ${_gateway_vm} ${PROJECT_SOURCE_DIR} ${SIDESTEP_DEBIAN_PYTHON3} gateway)
    set_tests_properties(cell.vm.kst_gateway PROPERTIES LABELS cell RUN_SERIAL TRUE TIMEOUT 360 COST 2000
                                                        FIXTURES_SETUP vm_gateway)
    foreach(fault protective_stop_bit gateway_heartbeat_lost can_silence)
      add_test(NAME cell.fault.${fault}
               COMMAND ${SIDESTEP_DEBIAN_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/vm/cell_vm_check.py
                       ${_gateway_vm}/console-clean.txt gateway ${fault})
      set_tests_properties(cell.fault.${fault} PROPERTIES LABELS cell FIXTURES_REQUIRED vm_gateway TIMEOUT 30)
    endforeach()
  endif()
endif()
if(SIDESTEP_UNIT_TESTS)
  sidestep_test(test_legs SOURCES test_legs.cpp LIBS sidestep::sick_tim_emulator sidestep::scan_scene sidestep::alloc_counter)
endif()

# find_package(sidestep) -> sidestep::core, from an install tree. Not in the
# sanitizer build: its static library needs the sanitizer runtime, which an
# ordinary consumer does not link.
if(NOT SIDESTEP_SANITIZE AND NOT CMAKE_CROSSCOMPILING)
  add_test(NAME package.find_package
           COMMAND ${CMAKE_COMMAND} -DBUILD_DIR=${PROJECT_BINARY_DIR}
                   -DSOURCE_DIR=${CMAKE_CURRENT_SOURCE_DIR}/package
                   -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/package-check
                   -DCXX=${CMAKE_CXX_COMPILER} -DGENERATOR=${CMAKE_GENERATOR}
                   -P ${CMAKE_CURRENT_SOURCE_DIR}/package/check.cmake)
  set_tests_properties(package.find_package PROPERTIES LABELS package)
endif()

# sidestep-cell's command line, on every preset (cross builds: under
# qemu-user): --dry-run resolves a board and an override; on the host, the
# exact exit codes and the refusals (tests/cell_cli_check.py).
if(TARGET sidestep-cell)
  add_test(NAME cell.dry_run COMMAND sidestep-cell --board ${CMAKE_CURRENT_SOURCE_DIR}/data/cells/e2e-c3-laser-fri.yaml
                                     --dry-run --at robot=10.0.0.2:30222)
  set_tests_properties(cell.dry_run PROPERTIES LABELS cell PASS_REGULAR_EXPRESSION "\"port\": 30222")
  # The industrial PC's Debian packages: unpacked, and their sidestep-cell
  # run (arm64 under qemu-user, the x86_64-ipc build's amd64 here).
  if(CMAKE_CROSSCOMPILING AND CMAKE_SYSTEM_PROCESSOR MATCHES "aarch64")
    set(sidestep_deb_arch arm64)
  elseif(CMAKE_CROSSCOMPILING AND CMAKE_SYSTEM_PROCESSOR MATCHES "x86_64")
    set(sidestep_deb_arch amd64)
  endif()
  if(sidestep_deb_arch AND SIDESTEP_BUILD_TOOLS)
    add_test(NAME cell.package
             COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/package_check.sh ${CMAKE_BINARY_DIR}
                     ${CMAKE_CURRENT_SOURCE_DIR}/data/cells/e2e-c3-laser-fri.yaml ${sidestep_deb_arch}
                     ${CMAKE_CROSSCOMPILING_EMULATOR})
    set_tests_properties(cell.package PROPERTIES LABELS cell RUN_SERIAL TRUE)
  endif()
  if(NOT CMAKE_CROSSCOMPILING)
    find_program(SIDESTEP_DEBIAN_PYTHON3 python3 PATHS /usr/bin NO_DEFAULT_PATH REQUIRED)
    add_test(NAME cell.cli COMMAND ${SIDESTEP_DEBIAN_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/cell_cli_check.py
                                   $<TARGET_FILE:sidestep-cell> ${CMAKE_CURRENT_SOURCE_DIR}/data/cells)
    set_tests_properties(cell.cli PROPERTIES LABELS cell)
  endif()
endif()

# sidestep-cell end to end: the cell and sidestep-world (the robot and the
# person emulated on real time) as two processes over loopback
# (tests/cell_e2e.py). One at a time (RESOURCE_LOCK cell_rt: real-time runs,
# their FRI ports), beside the other tests: the cell's RT thread and the
# world (a robot controller is a machine of its own) run SCHED_FIFO.
# Their COST (ctest starts the costliest first) puts the chain of them,
# three and a half minutes, at the front, so that the other tests run beside
# it instead of after it (a fresh clone has no timings of its own).
option(SIDESTEP_CELL_E2E "Run sidestep-cell's end-to-end tests (cell.e2e.*)" ON)
if(TARGET sidestep-cell AND TARGET sidestep-world AND SIDESTEP_CELL_E2E)
  # (fri_xbus, the suit at 1 kHz, is a documented run: the suit is faults_suit's and kst_bystander's, 1 kHz
  # fri_laser's)
  foreach(case fri_laser kst_laser kst_liberty kst_bystander no_sensor bad_input ack)
    add_test(NAME cell.e2e.${case}
             COMMAND ${SIDESTEP_DEBIAN_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/cell_e2e.py $<TARGET_FILE:sidestep-cell>
                     $<TARGET_FILE:sidestep-world> ${CMAKE_CURRENT_SOURCE_DIR}/data/cells ${case})
    set_tests_properties(cell.e2e.${case} PROPERTIES LABELS cell RESOURCE_LOCK cell_rt TIMEOUT 120 COST 1000)
  endforeach()
  # The soak, per commit for 60 s (the documented hour: CELL_E2E_SECONDS=3600).
  add_test(NAME cell.e2e.soak
           COMMAND ${SIDESTEP_DEBIAN_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/cell_e2e.py $<TARGET_FILE:sidestep-cell>
                   $<TARGET_FILE:sidestep-world> ${CMAKE_CURRENT_SOURCE_DIR}/data/cells soak)
  set_tests_properties(cell.e2e.soak PROPERTIES LABELS cell RESOURCE_LOCK cell_rt TIMEOUT 150 COST 1000)
  # The faults, timed from the cell's log: three runs (fixtures) make them
  # in turn, each fault's check is its own test (tests/cell_fault_check.py).
  set(_faults ${CMAKE_CURRENT_BINARY_DIR}/cell-faults)
  foreach(run faults_laser faults_robot faults_suit)
    add_test(NAME cell.e2e.${run}
             COMMAND ${SIDESTEP_DEBIAN_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/cell_e2e.py $<TARGET_FILE:sidestep-cell>
                     $<TARGET_FILE:sidestep-world> ${CMAKE_CURRENT_SOURCE_DIR}/data/cells ${run})
    set_tests_properties(cell.e2e.${run} PROPERTIES LABELS cell RESOURCE_LOCK cell_rt TIMEOUT 120 COST 1000
                                                    ENVIRONMENT CELL_E2E_KEEP=${_faults} FIXTURES_SETUP ${run})
  endforeach()
  foreach(pair faults_laser:scanner_stalls faults_laser:scanner_cable faults_laser:scanner_garbage faults_laser:sigint
               faults_robot:robot_link_lost faults_robot:quality_falls faults_robot:sigterm
               faults_suit:imu_stale faults_suit:imu_corrupt)
    string(REPLACE ":" ";" _p ${pair})
    list(GET _p 0 run)
    list(GET _p 1 fault)
    add_test(NAME cell.fault.${fault}
             COMMAND ${SIDESTEP_DEBIAN_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/cell_fault_check.py ${_faults} ${fault})
    set_tests_properties(cell.fault.${fault} PROPERTIES LABELS cell FIXTURES_REQUIRED ${run} TIMEOUT 30)
  endforeach()
endif()
