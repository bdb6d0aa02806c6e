# A generic x86-64 industrial PC: the host's gcc, a conservative CPU level,
# and libstdc++/libgcc linked statically so the binaries run on the target's
# older or leaner userland. The built binaries also run here.
set(CMAKE_SYSTEM_NAME Linux)
set(CMAKE_SYSTEM_PROCESSOR x86_64)
set(CMAKE_C_COMPILER gcc)
set(CMAKE_CXX_COMPILER g++)
set(CMAKE_EXE_LINKER_FLAGS_INIT "-static-libstdc++ -static-libgcc")

# The CPU file (cpu/), chosen independently: -DSIDESTEP_CPU=... overrides.
set(SIDESTEP_CPU_DEFAULT x86-64-v2)
include(${CMAKE_CURRENT_LIST_DIR}/select-cpu.cmake)
