# sidestep-cell's end-to-end board: config3's door card (boards/cells/paper-c3-door-card.yaml)
# with the laser person only, the robot over kst at 25 Hz, every device on loopback
# (the ports come from sidestep-world through --at). tests/cell_e2e.py.
name: e2e-c3-laser-kst
rate_hz: 25
robot: {model: iiwa7, flange: media_flange_electric, tool_m: [0, 0, 0.10], q0_deg: [-35, 40, 0, -80, 0, 60, 0]}
path:
  # 1: from home down to the first clip (collision avoidance on)
  - {type: line, from: [0.45, -0.35, 0.70], to: [0.62, -0.05, 0.50], speed_mps: 0.20, avoidance: true}
  # 2: clip insertion along the card's curved edge, reduced speed (collision avoidance off)
  - {type: arc, to: [0.77, 0.10, 0.50], centre: [0.62, 0.10, 0.50], speed_mps: 0.05, avoidance: false}
  # 3: back up and away (collision avoidance on)
  - {type: line, to: [0.45, 0.35, 0.70], speed_mps: 0.20, avoidance: true}
hold_goal_in_safety_zone: true   # the paper's automotive algorithm
floor_z_m: -0.85
devices:
  robot: {type: kst, address: 127.0.0.1}
  laser: {type: sick_tim, address: 127.0.0.1}
layout: {rt_cpu: -1, rt_priority: 80, io_cpu: -1}
