name: config2
description: "paper configuration 2: the robot holds its home pose; a person walks in from the side and leaves"
duration_s: 12
board: paper-c2-home              # boards/cells/paper-c2-home.yaml: robot, path, cell logic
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
  overshoot_at_most_m: 0.005       # past the path's end, along the arrival (a workpiece would be there)
