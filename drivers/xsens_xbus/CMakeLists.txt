# Xsens MTi over Xbus (serial, USB, Bluetooth rfcomm), and the device side
# over a pty or socket.
sidestep_driver(xsens_xbus SOURCES src/xbus.cpp src/session.cpp EMULATOR emulator/emulator.cpp)
