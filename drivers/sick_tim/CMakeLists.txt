# SICK TiM / LMS scanners over SOPAS (CoLa A and B).
add_library(sidestep_sick_tim STATIC src/cola.cpp src/lmdscandata.cpp src/session.cpp)
add_library(sidestep::sick_tim ALIAS sidestep_sick_tim)
target_include_directories(sidestep_sick_tim PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(sidestep_sick_tim PUBLIC sidestep::hal sidestep::drivers_common)
# Like the core: no exceptions, no RTTI in the driver.
target_compile_options(sidestep_sick_tim PRIVATE -fno-exceptions -fno-rtti)
sidestep_warnings(sidestep_sick_tim)
sidestep_sanitize(sidestep_sick_tim)

# The device side on loopback (tests, the tool's tests, the simulation).
add_library(sidestep_sick_tim_emulator STATIC emulator/emulator.cpp)
add_library(sidestep::sick_tim_emulator ALIAS sidestep_sick_tim_emulator)
target_include_directories(sidestep_sick_tim_emulator PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/emulator)
target_link_libraries(sidestep_sick_tim_emulator PUBLIC sidestep::sick_tim)
sidestep_warnings(sidestep_sick_tim_emulator)
sidestep_sanitize(sidestep_sick_tim_emulator)
