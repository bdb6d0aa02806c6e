name: config3
description: "paper configuration 3: door card; CA on segments 1 and 3, off on segment 2 (clip insertion); a co-worker places a sticker with a back-and-forth hand"
duration_s: 20
board: paper-c3-door-card              # boards/cells/paper-c3-door-card.yaml: robot, path, cell logic
human:
  # The co-worker walks in while the robot is on segment 1, reaches over the
  # card to the sticker spot beside it, moves the hand back and forth, holds
  # it there to press the sticker, and leaves.
  floor_z_m: -0.85
  keyframes:
    - {t: 0.0, x: 2.4, y: -0.45, yaw_deg: 180, right: [10, 0, 20], left: [5, 0, 10]}
    - {t: 1.2, x: 1.05, y: -0.45, yaw_deg: 180, right: [10, 0, 20], left: [5, 0, 10]}
    - {t: 1.8, x: 1.05, y: -0.45, yaw_deg: 180, right: [60, 0, 25], left: [5, 0, 10]}
    - {t: 2.2, x: 1.05, y: -0.45, yaw_deg: 180, right: [40, 0, 60], left: [5, 0, 10]}
    - {t: 2.6, x: 1.05, y: -0.45, yaw_deg: 180, right: [60, 0, 25], left: [5, 0, 10]}
    - {t: 3.0, x: 1.05, y: -0.45, yaw_deg: 180, right: [40, 0, 60], left: [5, 0, 10]}
    - {t: 3.4, x: 1.05, y: -0.45, yaw_deg: 180, right: [60, 0, 25], left: [5, 0, 10]}
    - {t: 4.4, x: 1.05, y: -0.45, yaw_deg: 180, right: [60, 0, 25], left: [5, 0, 10]}
    - {t: 5.0, x: 1.05, y: -0.45, yaw_deg: 180, right: [10, 0, 20], left: [5, 0, 10]}
    - {t: 6.4, x: 2.4, y: -0.45, yaw_deg: 180, right: [10, 0, 20], left: [5, 0, 10]}
criteria:
  min_distance_at_most_m: 0.30      # the hand came close: the robot had to react
  completion_time_at_most_s: 18
  overshoot_at_most_m: 0.005       # past the path's end, along the arrival (a workpiece would be there)
  working_deviation_at_most_m: 0.002  # on the clip insertion (CA off), from its entry on
