# SICK Flexi Soft FX0-GCAN: the safety controller's CANopen gateway. The
# cell is its master (session.hpp); the emulator is the gateway on the
# canopen node emulator.
sidestep_driver(flexisoft_gcan SOURCES src/gateway.cpp src/session.cpp LIBS sidestep::canopen
                EMULATOR emulator/emulator.cpp)
target_link_libraries(sidestep_flexisoft_gcan_emulator PUBLIC sidestep::canopen_emulator)
