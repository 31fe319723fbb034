# Bad input: a doorplate that reads as a room the text map does not have.
name: text_mcl_bad_plate_not_in_map
description: >
  Text-MCL tracking from a known pose past three doors; the first door's plate says 555
  (the map, made from the unaltered corridor, has 501 there). The reading is a valid room
  number but not a mapped one: Text-MCL must ignore it (no re-seeding somewhere else, no
  other floor), AMCL carries on, and the next plates (502, 503) re-seed as usual.
world:
  preset: paper001_corridor
  floor: 5
  overrides:
    floors: [5, 6]
    corridor:
      doors:
      - {position: 3.00, room: '55'}
      - {position: 8.15}
      - {position: 13.30}
      - {position: 18.45}
      - {position: 23.60}
      - {position: 28.75}
      - {position: 33.90}
      - {position: 39.05}
      - {position: 44.20}
      - {position: 49.35}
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
  - strategy: {name: paper001_moving, params: {doors: 3, max_distance: 20.0}}
  - drive: {distance: 1.0, speed: 0.3}
duration_limit: 150
expect:
  run:
    - {metric: max_position_error_after_first_metre, "<=": 0.10, unit: m,
       source: "goal: no jump; two cells of the 0.05 m map at worst"}
    - {metric: final_position_error, "<=": 0.10, unit: m, source: "goal: still tracking at the end, two cells of the 0.05 m map"}
    - {metric: wrong_floor, "==": 0, source: "goal: no jump to a wrong floor"}
