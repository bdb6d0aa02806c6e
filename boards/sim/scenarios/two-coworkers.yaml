name: two-coworkers
description: "configuration 3's door card with two co-workers: one reaches in from the side at the first segment while the other walks past in front of the robot"
duration_s: 20
board: paper-c3-door-card              # boards/cells/paper-c3-door-card.yaml: robot, path, cell logic
humans:
  # Person 0 stands at the robot's side (-y), facing +y, and reaches over
  # the start of segment 1 from 0.8 s to 3.2 s, then steps back.
  - floor_z_m: -0.85
    keyframes:
      - {t: 0.0, x: 0.45, y: -1.9, yaw_deg: 90, right: [10, 0, 20], left: [5, 0, 10]}
      - {t: 0.8, x: 0.45, y: -1.05, yaw_deg: 90, right: [10, 0, 20], left: [5, 0, 10]}
      - {t: 1.5, x: 0.45, y: -1.05, yaw_deg: 90, right: [95, 0, 10], left: [5, 0, 10]}
      - {t: 3.2, x: 0.45, y: -1.05, yaw_deg: 90, right: [95, 0, 10], left: [5, 0, 10]}
      - {t: 3.8, x: 0.45, y: -1.05, yaw_deg: 90, right: [10, 0, 20], left: [5, 0, 10]}
      - {t: 4.8, x: 0.45, y: -1.9, yaw_deg: 90, right: [10, 0, 20], left: [5, 0, 10]}
  # Person 1 walks past in front of the robot, along -y at x = 1.0 m and
  # 1.2 m/s, arms at rest, while the robot is on the clip insertion (CA
  # off): the guard switches avoidance on and holds the goal.
  - floor_z_m: -0.85
    keyframes:
      - {t: 0.0, x: 1.0, y: 2.6, yaw_deg: -90, right: [5, 0, 10], left: [5, 0, 10]}
      - {t: 2.8, x: 1.0, y: 2.6, yaw_deg: -90, right: [5, 0, 10], left: [5, 0, 10]}
      - {t: 5.0, x: 1.0, y: 0.0, yaw_deg: -90, right: [5, 0, 10], left: [5, 0, 10]}
      - {t: 7.2, x: 1.0, y: -2.6, yaw_deg: -90, right: [5, 0, 10], left: [5, 0, 10]}
criteria:
  min_distance_at_most_m: 0.30
  completion_time_at_most_s: 18
  overshoot_at_most_m: 0.005
  working_deviation_at_most_m: 0.002
