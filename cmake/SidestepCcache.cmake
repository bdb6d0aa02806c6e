# ccache (Debian's `ccache`) as the compiler launcher, where it is installed.
# A second build on the same machine, in any folder (a fresh clone of the
# same tree included), then compiles only what changed; the compilers, the
# flags and the sources decide every hit, so what is built and tested is the
# same as without it.
# - CCACHE_BASEDIR: the source tree's absolute paths in the compile lines
#   (-I, the PCH's -include) become relative, so two clones share entries.
# - CCACHE_NOHASHDIR: the build folder does not enter the hash (the builds
#   with line tables would otherwise miss in another clone; their debug info
#   then names the first clone's folder, which no test reads).
# - CCACHE_SLOPPINESS: what ccache's manual asks for precompiled headers
#   (pch_defines, time_macros), and the headers' times, which a fresh clone
#   sets anew (include_file_mtime, include_file_ctime).
# - CCACHE_MAXSIZE: room for the five presets' objects.
# SIDESTEP_CCACHE=OFF builds without it.
find_program(SIDESTEP_CCACHE_PROGRAM ccache)
set(_sidestep_ccache_default OFF)
if(SIDESTEP_CCACHE_PROGRAM)
  set(_sidestep_ccache_default ON)
endif()
option(SIDESTEP_CCACHE "Compile through ccache where it is installed" ${_sidestep_ccache_default})
if(SIDESTEP_CCACHE AND SIDESTEP_CCACHE_PROGRAM AND NOT CMAKE_CXX_COMPILER_LAUNCHER)
  set(_sidestep_launcher
      ${CMAKE_COMMAND} -E env
      CCACHE_BASEDIR=${PROJECT_SOURCE_DIR}
      CCACHE_NOHASHDIR=1
      CCACHE_SLOPPINESS=pch_defines,time_macros,include_file_mtime,include_file_ctime
      CCACHE_MAXSIZE=8G
      ${SIDESTEP_CCACHE_PROGRAM})
  set(CMAKE_C_COMPILER_LAUNCHER ${_sidestep_launcher})
  set(CMAKE_CXX_COMPILER_LAUNCHER ${_sidestep_launcher})
  message(STATUS "sidestep: compiling through ${SIDESTEP_CCACHE_PROGRAM}")
endif()
