name: coworkers-line-y
description: "configuration 1's line along y with two co-workers: one walks past in front of the robot, then the other steps in and holds a forearm across the path ahead of it"
duration_s: 14
board: paper-c1-line-y              # boards/cells/paper-c1-line-y.yaml: the line y = -0.40 to 0.50 m at x = 0.7 m, z = 0.842 m
humans:
  # Person 0 walks along -y at x = 1.05 m and 1.2 m/s, arms at rest,
  # passing the TCP at about 1.4 s.
  - floor_z_m: -0.65
    keyframes:
      - {t: 0.0, x: 1.05, y: 2.6, yaw_deg: -90, right: [5, 0, 10], left: [5, 0, 10]}
      - {t: 2.2, x: 1.05, y: 0.0, yaw_deg: -90, right: [5, 0, 10], left: [5, 0, 10]}
      - {t: 4.4, x: 1.05, y: -2.6, yaw_deg: -90, right: [5, 0, 10], left: [5, 0, 10]}
  # Person 1 walks in once person 0 has passed and holds the right forearm
  # along x, 12 cm below the path at y = 0.3 m (as in config1-y), for 3 s.
  - floor_z_m: -0.65
    keyframes:
      - {t: 0.0, x: 2.6, y: 0.3, yaw_deg: 180, right: [5, 0, 10], left: [5, 0, 10]}
      - {t: 2.6, x: 2.6, y: 0.3, yaw_deg: 180, right: [5, 0, 10], left: [5, 0, 10]}
      - {t: 3.6, x: 1.37, y: 0.3, yaw_deg: 180, right: [5, 0, 10], left: [5, 0, 10]}
      - {t: 4.2, x: 1.37, y: 0.3, yaw_deg: 180, right: [75, 0, 15], left: [5, 0, 10]}
      - {t: 7.2, x: 1.37, y: 0.3, yaw_deg: 180, right: [75, 0, 15], left: [5, 0, 10]}
      - {t: 7.8, x: 1.37, y: 0.3, yaw_deg: 180, right: [5, 0, 10], left: [5, 0, 10]}
      - {t: 9.0, x: 2.6, y: 0.3, yaw_deg: 180, right: [5, 0, 10], left: [5, 0, 10]}
criteria:
  min_distance_at_most_m: 0.20
  completion_time_at_most_s: 14
  overshoot_at_most_m: 0.005
