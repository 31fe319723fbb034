name: corridor_amcl_sensor_faults
description: AMCL tracking while the sensors misbehave.
world: {preset: paper001_corridor, overrides: {floors: [5]}, floor: 5}
robot: {name: kobuki, lidar: {range_max: 8.0, dropout_prob: 0.01}, camera: true}   # camera_off needs it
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
  - drive: {distance: 15.0, speed: 0.5}
  - wait: {duration: 2.0}
events:
  - lidar_dropout: {at_time: 4.0, duration: 1.0}
  - lidar_noise_burst: {at_time: 8.0, duration: 2.0, scale: 10}
  - odometry_slip: {after_distance: 3.0, duration: 1.0, factor: 1.2}
  - camera_off: {at_time: 12.0}
duration_limit: 120
expect:
  run:
    - {metric: max_error_after_convergence, "<=": 0.15, unit: m, source: "goal"}
    - {metric: final_position_error, "<=": 0.05, unit: m, source: "paper 001 success criterion"}
