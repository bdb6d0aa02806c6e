# CANopen (CiA 301): the predefined connection set's frames over hal::CanBus,
# and a CANopen node (SDO server, NMT, heartbeat producer) for the tests.
sidestep_driver(canopen SOURCES src/canopen.cpp src/session.cpp EMULATOR emulator/emulator.cpp)
