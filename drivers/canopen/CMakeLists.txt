# CANopen (CiA 301): the predefined connection set's frames over hal::CanBus.
add_library(sidestep_canopen STATIC src/canopen.cpp)
add_library(sidestep::canopen ALIAS sidestep_canopen)
target_include_directories(sidestep_canopen PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(sidestep_canopen PUBLIC sidestep::hal)
target_compile_options(sidestep_canopen PRIVATE -fno-exceptions -fno-rtti)
sidestep_warnings(sidestep_canopen)
sidestep_sanitize(sidestep_canopen)
