name: config2
description: "paper configuration 2: the robot holds its home pose; a person walks in from the side and leaves"
rate_hz: 25
duration_s: 12
robot: {model: iiwa7, flange: media_flange_electric, tool_m: [0, 0, 0.10], q0_deg: [0, 30, 0, -80, 0, 70, 0]}
path:
  - {type: line, from: [0.50, 0.0, 0.60], to: [0.50, 0.0, 0.60], speed_mps: 0.1, avoidance: true}
human:
  floor_z_m: -0.85
  keyframes:
    - {t: 0.0, x: 0.55, y: 2.5, yaw_deg: -90, right: [5, 0, 10], left: [5, 0, 10]}
    - {t: 2.0, x: 0.55, y: 2.5, yaw_deg: -90, right: [5, 0, 10], left: [5, 0, 10]}
    - {t: 3.0, x: 0.55, y: 1.40, yaw_deg: -90, right: [5, 0, 10], left: [5, 0, 10]}
    - {t: 3.6, x: 0.55, y: 0.70, yaw_deg: -90, right: [5, 0, 10], left: [5, 0, 10]}
    - {t: 4.0, x: 0.55, y: 0.45, yaw_deg: -90, right: [5, 0, 10], left: [5, 0, 10]}
    - {t: 6.0, x: 0.55, y: 0.45, yaw_deg: -90, right: [5, 0, 10], left: [5, 0, 10]}
    - {t: 8.0, x: 0.55, y: 2.5, yaw_deg: -90, right: [5, 0, 10], left: [5, 0, 10]}
criteria:
  reaction_distance_m: [0.35, 0.65]   # the paper: the robot reacts at about 0.5 m
  min_distance_at_most_m: 0.35
