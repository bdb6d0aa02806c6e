name: config1-z
description: "paper configuration 1: path along -z from 0.9 to 0.2 m, a forearm along x in the way"
duration_s: 12
board: paper-c1-line-z              # boards/cells/paper-c1-line-z.yaml: robot, path, cell logic
human:
  # The robot stands on a 0.65 m table; the person faces it (-x) with the
  # right forearm horizontal along x at 0.62 m, the hand 8 cm short of the line.
  floor_z_m: -0.65
  # After the robot has passed (t = 5 s) the arm is lowered; the robot must
  # then return to its task.
  keyframes:
    - {t: 0, x: 1.350, y: -0.17, yaw_deg: 180, right: [53.1, 0, 36.9], left: [5, 0, 10]}
    - {t: 5.0, x: 1.350, y: -0.17, yaw_deg: 180, right: [53.1, 0, 36.9], left: [5, 0, 10]}
    - {t: 6.0, x: 1.350, y: -0.17, yaw_deg: 180, right: [5, 0, 10], left: [5, 0, 10]}
criteria:
  min_distance_at_most_m: 0.15
  completion_time_at_most_s: 10
  overshoot_at_most_m: 0.005       # past the path's end, along the arrival (a workpiece would be there)
