name: config1-y
description: "paper configuration 1: line along y at 0.26 m/s, a forearm along x across the path"
duration_s: 10
board: paper-c1-line-y              # boards/cells/paper-c1-line-y.yaml: robot, path, cell logic
human:
  # The robot stands on a 0.65 m table; the person faces it (-x) with the
  # right forearm held horizontally along x, 12 cm below the path, the hand
  # 5 cm short of the line (the nominal path hits it).
  floor_z_m: -0.65
  keyframes:
    - {t: 0, x: 1.370, y: -0.20, yaw_deg: 180, right: [75, 0, 15], left: [5, 0, 10]}
criteria:
  min_distance_at_most_m: 0.15   # the forearm was really in the way
  completion_time_at_most_s: 10
  overshoot_at_most_m: 0.005       # past the path's end, along the arrival (a workpiece would be there)
