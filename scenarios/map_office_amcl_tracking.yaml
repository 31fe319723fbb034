# AMCL tracking in a building given as a robot team's occupancy map (scenarios/maps/office,
# written by tools/make_test_maps.py): the twin's walls are the map's occupied cells and the
# stack gets the same map.
name: map_office_amcl_tracking
description: >
  The Kobuki drives 16 m along the office map's 1.85 m corridor (open doorways to the north,
  closed recessed doors to the south) and 6 m back after a half turn, AMCL (the Kobuki's nav2
  file) told the start pose. A box and a bin stand in the corridor, in the map
  (clutter, docs/worlds.md).
world:
  map: maps/office/map.yaml
  overrides:
    clutter:
      - {kind: box, centre: [9.0, 5.35], yaw_deg: 10}
      - {kind: bin, centre: [15.5, 6.5], yaw_deg: 90}
robot: {name: kobuki, lidar: {range_max: 8.0}}   # paper 001: 8 m
stack:
  method: amcl
  params:
    params_file: params/nav2_amcl_kobuki.yaml
    likelihood_field_subdivision: 5   # harness extras, as amcl_corridor_tracking.yaml
    scan_deskew: true
start:
  pose: {x: 1.0, y: 5.925, yaw_deg: 0}
  initial_pose_known: true
  initial_covariance: [0.05, 0.05, 2.0]
script:
  - drive: {distance: 16.0, speed: 0.5}
  - rotate: {angle_deg: 180, rate_deg_s: 45}
  - drive: {distance: 6.0, speed: 0.5}
duration_limit: 150
expect:
  run:
    - {metric: max_position_error_after_first_metre, "<=": 0.05, unit: m, source: "paper 001 success criterion (0.05 m)"}
    - {metric: max_heading_error_after_first_metre, "<=": 0.5, unit: deg, source: "paper 001 success criterion (0.5 deg)"}
    - {metric: converged, "==": 1, source: "goal: a tracked pose is one cluster"}
