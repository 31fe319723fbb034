name: corridor_amcl_tracking
description: AMCL tracking down paper 001's corridor from a known start pose, 1 % wheel-radius error.
world: {preset: paper001_corridor, overrides: {floors: [5]}, floor: 5}
robot: {name: kobuki, lidar: {range_max: 8.0}, calibration: {wheel_radius_error: 0.01}}
stack:
  method: amcl
  params:
    params_file: ../params/nav2_amcl_kobuki.yaml   # relative to this file
    likelihood_field_subdivision: 5                # harness extras, not nav2 parameters
    scan_deskew: true
start:
  pose: {x: 1.0, y: 0.925, yaw_deg: 0}
  initial_pose_known: true
  initial_covariance: [0.05, 0.05, 2.0]
script:
  - drive: {distance: 20.0, speed: 0.5}
  - rotate: {angle_deg: 180, rate_deg_s: 45}
  - drive: {distance: 10.0, speed: 0.5}
duration_limit: 200
expect:
  run:
    - {metric: final_position_error, "<=": 0.05, unit: m, source: "paper 001 success criterion"}
    - {metric: max_error_after_convergence, "<=": 0.10, unit: m, source: "goal"}
