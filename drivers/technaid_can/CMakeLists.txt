# Technaid Tech-IMU sensors on a CAN bus, and the device side on a bus node.
sidestep_driver(technaid_can SOURCES src/techimu.cpp src/session.cpp EMULATOR emulator/emulator.cpp)
