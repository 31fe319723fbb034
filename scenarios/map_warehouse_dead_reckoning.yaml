# Dead reckoning down a warehouse aisle given as an occupancy map (scenarios/maps/warehouse,
# a PNG map written by tools/make_test_maps.py), with pallets in the next aisle that the map
# does not show (clutter with in_map: false, docs/worlds.md).
name: map_warehouse_dead_reckoning
description: >
  The Kobuki drives 20 m down the 2.4 m aisle between the first two shelving rows on wheel
  odometry alone, the driver's wheel radius 1 % too large, so the estimate overshoots by
  about 1 % of the distance driven.
world:
  map: maps/warehouse/map.yaml
  overrides:
    wall_height: 3.0
    clutter:
      - {kind: box, centre: [8.0, 7.2], size: [1.2, 0.8], height: 1.2, in_map: false}   # a pallet of cartons
      - {kind: box, centre: [16.0, 6.9], size: [1.2, 0.8], height: 1.2, yaw_deg: 15, in_map: false}
robot:
  name: kobuki
  lidar: {range_max: 8.0}
  calibration: {wheel_radius_error: 0.01}
stack:
  method: dead_reckoning
start:
  pose: {x: 3.0, y: 3.8, yaw_deg: 0}   # the aisle's centre line, in the cross aisle at its west end
  initial_pose_known: true
  initial_covariance: [0.02, 0.02, 1.0]
script:
  - drive: {distance: 20.0, speed: 0.5}
  - wait: {duration: 0.5}
duration_limit: 120
expect:
  run:
    - {metric: final_position_error, "<=": 0.25, unit: m,
       source: "goal: 1 % wheel-radius calibration error over 20 m is 0.20 m"}
    - {metric: collisions, "==": 0, source: "goal: the aisle is clear"}
