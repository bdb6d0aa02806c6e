# The soak's board: config3's door card over FRI 2.7 at 1 kHz with the
# laser person, the path closed by a fourth segment back to the start so
# that sidestep-cell --repeat runs it again and again (tests/cell_e2e.py soak).
name: soak-c3-laser-fri
rate_hz: 1000
robot: {model: iiwa7, flange: media_flange_electric, tool_m: [0, 0, 0.10], q0_deg: [-35, 40, 0, -80, 0, 60, 0]}
path:
  # 1: from home down to the first clip (collision avoidance on)
  - {type: line, from: [0.45, -0.35, 0.70], to: [0.62, -0.05, 0.50], speed_mps: 0.20, avoidance: true}
  # 2: clip insertion along the card's curved edge, reduced speed (collision avoidance off)
  - {type: arc, to: [0.77, 0.10, 0.50], centre: [0.62, 0.10, 0.50], speed_mps: 0.05, avoidance: false}
  # 3: back up and away (collision avoidance on)
  - {type: line, to: [0.45, 0.35, 0.70], speed_mps: 0.20, avoidance: true}
  # 4: back to the start for the next card (collision avoidance on): the path is closed, --repeat runs it again
  - {type: line, to: [0.45, -0.35, 0.70], speed_mps: 0.20, avoidance: true}
hold_goal_in_safety_zone: true   # the paper's automotive algorithm
floor_z_m: -0.85
devices:
  robot: {type: fri, address: 127.0.0.1, framing: crc32}
  laser: {type: sick_tim, address: 127.0.0.1}
layout: {rt_cpu: -1, rt_priority: 80, io_cpu: -1}
