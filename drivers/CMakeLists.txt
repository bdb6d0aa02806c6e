# One folder per device protocol, plus common/: what every driver shares
# (header only: the hex codec, the freshness watch, the link states).
add_library(sidestep_drivers_common INTERFACE)
add_library(sidestep::drivers_common ALIAS sidestep_drivers_common)
target_include_directories(sidestep_drivers_common INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/common/include)
target_compile_features(sidestep_drivers_common INTERFACE cxx_std_20)

# sidestep_driver(<folder> SOURCES <src>... [RTTI] [LIBS <lib>...]
#                 [PRIVATE_LIBS <lib>...] [PRIVATE_INCLUDES <dir>...]
#                 [EMULATOR <src>...])
# Every driver folder's library, the same way: sidestep::<folder>, its
# include/ public, on hal and drivers/common; no exceptions, and no RTTI
# unless RTTI is given (a driver that implements the polymorphic robot
# seam, which RTTI-enabled boards and tests use); the project's warnings and
# sanitizers (a fuzz target that links it instruments it: fuzz/CMakeLists.txt).
# EMULATOR: the device side for the tests,
# the tools' tests and the simulation, sidestep::<folder>_emulator,
# included as "<folder>/emulator/emulator.hpp".
function(sidestep_driver folder)
  cmake_parse_arguments(D "RTTI" "" "SOURCES;LIBS;PRIVATE_LIBS;PRIVATE_INCLUDES;EMULATOR" ${ARGN})
  set(lib sidestep_${folder})
  add_library(${lib} STATIC ${D_SOURCES})
  add_library(sidestep::${folder} ALIAS ${lib})
  target_include_directories(${lib} PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include PRIVATE ${D_PRIVATE_INCLUDES})
  target_link_libraries(${lib} PUBLIC sidestep::hal sidestep::drivers_common ${D_LIBS} PRIVATE ${D_PRIVATE_LIBS})
  target_compile_options(${lib} PRIVATE $<$<COMPILE_LANGUAGE:CXX>:-fno-exceptions>)
  if(NOT D_RTTI)
    target_compile_options(${lib} PRIVATE $<$<COMPILE_LANGUAGE:CXX>:-fno-rtti>)
  endif()
  sidestep_warnings(${lib})
  sidestep_sanitize(${lib})
  if(D_EMULATOR)
    add_library(${lib}_emulator STATIC ${D_EMULATOR})
    add_library(sidestep::${folder}_emulator ALIAS ${lib}_emulator)
    target_include_directories(${lib}_emulator PUBLIC ${PROJECT_SOURCE_DIR}/drivers)
    target_link_libraries(${lib}_emulator PUBLIC ${lib})
    sidestep_warnings(${lib}_emulator)
    sidestep_sanitize(${lib}_emulator)
  endif()
endfunction()

add_subdirectory(sick_tim)
add_subdirectory(kuka_fri)
add_subdirectory(kuka_kst)
add_subdirectory(canopen)
add_subdirectory(flexisoft_gcan)
add_subdirectory(xsens_xbus)
add_subdirectory(technaid_can)
add_subdirectory(xsens_mti_can)
add_subdirectory(polhemus_liberty)
