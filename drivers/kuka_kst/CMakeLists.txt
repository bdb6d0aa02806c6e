# KUKA Sunrise Toolbox (KST) DirectServo client, TCP 30001, and the server
# side on loopback. RTTI: the session implements the robot seam.
sidestep_driver(kuka_kst SOURCES src/wire.cpp src/session.cpp RTTI EMULATOR emulator/emulator.cpp)
