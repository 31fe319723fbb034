# Paper 000 sec. 5.1, fig. 9: the basic angle histogram in the 15 m x 15 m area
# (75 x 75 cells of 20 cm, 1 degree headings), the robot moving, no initial pose.
name: paper000_lab_basic
description: >
  KARA drives east through the lab between the desk block and the bench, then north
  along the lab/office wall; the basic angle histogram (4
  reference peaks per state, every state compared) starts from a uniform belief. The
  paper reports the position within one grid cell and the heading within 2 degrees.
  (Where a single wall is the only thing in range, e.g. driving west north of the
  bench, the basic lengths do not pin the position across the wall: SFML's minimum
  range is the paper's answer to that.)
world: {preset: paper000_lab}
robot: {name: kara}
stack:
  method: angle_histogram
  params:
    cell_size: 0.2
    heading_step_deg: 1.0
    sigma_length: 0.1
    min_travel_angle: 0.1    # rad: update after 0.2 m (one cell) or about 6 degrees
start:
  pose: {x: 1.5, y: 6.0, yaw_deg: 0}
  initial_pose_known: false
script:
  - goto: {x: 8.5, y: 6.0, speed: 0.3}
  - goto: {x: 8.5, y: 9.6, speed: 0.3}
duration_limit: 90
expect:
  run:
    - {metric: converged, "==": 1, source: "goal: one mode once the robot has moved"}
    - {metric: max_error_after_convergence, "<=": 0.2, unit: m, source: "paper 000 sec. 5.2: position within one grid cell (20 cm)"}
    - {metric: max_heading_error_after_convergence, "<=": 2.0, unit: deg, source: "paper 000 sec. 5.2: heading within 2 degrees"}
