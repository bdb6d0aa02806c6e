# Xsens MTi-600 family: the CAN output.
add_library(sidestep_xsens_mti_can STATIC src/mti_can.cpp)
add_library(sidestep::xsens_mti_can ALIAS sidestep_xsens_mti_can)
target_include_directories(sidestep_xsens_mti_can PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(sidestep_xsens_mti_can PUBLIC sidestep::hal sidestep::drivers_common)
target_compile_options(sidestep_xsens_mti_can PRIVATE -fno-exceptions -fno-rtti)
sidestep_warnings(sidestep_xsens_mti_can)
sidestep_sanitize(sidestep_xsens_mti_can)

# The device side on a CAN bus node (tests, the tool's tests).
add_library(sidestep_xsens_mti_can_emulator STATIC emulator/emulator.cpp)
add_library(sidestep::xsens_mti_can_emulator ALIAS sidestep_xsens_mti_can_emulator)
target_include_directories(sidestep_xsens_mti_can_emulator PUBLIC ${PROJECT_SOURCE_DIR}/drivers)
target_link_libraries(sidestep_xsens_mti_can_emulator PUBLIC sidestep::xsens_mti_can)
sidestep_warnings(sidestep_xsens_mti_can_emulator)
sidestep_sanitize(sidestep_xsens_mti_can_emulator)
