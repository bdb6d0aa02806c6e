# The cell of scenario config1-y (boards/sim/scenarios/config1-y.yaml): robot, start pose,
# path and the cell logic. Format: docs/scenarios.md ("Board files").
name: paper-c1-line-y
rate_hz: 25
robot: {model: iiwa7, flange: media_flange_electric, tool_m: [0, 0, 0.10], q0_deg: [-35, 35, 0, -75, 0, 70, 0]}
path:
  - {type: line, from: [0.7, -0.40, 0.842], to: [0.7, 0.50, 0.842], speed_mps: 0.26, avoidance: true}
# The workpiece the tool arrives at (a face through the path's end, square
# to the arrival +y) and the table the robot stands on (docs/control-law.md,
# "Fixtures").
fixtures:
  - {name: workpiece, box: {center_m: [0.7, 0.55, 0.842], size_m: [0.30, 0.10, 0.20]}, clearance_m: 0.01, workpiece: true}
  - {name: table, box: {center_m: [0.4, 0.0, -0.05], size_m: [1.6, 1.6, 0.10]}, clearance_m: 0.02}
# With --human-source sensors, the person wears a Polhemus Liberty's five
# sensors, as in the paper's configurations 1 and 2: each body part's
# position and orientation (docs/body-estimate.md). The source stands on
# the table's edge; the error model is the tracker block's defaults.
imu_suit: {link: liberty, calibration_heading_deg: 180}  # where the scenario's person faces at its start
tracker: {source_m: [1.0, -0.6, 0.0], source_yaw_deg: 90}
# What sidestep-cell opens (docs/cell.md; boards/common/devices.hpp): the
# robot over DirectServo at the board's 25 Hz, and the Liberty's serial
# port. The addresses are examples: set them, or --at NAME=ADDRESS.
devices:
  robot: {type: kst, address: 192.168.1.10}
  imu: {type: liberty, address: /dev/ttyUSB0}
layout: {rt_cpu: 1, rt_priority: 80, io_cpu: 0}
