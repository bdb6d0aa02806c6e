# Polhemus Liberty magnetic tracker: binary records over serial (RS-232 or USB tty).
add_library(sidestep_polhemus_liberty STATIC src/liberty.cpp src/session.cpp)
add_library(sidestep::polhemus_liberty ALIAS sidestep_polhemus_liberty)
target_include_directories(sidestep_polhemus_liberty PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(sidestep_polhemus_liberty PUBLIC sidestep::hal sidestep::drivers_common)
target_compile_options(sidestep_polhemus_liberty PRIVATE -fno-exceptions -fno-rtti)
sidestep_warnings(sidestep_polhemus_liberty)
sidestep_sanitize(sidestep_polhemus_liberty)

# The device side over a pty or socket (tests, the tool's tests).
add_library(sidestep_polhemus_liberty_emulator STATIC emulator/emulator.cpp)
add_library(sidestep::polhemus_liberty_emulator ALIAS sidestep_polhemus_liberty_emulator)
target_include_directories(sidestep_polhemus_liberty_emulator PUBLIC ${PROJECT_SOURCE_DIR}/drivers)
target_link_libraries(sidestep_polhemus_liberty_emulator PUBLIC sidestep::polhemus_liberty)
sidestep_warnings(sidestep_polhemus_liberty_emulator)
sidestep_sanitize(sidestep_polhemus_liberty_emulator)
