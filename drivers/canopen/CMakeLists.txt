# CANopen (CiA 301): the predefined connection set's frames over hal::CanBus.
add_library(sidestep_canopen STATIC src/canopen.cpp src/session.cpp)
add_library(sidestep::canopen ALIAS sidestep_canopen)
target_include_directories(sidestep_canopen PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(sidestep_canopen PUBLIC sidestep::hal)
target_compile_options(sidestep_canopen PRIVATE -fno-exceptions -fno-rtti)
sidestep_warnings(sidestep_canopen)
sidestep_sanitize(sidestep_canopen)

# A CANopen node (SDO server, NMT, heartbeat producer) for the tests.
add_library(sidestep_canopen_emulator STATIC emulator/emulator.cpp)
add_library(sidestep::canopen_emulator ALIAS sidestep_canopen_emulator)
target_include_directories(sidestep_canopen_emulator PUBLIC ${PROJECT_SOURCE_DIR}/drivers)
target_link_libraries(sidestep_canopen_emulator PUBLIC sidestep::canopen)
sidestep_warnings(sidestep_canopen_emulator)
sidestep_sanitize(sidestep_canopen_emulator)
