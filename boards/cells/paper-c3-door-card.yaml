# The cell of scenario config3 (boards/sim/scenarios/config3.yaml): robot, start pose,
# path and the cell logic. Format: docs/scenarios.md ("Board files").
name: paper-c3-door-card
rate_hz: 25
robot: {model: iiwa7, flange: media_flange_electric, tool_m: [0, 0, 0.10], q0_deg: [-35, 40, 0, -80, 0, 60, 0]}
path:
  # 1: from home down to the first clip (collision avoidance on)
  - {type: line, from: [0.45, -0.35, 0.70], to: [0.62, -0.05, 0.50], speed_mps: 0.20, avoidance: true}
  # 2: clip insertion along the card's curved edge, reduced speed (collision avoidance off)
  - {type: arc, to: [0.77, 0.10, 0.50], centre: [0.62, 0.10, 0.50], speed_mps: 0.05, avoidance: false}
  # 3: back up and away (collision avoidance on)
  - {type: line, to: [0.45, 0.35, 0.70], speed_mps: 0.20, avoidance: true}
# The door card: its top face holds the clip insertion's arc (z = 0.5), and
# the tool rides on it; the table the robot stands on (docs/control-law.md,
# "Fixtures").
fixtures:
  - {name: door_card, box: {center_m: [0.68, 0.04, 0.45], size_m: [0.30, 0.30, 0.10]}, clearance_m: 0.01, workpiece: true}
  - {name: table, box: {center_m: [0.4, 0.0, -0.05], size_m: [1.6, 1.6, 0.10]}, clearance_m: 0.02}
hold_goal_in_safety_zone: true   # the paper's automotive algorithm
# What sidestep-cell opens (docs/cell.md; boards/common/devices.hpp): the
# robot over DirectServo at the board's 25 Hz, the laser scanner, and the
# five Tech-IMUs on a CAN bus. The addresses are examples: set them, or
# --at NAME=ADDRESS.
floor_z_m: -0.85  # the robot stands on a table (the scenario's floor)
# The five Tech-IMUs' suit (link technaid): the wearer calibrates facing
# the robot (180 deg), where config3's person stands.
imu_suit: {link: technaid, calibration_heading_deg: 180}
devices:
  robot: {type: kst, address: 192.168.1.10}
  laser: {type: sick_tim, address: 192.168.1.20}
  imu: {type: technaid, address: "can:can0"}
layout: {rt_cpu: 1, rt_priority: 80, io_cpu: 0}
