# A generic x86-64 industrial PC: the host's gcc, a conservative CPU level,
# and libstdc++/libgcc linked statically so the binaries run on the target's
# older or leaner userland. The built binaries also run here.
set(CMAKE_SYSTEM_NAME Linux)
set(CMAKE_SYSTEM_PROCESSOR x86_64)
set(CMAKE_C_COMPILER gcc)
set(CMAKE_CXX_COMPILER g++)
set(CMAKE_EXE_LINKER_FLAGS_INIT "-static-libstdc++ -static-libgcc")

# The CPU is chosen independently of the toolchain: -DSIDESTEP_CPU=<file in
# cpu/ without .cmake> (or the preset's cache variable); this is the default.
if(NOT SIDESTEP_CPU)
  set(SIDESTEP_CPU x86-64-v2)
endif()
if(NOT EXISTS ${CMAKE_CURRENT_LIST_DIR}/cpu/${SIDESTEP_CPU}.cmake)
  message(FATAL_ERROR "SIDESTEP_CPU=${SIDESTEP_CPU}: no toolchains/cpu/${SIDESTEP_CPU}.cmake")
endif()
list(APPEND CMAKE_TRY_COMPILE_PLATFORM_VARIABLES SIDESTEP_CPU)
include(${CMAKE_CURRENT_LIST_DIR}/cpu/${SIDESTEP_CPU}.cmake)
