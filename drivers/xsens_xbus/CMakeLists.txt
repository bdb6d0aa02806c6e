# Xsens MTi over Xbus (serial, USB, Bluetooth rfcomm).
add_library(sidestep_xsens_xbus STATIC src/xbus.cpp src/session.cpp)
add_library(sidestep::xsens_xbus ALIAS sidestep_xsens_xbus)
target_include_directories(sidestep_xsens_xbus PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(sidestep_xsens_xbus PUBLIC sidestep::hal sidestep::drivers_common)
target_compile_options(sidestep_xsens_xbus PRIVATE -fno-exceptions -fno-rtti)
sidestep_warnings(sidestep_xsens_xbus)
sidestep_sanitize(sidestep_xsens_xbus)

# The device side over a pty or socket (tests, the tool's tests, the simulation).
add_library(sidestep_xsens_xbus_emulator STATIC emulator/emulator.cpp)
add_library(sidestep::xsens_xbus_emulator ALIAS sidestep_xsens_xbus_emulator)
target_include_directories(sidestep_xsens_xbus_emulator PUBLIC ${PROJECT_SOURCE_DIR}/drivers)
target_link_libraries(sidestep_xsens_xbus_emulator PUBLIC sidestep::xsens_xbus)
sidestep_warnings(sidestep_xsens_xbus_emulator)
sidestep_sanitize(sidestep_xsens_xbus_emulator)
