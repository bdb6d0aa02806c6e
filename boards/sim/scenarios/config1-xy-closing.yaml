name: config1-xy-closing
description: "configuration 1's plane cell: a second person's forearm closes at 0.4 m/s onto the robot's upper arm (its base-side capsule) from behind, while the scenario's own person holds their forearm over the path"
duration_s: 12
board: paper-c1-plane-xy              # boards/cells/paper-c1-plane-xy.yaml: robot, path, cell logic
humans:
  # config1-xy's person: the straight right arm inclined down towards the
  # path, the hand 8 cm short of it; the robot bends round it.
  - floor_z_m: -0.85
    keyframes:
      - {t: 0, x: 0.936, y: -0.489, yaw_deg: 143.1, right: [52.9, 0, 0], left: [5, 0, 10]}
      - {t: 5.0, x: 0.936, y: -0.489, yaw_deg: 143.1, right: [52.9, 0, 0], left: [5, 0, 10]}
      - {t: 6.0, x: 0.936, y: -0.489, yaw_deg: 143.1, right: [5, 0, 10], left: [5, 0, 10]}
  # Behind the robot, the right arm raised straight at the robot's elbow
  # (0.172, -0.107, 0.685 at the start), this person walks 0.6 m towards it
  # at 0.4 m/s from t = 1 s to 2.5 s: their forearm closes at 0.4 m/s on the
  # elbow end of the upper-arm capsule, while the repulsion from the first
  # person's forearm and the path's pull move the arm towards them. Had the
  # elbow stood still where it starts, the capsules would overlap by 13 mm
  # (43 mm inside d_cr). They hold for 1 s and step back.
  - floor_z_m: -0.85
    keyframes:
      - {t: 0.0, x: -1.1616, y: 0.4574, yaw_deg: -15.00, right: [5, 0, 10], left: [5, 0, 10]}
      - {t: 0.5, x: -1.1616, y: 0.4574, yaw_deg: -15.00, right: [97.8, 0, 0], left: [5, 0, 10]}
      - {t: 1.0, x: -1.1616, y: 0.4574, yaw_deg: -15.00, right: [97.8, 0, 0], left: [5, 0, 10]}
      - {t: 1.188, x: -1.0892, y: 0.4380, yaw_deg: -15.00, right: [97.8, 0, 0], left: [5, 0, 10]}
      - {t: 1.375, x: -1.0167, y: 0.4186, yaw_deg: -15.00, right: [97.8, 0, 0], left: [5, 0, 10]}
      - {t: 1.562, x: -0.9443, y: 0.3992, yaw_deg: -15.00, right: [97.8, 0, 0], left: [5, 0, 10]}
      - {t: 1.750, x: -0.8718, y: 0.3797, yaw_deg: -15.00, right: [97.8, 0, 0], left: [5, 0, 10]}
      - {t: 1.938, x: -0.7994, y: 0.3603, yaw_deg: -15.00, right: [97.8, 0, 0], left: [5, 0, 10]}
      - {t: 2.125, x: -0.7269, y: 0.3409, yaw_deg: -15.00, right: [97.8, 0, 0], left: [5, 0, 10]}
      - {t: 2.312, x: -0.6545, y: 0.3215, yaw_deg: -15.00, right: [97.8, 0, 0], left: [5, 0, 10]}
      - {t: 2.5, x: -0.5820, y: 0.3021, yaw_deg: -15.00, right: [97.8, 0, 0], left: [5, 0, 10]}
      - {t: 3.5, x: -0.5820, y: 0.3021, yaw_deg: -15.00, right: [97.8, 0, 0], left: [5, 0, 10]}
      - {t: 4.5, x: -1.1616, y: 0.4574, yaw_deg: -15.00, right: [97.8, 0, 0], left: [5, 0, 10]}
      - {t: 5.0, x: -1.1616, y: 0.4574, yaw_deg: -15.00, right: [5, 0, 10], left: [5, 0, 10]}
criteria:
  # The promise: never within d_cr (the default), here with two people on
  # two capsules at once; the task done.
  completion_time_at_most_s: 10
  overshoot_at_most_m: 0.005
