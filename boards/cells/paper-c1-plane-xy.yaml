# The cell of scenario config1-xy (boards/sim/scenarios/config1-xy.yaml): robot, start pose,
# path and the cell logic. Format: docs/scenarios.md ("Board files").
name: paper-c1-plane-xy
rate_hz: 25
robot: {model: iiwa7, flange: media_flange_electric, tool_m: [0, 0, 0.10], q0_deg: [-30, 50, 0, -70, 0, 60, 0]}
path:
  - {type: line, from: [0.38, -0.26, 0.25], to: [0.80, 0.30, 0.25], speed_mps: 0.20, avoidance: true}
