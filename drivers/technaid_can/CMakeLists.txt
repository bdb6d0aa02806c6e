# Technaid Tech-IMU sensors on a CAN bus.
add_library(sidestep_technaid_can STATIC src/techimu.cpp src/session.cpp)
add_library(sidestep::technaid_can ALIAS sidestep_technaid_can)
target_include_directories(sidestep_technaid_can PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(sidestep_technaid_can PUBLIC sidestep::hal sidestep::drivers_common)
target_compile_options(sidestep_technaid_can PRIVATE -fno-exceptions -fno-rtti)
sidestep_warnings(sidestep_technaid_can)
sidestep_sanitize(sidestep_technaid_can)

# The device side on a CAN bus node (tests, the simulation).
add_library(sidestep_technaid_can_emulator STATIC emulator/emulator.cpp)
add_library(sidestep::technaid_can_emulator ALIAS sidestep_technaid_can_emulator)
target_include_directories(sidestep_technaid_can_emulator PUBLIC ${PROJECT_SOURCE_DIR}/drivers)
target_link_libraries(sidestep_technaid_can_emulator PUBLIC sidestep::technaid_can)
sidestep_warnings(sidestep_technaid_can_emulator)
sidestep_sanitize(sidestep_technaid_can_emulator)
