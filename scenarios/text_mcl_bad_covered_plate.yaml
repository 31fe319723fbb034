# Bad input: a covered doorplate (nothing to read) on the first door the robot comes to.
name: text_mcl_bad_covered_plate
description: >
  Global localization with Text-MCL starting between doors 501 and 502, driving toward the
  corridor's long part. Door 502 has no plate (covered): the strategy stops, captures three
  times, reads nothing, and Text-MCL stays unlocalized (no guess) until door 503, where it
  re-seeds.
world:
  preset: paper001_corridor
  floor: 5
  overrides:
    floors: [5, 6]
    corridor:
      doors:
      - {position: 3.00}
      - {position: 8.15, has_plate: false}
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
  pose: {x: 6.0, y: 0.925, yaw_deg: 0}
  initial_pose_known: false
script:
  - strategy: {name: paper001_moving, params: {doors: 2, max_distance: 20.0}}
  - drive: {distance: 1.0, speed: 0.3}
duration_limit: 150
expect:
  run:
    - {metric: convergence_distance, ">=": 7.0, unit: m,
       source: "goal: no estimate before door 503, 7.3 m from the start (door 502, covered, gives none)"}
    - {metric: final_position_error, "<=": 0.10, unit: m, source: "goal: localized at door 503, not elsewhere; two cells of the 0.05 m map"}
    - {metric: wrong_floor, "==": 0, source: "goal: no jump to a wrong floor"}
