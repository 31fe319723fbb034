# Text-MCL's global localization in a building given as an occupancy map with its
# doorplates (scenarios/maps/office/building.yaml) and the text landmark map that
# `twin map-text` made of it (scenarios/maps/office/text_landmarks.yaml). The world is
# building.yaml written inline (tests/test_map_worlds.py holds them equal).
name: map_office_text_mcl_global
description: >
  No initial pose. The Kobuki drives the office corridor by paper 001's moving strategy,
  stops at the first closed door, reads its plate (301 from the west start, 302 from the
  middle), and Text-MCL seeds its particles there; AMCL tracks from then on, 2 m further.
world:
  spec:
    name: office
    floors: [3]
    map:
      file: maps/office/map.yaml
      plates:
        - {text: "301", x: 3.00, y: 4.852, yaw_deg: 90}
        - {text: "302", x: 8.15, y: 4.852, yaw_deg: 90}
        - {text: "303", x: 13.30, y: 4.852, yaw_deg: 90}
        - {text: "304", x: 18.45, y: 4.852, yaw_deg: 90}
robot: {name: kobuki, lidar: {range_max: 8.0}}
stack:
  method: text_mcl
  params:
    landmarks: maps/office/text_landmarks.yaml
    particles: 100
    amcl:
      params_file: params/nav2_amcl_kobuki.yaml
      likelihood_field_subdivision: 5
      scan_deskew: true
start:
  initial_pose_known: false
  named:
    - {name: west, x: 1.0, y: 5.925, yaw_deg: 0}
    - {name: middle, x: 5.5, y: 5.925, yaw_deg: 0}
script:
  - strategy: {name: paper001_moving, params: {doors: 1, max_distance: 15.0}}
  - drive: {distance: 2.0, speed: 0.3}
duration_limit: 150
expect:
  run:
    - {metric: success, "==": 1, source: "paper 001 success criterion (0.05 m and 0.5 deg) at the end of the run"}
    - {metric: wrong_floor, "==": 0, source: "goal"}
