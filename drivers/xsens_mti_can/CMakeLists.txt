# Xsens MTi-600 family: the CAN output, and the device side on a bus node.
sidestep_driver(xsens_mti_can SOURCES src/mti_can.cpp EMULATOR emulator/emulator.cpp)
