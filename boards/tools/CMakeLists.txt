# boards/tools: applications that wire a driver to the core, run on the
# workstation and on the industrial PC (so they are cross-built too).

# sidestep-scan: the SICK commissioning tool (driver + leg perception).
# CLI11 and nlohmann-json are header-only: the host copies serve every target.
find_package(CLI11 REQUIRED NO_CMAKE_FIND_ROOT_PATH)
find_package(nlohmann_json 3 REQUIRED NO_CMAKE_FIND_ROOT_PATH)
if(SIDESTEP_BUILD_TOOLS)
  add_executable(sidestep-scan sidestep_scan.cpp)
  sidestep_cli_source(sidestep_scan.cpp)
  target_link_libraries(sidestep-scan PRIVATE sidestep::sick_tim sidestep::core sidestep::cli)
  sidestep_warnings(sidestep-scan)
  sidestep_sanitize(sidestep-scan)
  install(TARGETS sidestep-scan RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR} COMPONENT cell)

  # sidestep-robot: the robot-link commissioning tool (KST DirectServo, FRI).
  # It links the emulators (--emulate: the loopback runs) and the allocation
  # counter (it reports the heap allocations while streaming).
  add_executable(sidestep-robot sidestep_robot.cpp)
  target_link_libraries(sidestep-robot PRIVATE sidestep::kuka_kst_emulator sidestep::kuka_fri_emulator sidestep::board
                                               sidestep::alloc_counter sidestep::cli)
  sidestep_warnings(sidestep-robot)
  sidestep_sanitize(sidestep-robot)
  install(TARGETS sidestep-robot RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR} COMPONENT cell)
endif()

# sidestep-imu: the IMU commissioning tool (Xsens Xbus over serial, USB, Bluetooth; Tech-IMUs and the
# MTi-600 over SocketCAN; the Polhemus Liberty over serial).
# Compiled once: the SocketCAN VM test links the same object statically
# (tests/CMakeLists.txt, sidestep-imu-vm).
# Without the tools (SIDESTEP_BUILD_TOOLS=OFF) the object is built only
# when that test links it.
add_library(sidestep_imu_main OBJECT sidestep_imu.cpp)
sidestep_cli_source(sidestep_imu.cpp)
if(NOT SIDESTEP_BUILD_TOOLS)
  set_target_properties(sidestep_imu_main PROPERTIES EXCLUDE_FROM_ALL TRUE)
endif()
target_link_libraries(sidestep_imu_main PUBLIC sidestep::xsens_xbus sidestep::technaid_can sidestep::xsens_mti_can
                                               sidestep::polhemus_liberty sidestep::cli)
sidestep_warnings(sidestep_imu_main)
sidestep_sanitize(sidestep_imu_main)
if(SIDESTEP_BUILD_TOOLS)
  add_executable(sidestep-imu)
  target_link_libraries(sidestep-imu PRIVATE sidestep_imu_main)
  sidestep_sanitize(sidestep-imu)
  install(TARGETS sidestep-imu RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR} COMPONENT cell)
endif()
