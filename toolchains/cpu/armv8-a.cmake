# Any ARMv8-A core (Cortex-A53 and up): baseline instruction set, generic tuning.
set(CMAKE_C_FLAGS_INIT "-march=armv8-a -mtune=generic")
set(CMAKE_CXX_FLAGS_INIT "-march=armv8-a -mtune=generic")
