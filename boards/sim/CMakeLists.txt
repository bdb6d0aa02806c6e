# boards/sim: the host cell simulation (sidestep-sim) and its scenarios,
# and the scan scene renderer (also cross-built: the perception tests run
# on every target).
add_library(sidestep_scan_scene STATIC scene/scan_scene.cpp)
add_library(sidestep::scan_scene ALIAS sidestep_scan_scene)
target_include_directories(sidestep_scan_scene PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/scene)
target_link_libraries(sidestep_scan_scene PUBLIC sidestep::core sidestep::sick_tim)
sidestep_warnings(sidestep_scan_scene)
sidestep_sanitize(sidestep_scan_scene)

# The simulation itself is a host program: not cross-built, and left out
# of a build with SIDESTEP_BUILD_SIM=OFF (tests/run.sh: the x86_64-ipc
# build, which ships the tools and the controller, not the simulation).
option(SIDESTEP_BUILD_SIM "Build the host cell simulation (sidestep-sim) and its tests" ON)
if(CMAKE_CROSSCOMPILING OR NOT SIDESTEP_BUILD_SIM)
  return()
endif()

find_package(CLI11 REQUIRED NO_CMAKE_FIND_ROOT_PATH)
find_package(nlohmann_json REQUIRED NO_CMAKE_FIND_ROOT_PATH)

add_library(sidestep_sim STATIC scenario.cpp sim.cpp campaign.cpp laser.cpp imu_suit.cpp robot_links.cpp)
target_include_directories(sidestep_sim PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(sidestep_sim PUBLIC sidestep::core sidestep::hal sidestep::board sidestep::person_sources PRIVATE sidestep::sick_tim_emulator sidestep::technaid_can_emulator sidestep::xsens_xbus_emulator sidestep::polhemus_liberty_emulator sidestep::kuka_kst_emulator util sidestep::kuka_fri_emulator sidestep::scan_scene sidestep::yaml_cpp nlohmann_json::nlohmann_json)
target_compile_definitions(sidestep_sim PRIVATE
  SIDESTEP_SIM_SCENARIOS_DIR="${CMAKE_CURRENT_SOURCE_DIR}/scenarios")
sidestep_warnings(sidestep_sim)
sidestep_sanitize(sidestep_sim)
sidestep_sanitize_optimised(sidestep_sim)

add_executable(sidestep-sim main.cpp)
sidestep_cli_source(main.cpp)
target_link_libraries(sidestep-sim PRIVATE sidestep_sim sidestep::cli)
target_compile_definitions(sidestep-sim PRIVATE SIDESTEP_SIM_PLOT_SCRIPT="${CMAKE_CURRENT_SOURCE_DIR}/plot.py"
                                               SIDESTEP_SIM_REPLAY_SCRIPT="${CMAKE_CURRENT_SOURCE_DIR}/replay.py"
                                               SIDESTEP_SIM_CAMPAIGN_SCRIPT="${CMAKE_CURRENT_SOURCE_DIR}/campaign_page.py")
# sidestep-world: the robot and the person, emulated on real time in a
# process of their own, for sidestep-cell's end-to-end tests (world.cpp).
add_executable(sidestep-world world.cpp)
sidestep_cli_source(world.cpp)
target_link_libraries(sidestep-world PRIVATE sidestep_sim sidestep::cli sidestep::flexisoft_gcan_emulator sidestep::kuka_fri_emulator
                                             sidestep::kuka_kst_emulator sidestep::sick_tim_emulator sidestep::scan_scene
                                             sidestep::polhemus_liberty_emulator sidestep::technaid_can_emulator
                                             sidestep::xsens_xbus_emulator ${SIDESTEP_ZLIB_LIBRARY} util)
sidestep_warnings(sidestep-world)
sidestep_sanitize(sidestep-world)
# sidestep-replay DIR: the replay page of any run directory (a simulation, a
# campaign's --replay K, a cell's log): boards/sim/replay.py, next to
# sidestep-sim in the build tree (a host tool, as the simulation).
file(WRITE ${CMAKE_CURRENT_BINARY_DIR}/sidestep-replay
     "#!/bin/sh\nexec /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/replay.py \"$@\"\n")
file(CHMOD ${CMAKE_CURRENT_BINARY_DIR}/sidestep-replay PERMISSIONS OWNER_READ OWNER_WRITE OWNER_EXECUTE GROUP_READ
     GROUP_EXECUTE WORLD_READ WORLD_EXECUTE)
sidestep_warnings(sidestep-sim)
sidestep_sanitize(sidestep-sim)

if(SIDESTEP_BUILD_TESTS AND NOT CMAKE_CROSSCOMPILING)
  add_subdirectory(tests)
endif()
