# The cell of scenario config1-y (boards/sim/scenarios/config1-y.yaml): robot, start pose,
# path and the cell logic. Format: docs/scenarios.md ("Board files").
name: paper-c1-line-y
rate_hz: 25
robot: {model: iiwa7, flange: media_flange_electric, tool_m: [0, 0, 0.10], q0_deg: [-35, 35, 0, -75, 0, 70, 0]}
path:
  - {type: line, from: [0.7, -0.40, 0.842], to: [0.7, 0.50, 0.842], speed_mps: 0.26, avoidance: true}
