# Polhemus Liberty magnetic tracker: binary records over serial (RS-232 or
# USB tty), and the device side over a pty or socket.
sidestep_driver(polhemus_liberty SOURCES src/liberty.cpp src/session.cpp EMULATOR emulator/emulator.cpp)
