name: corridor_text_mcl_kidnap
description: Kidnapped from floor 5 to floor 6 after 5 m; recovery at the next doorplate.
world: {preset: paper001_corridor, overrides: {floors: [5, 6]}, floor: 5}
robot: {name: kobuki, lidar: {range_max: 8.0}}
stack:
  method: text_mcl
  params:
    landmarks: ../maps/paper001_text_landmarks.yaml   # relative to this file
    particles: 100
    plate_confirmation: none                          # re-seed at 605 (default second_plate: one door later)
    amcl:                                             # AMCL between plates, as in the AMCL examples
      params_file: ../params/nav2_amcl_kobuki.yaml
      likelihood_field_subdivision: 5
      scan_deskew: true
start:
  pose: {x: 1.0, y: 0.925, yaw_deg: 0}
  initial_pose_known: true
script:           # paper 001's Algorithm 1: door 501, then (after the kidnap) door 605, then 2 m on
  - strategy: {name: paper001_moving, params: {doors: 2, max_distance: 20.0}}
  - drive: {distance: 2.0, speed: 0.3}
events:
  - kidnap: {after_distance: 5.0, x: 21.45, y: 0.925, yaw_deg: 0, floor: 6}
duration_limit: 150
expect:
  run:
    - {metric: recovered_after_kidnap_distance, "<=": 2.5, unit: m, source: "paper 001 fig. 14: recovers after 2.50 m"}
    - {metric: final_position_error, "<=": 0.05, unit: m, source: "paper 001 success criterion"}
