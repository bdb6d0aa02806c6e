# sidestep::hal: POSIX seams. The clock and RT-thread pieces are one library;
# the allocation counter is its own, linked only by tests and measurement
# tools (it replaces the global allocator).
add_library(sidestep_hal STATIC src/posix_clock.cpp src/posix_rt.cpp src/periodic_loop.cpp src/robot_link.cpp src/posix_stream.cpp src/posix_udp.cpp
            src/can_bus.cpp src/can_log.cpp src/posix_can.cpp)
add_library(sidestep::hal ALIAS sidestep_hal)
target_include_directories(sidestep_hal PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_compile_features(sidestep_hal PUBLIC cxx_std_20)
find_package(Threads REQUIRED)
target_link_libraries(sidestep_hal PUBLIC Threads::Threads)
# Like the core and the drivers: errors are values, no exceptions. (RTTI
# stays: its polymorphic streams are subclassed by RTTI-enabled tools.)
# (The allocation counter below replaces operator new, which must be able
# to throw std::bad_alloc, so it keeps exceptions.)
target_compile_options(sidestep_hal PRIVATE -fno-exceptions)
sidestep_warnings(sidestep_hal)
sidestep_sanitize(sidestep_hal)

add_library(sidestep_alloc_counter STATIC src/alloc_counter.cpp)
add_library(sidestep::alloc_counter ALIAS sidestep_alloc_counter)
target_include_directories(sidestep_alloc_counter PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_compile_options(sidestep_alloc_counter PRIVATE -Wno-mismatched-new-delete)
sidestep_warnings(sidestep_alloc_counter)
sidestep_sanitize(sidestep_alloc_counter)
