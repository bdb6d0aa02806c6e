# ARM Cortex-A72 (e.g. the Raspberry Pi 4 class and several ARM64 IPCs):
# ARMv8-A with CRC, tuned for the A72.
set(CMAKE_C_FLAGS_INIT "-march=armv8-a+crc -mtune=cortex-a72")
set(CMAKE_CXX_FLAGS_INIT "-march=armv8-a+crc -mtune=cortex-a72")
