# Bad input: the camera fails for the rest of the run while Text-MCL is tracking.
name: text_mcl_bad_camera_off
description: >
  Text-MCL tracking from a known pose; the camera goes off after 1 m, before the first
  door. The strategy still stops at doors 501 and 502 and asks for captures, none arrive,
  and AMCL carries on tracking with the laser.
world: {preset: paper001_corridor, overrides: {floors: [5, 6]}, floor: 5}
robot: {name: kobuki, lidar: {range_max: 8.0}}
stack:
  method: text_mcl
  params:
    landmarks: maps/paper001_text_landmarks.yaml   # made from the unaltered corridor
    particles: 100
    amcl:
      params_file: params/nav2_amcl_kobuki.yaml
      likelihood_field_subdivision: 5
      scan_deskew: true
start:
  pose: {x: 1.0, y: 0.925, yaw_deg: 0}
  initial_pose_known: true
  initial_covariance: [0.05, 0.05, 2.0]
script:
  - strategy: {name: paper001_moving, params: {doors: 2, max_distance: 20.0}}
  - drive: {distance: 1.0, speed: 0.3}
events:
  - camera_off: {after_distance: 1.0}
duration_limit: 150
expect:
  run:
    - {metric: max_position_error_after_first_metre, "<=": 0.10, unit: m,
       source: "goal: no jump; two cells of the 0.05 m map at worst"}
    - {metric: final_position_error, "<=": 0.10, unit: m, source: "goal: still tracking at the end, two cells of the 0.05 m map"}
    - {metric: wrong_floor, "==": 0, source: "goal: no jump to a wrong floor"}
