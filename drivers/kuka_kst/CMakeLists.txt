# KUKA Sunrise Toolbox (KST) DirectServo client, TCP 30001.
add_library(sidestep_kuka_kst STATIC src/wire.cpp src/session.cpp)
add_library(sidestep::kuka_kst ALIAS sidestep_kuka_kst)
target_include_directories(sidestep_kuka_kst PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(sidestep_kuka_kst PUBLIC sidestep::hal sidestep::drivers_common)
# No exceptions; RTTI stays (the session implements the polymorphic robot seam).
target_compile_options(sidestep_kuka_kst PRIVATE -fno-exceptions)
sidestep_warnings(sidestep_kuka_kst)
sidestep_sanitize(sidestep_kuka_kst)
if(SIDESTEP_BUILD_FUZZ)
  target_compile_options(sidestep_kuka_kst PRIVATE -fsanitize=fuzzer-no-link,address,undefined -fno-omit-frame-pointer)
endif()

# The server side on loopback (tests, the simulation, the tool's tests).
add_library(sidestep_kuka_kst_emulator STATIC emulator/emulator.cpp)
add_library(sidestep::kuka_kst_emulator ALIAS sidestep_kuka_kst_emulator)
# Included as "kuka_kst/emulator/emulator.hpp" (every driver has an emulator.hpp).
target_include_directories(sidestep_kuka_kst_emulator PUBLIC ${PROJECT_SOURCE_DIR}/drivers)
target_link_libraries(sidestep_kuka_kst_emulator PUBLIC sidestep::kuka_kst)
sidestep_warnings(sidestep_kuka_kst_emulator)
sidestep_sanitize(sidestep_kuka_kst_emulator)
