# sidestep-cell's end-to-end board with the worn tracker: config1-xy's cell
# (boards/cells/paper-c1-plane-xy.yaml) over KST at 25 Hz, the person wearing a
# Polhemus Liberty's five sensors on a pty (its path and the robot's port come from
# sidestep-world through --at). The person faces 143.1 deg in the calibration pose,
# where config1-xy's person stands. tests/cell_e2e.py.
name: e2e-c1-liberty-kst
rate_hz: 25
robot: {model: iiwa7, flange: media_flange_electric, tool_m: [0, 0, 0.10], q0_deg: [-30, 50, 0, -70, 0, 60, 0]}
path:
  - {type: line, from: [0.38, -0.26, 0.25], to: [0.80, 0.30, 0.25], speed_mps: 0.20, avoidance: true}
# With --human-source sensors, the person wears a Polhemus Liberty's five
# sensors, as in the paper's configurations 1 and 2: each body part's
# position and orientation (docs/body-estimate.md). The source stands on
# the table's edge; the error model is the tracker block's defaults.
imu_suit: {link: liberty, calibration_heading_deg: 143.1}
tracker: {source_m: [1.0, -0.6, 0.0], source_yaw_deg: 90}
devices:
  robot: {type: kst, address: 127.0.0.1}
  imu: {type: liberty, address: /dev/null}
