# sidestep-cell's end-to-end board with the IMU suit: config3's door card
# (boards/cells/paper-c3-door-card.yaml) over FRI 2.7 at 1 kHz, the laser person's
# base and the posture from five Xsens MTis, each on a pty (their paths come from sidestep-world through --at).
# The person faces 180 deg in the calibration pose, where config3's person
# stands. tests/cell_e2e.py.
name: e2e-c3-xbus-fri
rate_hz: 1000
robot: {model: iiwa7, flange: media_flange_electric, tool_m: [0, 0, 0.10], q0_deg: [-35, 40, 0, -80, 0, 60, 0]}
path:
  - {type: line, from: [0.45, -0.35, 0.70], to: [0.62, -0.05, 0.50], speed_mps: 0.20, avoidance: true}
  - {type: arc, to: [0.77, 0.10, 0.50], centre: [0.62, 0.10, 0.50], speed_mps: 0.05, avoidance: false}
  - {type: line, to: [0.45, 0.35, 0.70], speed_mps: 0.20, avoidance: true}
hold_goal_in_safety_zone: true   # the paper's automotive algorithm
floor_z_m: -0.85
imu_suit: {link: xbus, calibration_heading_deg: 180}
devices:
  robot: {type: fri, address: 127.0.0.1, framing: crc32}
  laser: {type: sick_tim, address: 127.0.0.1}
  imu: {type: xbus, address: "/dev/null,/dev/null,/dev/null,/dev/null,/dev/null"}
layout: {rt_cpu: -1, rt_priority: 80, io_cpu: -1}
