# amcl_corridor_tracking with 5 people walking the corridor (issue 12): the same drive, map,
# parameters and thresholds; the people are not in the map, so every scan has returns the
# map does not explain. The 0-people row is amcl_corridor_tracking itself
# (twin sweep scenarios/amcl_corridor_tracking.yaml --seeds 5).
# Measured (seeds 0-9): 9/10, so this sweep FAILS its goal: seed 2's heading error reaches
# 0.52 deg (> 0.5); worst position error 0.045 m (without people: 10/10, 0.042 m, 0.13 deg).
name: people_amcl_tracking_5
description: >
  AMCL (the Kobuki's nav2 file) is told the start pose and tracks the Kobuki 20 m down
  paper 001's corridor at 0.5 m/s and back 10 m, while 5 people walk the corridor between
  x = 2 and 30 m in the lanes beside the robot's line (the robot drives a fixed script and
  cannot avoid anyone, so nobody crosses its line; a person who meets it waits).
tags: [long]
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
  - drive: {distance: 20.0, speed: 0.5}
  - rotate: {angle_deg: 180, rate_deg_s: 45}
  - drive: {distance: 10.0, speed: 0.5}
people:   # in the two lanes, clear of the robot's line y = 0.925 (docs/scenarios.md, People)
  - {path: [[2.0, 0.35], [30.0, 0.35]], speed: 1.2, loop: true}                   # walks the plain-wall lane
  - {random: {count: 2, region: {x: [2.0, 30.0], y: [0.25, 0.45]}}, speed: 0.8}
  - {random: {count: 2, region: {x: [2.0, 30.0], y: [1.40, 1.60]}}, speed: 1.0}   # door lane
seeds: 10
duration_limit: 200
expect:
  run:
    - {metric: max_position_error_after_first_metre, "<=": 0.05, unit: m,
       source: "goal: paper 001's success criterion (0.05 m) holds with people in the corridor, as without"}
    - {metric: max_heading_error_after_first_metre, "<=": 0.5, unit: deg,
       source: "goal: paper 001's success criterion (0.5 deg) holds with people in the corridor, as without"}
    - {metric: collisions, "==": 0, source: "goal: nobody walks into the robot"}
