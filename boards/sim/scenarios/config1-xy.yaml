name: config1-xy
description: "paper configuration 1: inclined forearm, path in the plane z = 0.25 from (0.38, -0.26) to (0.8, 0.3)"
duration_s: 12
board: paper-c1-plane-xy              # boards/cells/paper-c1-plane-xy.yaml: robot, path, cell logic
human:
  # The robot stands on a 0.85 m table; the person stands beyond the line's far
  # side, the straight right arm inclined down towards it, the hand 8 cm short of it.
  floor_z_m: -0.85
  # After the robot has passed (t = 5 s) the arm is lowered; the robot must
  # then return to its task.
  keyframes:
    - {t: 0, x: 0.936, y: -0.489, yaw_deg: 143.1, right: [52.9, 0, 0], left: [5, 0, 10]}
    - {t: 5.0, x: 0.936, y: -0.489, yaw_deg: 143.1, right: [52.9, 0, 0], left: [5, 0, 10]}
    - {t: 6.0, x: 0.936, y: -0.489, yaw_deg: 143.1, right: [5, 0, 10], left: [5, 0, 10]}
criteria:
  min_distance_at_most_m: 0.15
  completion_time_at_most_s: 10
  overshoot_at_most_m: 0.005       # past the path's end, along the arrival (a workpiece would be there)
