name: corridor_text_mcl_global
description: Global localization from 2 start locations, 2 seeds each (paper 001 Table 3's shape, cut down).
world: {preset: paper001_corridor, overrides: {floors: [5]}, floor: 5}
robot: {name: kobuki, lidar: {range_max: 8.0}}
stack:
  method: text_mcl
  params:
    landmarks: ../maps/paper001_text_landmarks.yaml   # relative to this file
    particles: 100
    amcl:                                             # AMCL between plates, as in the AMCL examples
      params_file: ../params/nav2_amcl_kobuki.yaml
      likelihood_field_subdivision: 5
      scan_deskew: true
start:
  initial_pose_known: false
  named:         # both ends of the corridor, facing its length
    - {name: L01, x: 2.0, y: 0.925, yaw_deg: 0}
    - {name: L20, x: 49.5, y: 0.925, yaw_deg: 180}
script:           # paper 001's Algorithm 1: stop at two doors, read their plates, then 2 m on
  - strategy: {name: paper001_moving, params: {doors: 2, max_distance: 30.0}}
  - drive: {distance: 2.0, speed: 0.3}
seeds: 2
duration_limit: 150
expect:
  sweep:
    - {metric: success_rate, ">=": 0.962, source: "paper 001 Table 3 (Text-MCL, 100 particles)"}
    - {metric: mean_convergence_distance, "<=": 2.72, unit: m, source: "paper 001 Table 3"}
    - {metric: crashed_runs, "==": 0, source: "goal"}
