# SICK TiM / LMS scanners over SOPAS (CoLa A and B), and the device side on
# loopback.
sidestep_driver(sick_tim SOURCES src/cola.cpp src/lmdscandata.cpp src/session.cpp EMULATOR emulator/emulator.cpp)
