# SICK TiM / LMS scanners over SOPAS (CoLa A and B).
add_library(sidestep_sick_tim STATIC src/cola.cpp src/lmdscandata.cpp src/session.cpp)
add_library(sidestep::sick_tim ALIAS sidestep_sick_tim)
target_include_directories(sidestep_sick_tim PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(sidestep_sick_tim PUBLIC sidestep::hal)
# Like the core: no exceptions, no RTTI in the driver.
target_compile_options(sidestep_sick_tim PRIVATE -fno-exceptions -fno-rtti)
sidestep_warnings(sidestep_sick_tim)
sidestep_sanitize(sidestep_sick_tim)

# The device side on loopback (tests, the tool's tests, the simulation).
add_library(sidestep_sick_tim_emulator STATIC emulator/emulator.cpp emulator/scene.cpp)
add_library(sidestep::sick_tim_emulator ALIAS sidestep_sick_tim_emulator)
target_include_directories(sidestep_sick_tim_emulator PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/emulator)
target_link_libraries(sidestep_sick_tim_emulator PUBLIC sidestep::sick_tim sidestep::core)
sidestep_warnings(sidestep_sick_tim_emulator)
sidestep_sanitize(sidestep_sick_tim_emulator)

# sidestep-scan: the commissioning tool (also cross-built: it runs on the
# industrial PC). CLI11 and nlohmann-json are header-only: the host copies
# serve every target.
find_package(CLI11 REQUIRED NO_CMAKE_FIND_ROOT_PATH)
find_package(nlohmann_json 3 REQUIRED NO_CMAKE_FIND_ROOT_PATH)
add_executable(sidestep-scan tool/sidestep_scan.cpp)
target_link_libraries(sidestep-scan PRIVATE sidestep::sick_tim sidestep::core CLI11::CLI11 nlohmann_json::nlohmann_json)
sidestep_warnings(sidestep-scan)
sidestep_sanitize(sidestep-scan)
install(TARGETS sidestep-scan RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
