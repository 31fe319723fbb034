# The twin's speed on paper 001's corridor, as a ratio a noisy shared machine cannot break:
# the Kobuki drives 20 m on dead reckoning (the cheapest stack, so the run is the twin's) and
# the twin's stepping is timed against reference work spread over the run (docs/timing.md).
#
# In the default suite since the lidar's wall rays were compiled (twin/wall_rays.py) and the
# reference runs spread over the whole run: on the nominal machine the twin runs about 70 x
# real time here (gate medians 68-70), and 0 of 200 gate runs were below the issue's 50 x goal,
# the lowest 61 with a core burning (docs/timing.md, "Measured"). Never lower the goal to pass.
name: corridor_twin_speed
description: >
  Dead reckoning 20 m down paper 001's corridor (8 m lidar, 10 Hz scans, 100 Hz physics):
  the twin's real-time factor on the nominal machine, from its stepping over interleaved
  reference work, must be at least 50.
world:
  preset: paper001_corridor
  overrides: {floors: [5]}
  floor: 5
robot:
  name: kobuki
  lidar: {range_max: 8.0}           # paper 001 measured 8 m
stack:
  method: dead_reckoning
start:
  pose: {x: 1.0, y: 0.925, yaw_deg: 0}
  initial_pose_known: true
  initial_covariance: [0.02, 0.02, 1.0]
script:
  - drive: {distance: 20.0, speed: 0.5}
duration_limit: 120
expect:
  run:
    - {metric: twin_real_time_factor_normalised, ">=": 50,
       source: "issue 14 goal: the twin at least 50 x real time on the corridor"}
