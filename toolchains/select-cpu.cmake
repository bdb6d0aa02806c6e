# Shared by the toolchain files: the CPU is chosen independently of the
# toolchain, with -DSIDESTEP_CPU=<file in cpu/ without .cmake> (or a preset's
# cache variable); the including toolchain file sets SIDESTEP_CPU_DEFAULT.
if(NOT SIDESTEP_CPU)
  set(SIDESTEP_CPU ${SIDESTEP_CPU_DEFAULT})
endif()
if(NOT EXISTS ${CMAKE_CURRENT_LIST_DIR}/cpu/${SIDESTEP_CPU}.cmake)
  message(FATAL_ERROR "SIDESTEP_CPU=${SIDESTEP_CPU}: no toolchains/cpu/${SIDESTEP_CPU}.cmake")
endif()
list(APPEND CMAKE_TRY_COMPILE_PLATFORM_VARIABLES SIDESTEP_CPU)
include(${CMAKE_CURRENT_LIST_DIR}/cpu/${SIDESTEP_CPU}.cmake)
