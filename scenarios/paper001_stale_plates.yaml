# Issue 12: the map is not the world. Plates 504 and 506 were swapped after the corridor
# was mapped; the stack keeps the map and text landmarks as mapped, the twin has the swap.
name: paper001_stale_plates
description: >
  The Kobuki starts tracking at a known pose at x = 15 m (between doors 503 and 504 as
  mapped) and drives by paper 001's moving strategy past four doors, reading each plate.
  After mapping, the plates of 504 and 506 were swapped: the door at x = 18.45 m now
  shows 506 and the one at x = 28.75 m shows 504. A Text-MCL that trusts every plate
  re-seeds 10.3 m away while it was tracking at centimetres, twice; one that asks a
  contradicting plate to be confirmed by the next plate keeps its track.
world: {preset: paper001_corridor, floor: 5}
changes:
  - swap_plates: [504, 506]
robot: {name: kobuki, lidar: {range_max: 8.0}}   # paper 001: 8 m
stack:
  method: text_mcl
  params:
    landmarks: maps/paper001_text_landmarks.yaml
    particles: 100                    # paper 001
    amcl:
      params_file: params/nav2_amcl_kobuki.yaml
      likelihood_field_subdivision: 5
      scan_deskew: true
expect:
  run:
    - {metric: wrong_jumps, "==": 0, source: "goal: a plate that moved after mapping never moves a confident track"}
start:
  pose: {x: 15.0, y: 0.925, yaw_deg: 0}
  initial_pose_known: true
  initial_covariance: [0.05, 0.05, 2.0]
script:
  - strategy: {name: paper001_moving, params: {doors: 4, max_distance: 22.0}}
  - drive: {distance: 1.0, speed: 0.3}
duration_limit: 200
