# ARM64 industrial PC, cross-compiled with Debian's g++-aarch64-linux-gnu.
# Compilers and find-root modes only; CPU flags are in cpu/.
set(CMAKE_SYSTEM_NAME Linux)
set(CMAKE_SYSTEM_PROCESSOR aarch64)
set(CMAKE_C_COMPILER aarch64-linux-gnu-gcc)
set(CMAKE_CXX_COMPILER aarch64-linux-gnu-g++)

# Find roots: the cross toolchain's sysroot, then the overlay of arm64
# target libraries that tests/deps.sh (sidestep_arm64_overlay) unpacks from
# Debian's arm64 packages (yaml-cpp). -DSIDESTEP_AARCH64_OVERLAY=DIR points
# elsewhere, e.g. at a full target sysroot.
set(SIDESTEP_AARCH64_OVERLAY "${CMAKE_CURRENT_LIST_DIR}/../build/deps/aarch64-linux-gnu"
    CACHE PATH "extra find root with arm64 target libraries")
set(CMAKE_FIND_ROOT_PATH /usr/aarch64-linux-gnu ${SIDESTEP_AARCH64_OVERLAY})
set(CMAKE_FIND_ROOT_PATH_MODE_PROGRAM NEVER)
set(CMAKE_FIND_ROOT_PATH_MODE_LIBRARY ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_INCLUDE ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_PACKAGE ONLY)

# ctest runs the target's binaries under qemu-user (binfmt_misc is not
# assumed), with the target's sysroot for its shared libraries.
set(CMAKE_CROSSCOMPILING_EMULATOR qemu-aarch64 -L /usr/aarch64-linux-gnu)

# The CPU file (cpu/), chosen independently: -DSIDESTEP_CPU=... overrides.
set(SIDESTEP_CPU_DEFAULT armv8-a)
include(${CMAKE_CURRENT_LIST_DIR}/select-cpu.cmake)
