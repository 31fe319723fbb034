# The twin's speed on paper 001's corridor, as a ratio a noisy shared machine cannot break:
# the Kobuki drives 20 m on dead reckoning (the cheapest stack, so the run is the twin's) and
# the twin's stepping is timed against reference work interleaved with it (docs/timing.md).
#
# Tagged long (kept out of the default suite) because it still fails now and then: on the
# nominal machine the twin runs about 54-58 x real time here (median of a gate run, since the
# Kobuki's wheel armature let the solver stop early, docs/physics.md; 48-52 before it), and 2
# of 80 gate runs were below the issue's 50 x goal (44.6 and 48.0, with a core burning; 19 of
# 40 before it; docs/timing.md, "Measured"). Remove the tag when the twin meets the goal reliably;
# never lower the goal to pass.
name: corridor_twin_speed
description: >
  Dead reckoning 20 m down paper 001's corridor (8 m lidar, 10 Hz scans, 100 Hz physics):
  the twin's real-time factor on the nominal machine, from its stepping over interleaved
  reference work, must be at least 50.
tags: [long]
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
