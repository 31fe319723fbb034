# The twin-made bag for benchmarks/mrpt_side_by_side.py (issue 14 part 9): AMCL tracking with the
# Kobuki's nav2 file down paper 001's corridor and back, ~150 s of driving at 10 Hz lidar, ~1500 scans.
name: mrpt_corridor_drive
description: >
  The Kobuki drives 25 m down paper 001's corridor, turns, drives 25 m back, turns and drives
  20 m again at 0.5 m/s, AMCL (scenarios/params/nav2_amcl_kobuki.yaml) tracking from a known start.
world: {preset: paper001_corridor, overrides: {floors: [5]}, floor: 5}
robot: {name: kobuki, lidar: {range_max: 8.0}}
stack:
  method: amcl
  params:
    params_file: ../scenarios/params/nav2_amcl_kobuki.yaml
    likelihood_field_subdivision: 5
    scan_deskew: true
start:
  pose: {x: 1.0, y: 0.925, yaw_deg: 0}
  initial_pose_known: true
  initial_covariance: [0.05, 0.05, 2.0]
script:
  - drive: {distance: 25.0, speed: 0.5}
  - rotate: {angle_deg: 180, rate_deg_s: 45}
  - drive: {distance: 25.0, speed: 0.5}
  - rotate: {angle_deg: 180, rate_deg_s: 45}
  - drive: {distance: 20.0, speed: 0.5}
duration_limit: 300
expect:
  run:
    - {metric: max_position_error_after_first_metre, "<=": 0.10, unit: m, source: "goal: the bag is a tracking log"}
