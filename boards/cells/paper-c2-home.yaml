# The cell of scenario config2 (boards/sim/scenarios/config2.yaml): robot, start pose,
# path and the cell logic. Format: docs/scenarios.md ("Board files").
name: paper-c2-home
rate_hz: 25
robot: {model: iiwa7, flange: media_flange_electric, tool_m: [0, 0, 0.10], q0_deg: [0, 30, 0, -80, 0, 70, 0]}
path:
  - {type: line, from: [0.50, 0.0, 0.60], to: [0.50, 0.0, 0.60], speed_mps: 0.1, avoidance: true}
# The table the robot stands on (docs/control-law.md, "Fixtures"); the
# home pose has no workpiece.
fixtures:
  - {name: table, box: {center_m: [0.4, 0.0, -0.05], size_m: [1.6, 1.6, 0.10]}, clearance_m: 0.02}
# With --human-source sensors, the person wears a Polhemus Liberty's five
# sensors, as in the paper's configurations 1 and 2: each body part's
# position and orientation (docs/body-estimate.md). The source stands on
# the table's edge; the error model is the tracker block's defaults.
imu_suit: {link: liberty, calibration_heading_deg: -90}  # where the scenario's person faces at its start
tracker: {source_m: [1.0, -0.6, 0.0], source_yaw_deg: 90}
# What sidestep-cell opens (docs/cell.md; boards/common/devices.hpp): the
# robot over DirectServo at the board's 25 Hz, and the Liberty's serial
# port. The addresses are examples: set them, or --at NAME=ADDRESS.
devices:
  robot: {type: kst, address: 192.168.1.10}
  imu: {type: liberty, address: /dev/ttyUSB0}
layout: {rt_cpu: 1, rt_priority: 80, io_cpu: 0}
