# The cell of scenario config1-y (boards/sim/scenarios/config1-y.yaml): robot, start pose,
# path and the cell logic. Format: docs/scenarios.md ("Board files").
name: paper-c1-line-y
rate_hz: 25
robot: {model: iiwa7, flange: media_flange_electric, tool_m: [0, 0, 0.10], q0_deg: [-35, 35, 0, -75, 0, 70, 0]}
path:
  - {type: line, from: [0.7, -0.40, 0.842], to: [0.7, 0.50, 0.842], speed_mps: 0.26, avoidance: true}
# With --human-source sensors, the person wears a Polhemus Liberty's five
# sensors, as in the paper's configurations 1 and 2: each body part's
# position and orientation (docs/body-estimate.md). The source stands on
# the table's edge; the error model is the tracker block's defaults.
imu_suit: {link: liberty}
tracker: {source_m: [1.0, -0.6, 0.0], source_yaw_deg: 90}
