# The default suite's people run (issue 12): AMCL tracks the Kobuki 10 m down paper 001's
# corridor while one person walks towards it and past it in the door lane and another walks
# at random in the plain-wall lane. The 5-seed sweeps with 2 and 5 people are
# people_amcl_tracking_2 / _5 (long).
name: people_amcl_tracking_smoke
description: >
  AMCL (the Kobuki's nav2 file) is told the start pose and tracks the Kobuki 10 m at
  0.5 m/s; one person walks from x = 14 m back to x = 2 m between the robot and the doors,
  passing it, and one walks at random beside the plain wall. Neither is in the map.
world: {preset: paper001_corridor, overrides: {floors: [5]}, floor: 5}
robot: {name: kobuki, lidar: {range_max: 8.0}}   # paper 001: 8 m
stack:
  method: amcl
  params:
    params_file: params/nav2_amcl_kobuki.yaml
    likelihood_field_subdivision: 5   # harness extras, as in amcl_corridor_tracking.yaml
    scan_deskew: true
start:
  pose: {x: 1.0, y: 0.925, yaw_deg: 0}
  initial_pose_known: true
  initial_covariance: [0.05, 0.05, 2.0]
script:
  - drive: {distance: 10.0, speed: 0.5}
people:
  - {path: [[14.0, 1.50], [2.0, 1.50]], speed: 1.0}                              # door lane, towards the robot
  - {random: {count: 1, region: {x: [2.0, 14.0], y: [0.25, 0.45]}}, speed: 1.0}   # plain-wall lane
duration_limit: 60
expect:
  run:
    - {metric: max_position_error_after_first_metre, "<=": 0.05, unit: m,
       source: "goal: paper 001's success criterion (0.05 m) holds with people in the corridor, as without"}
    - {metric: max_heading_error_after_first_metre, "<=": 0.5, unit: deg,
       source: "goal: paper 001's success criterion (0.5 deg) holds with people in the corridor, as without"}
    - {metric: collisions, "==": 0, source: "goal: nobody walks into the robot"}
