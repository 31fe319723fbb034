# Paper 000's accuracy reference: full grid Markov localization (Fox) from a uniform belief,
# KARA turning on the spot, in a room small enough that every update evaluates every state
# against every one of the SICK's 361 beams in well under a second; SFML on the same runs,
# and paper 000's speed claim (SFML far cheaper than the full update) asserted on them.
name: paper000_markov_small
description: >
  Global localization with the full grid Markov method (paper 000's baseline, 10 cm cells,
  4 degree headings, all 361 beams per update, the hit/short/max/rand beam model) in a
  6 m x 4 m room with a wall stub, a cabinet, a pillar and a desk, none of it symmetric.
  KARA starts with no pose (uniform belief over the free states) and turns a full circle
  on the spot; the belief must end as a single mode within one grid cell and one heading
  step of the truth. SFML (20 of 90 headings, 5 features each) runs the same turn to the
  same goals, and its cycle (prediction, update, estimate) must cost under 1/20 of
  Markov's in reference work timed in the same runs.
world:
  spec:
    name: markov_small_room
    outline: [6.0, 4.0]
    wall_thickness: 0.20
    walls:
      - {start: [4.4, 0.0], end: [4.4, 1.3]}      # a stub off the south wall
    furniture:
      - {centre: [1.0, 3.65], size: [1.6, 0.6], height: 1.8}   # cabinet, north wall
      - {centre: [5.6, 2.7], size: [0.6, 0.6], height: 2.6}    # pillar, east wall
      - {centre: [1.6, 0.4], size: [1.0, 0.6], height: 0.9}    # desk, south wall
robot:
  name: kara
start:
  pose: {x: 2.9, y: 2.1, yaw_deg: 25}
  initial_pose_known: false
script:
  - rotate: {angle_deg: 360, rate_deg_s: 30}
  - wait: {duration: 0.5}
duration_limit: 60
compare:
  - label: Markov
    stack:
      method: markov
      params:
        cell_size: 0.10          # paper 000's corridor grid
        heading_step_deg: 4.0
    expect:
      run:
        - {metric: converged, "==": 1, source: "goal: one mode after turning on the spot"}
        - {metric: final_position_error, "<=": 0.10, unit: m, source: "goal: within one grid cell (cell_size 0.10 m)"}
        - {metric: final_heading_error, "<=": 4.0, unit: deg, source: "goal: within one heading step (4 deg)"}
  - label: SFML
    stack:
      method: sfml
      params: {cell_size: 0.10, heading_step_deg: 4.0, heading_window_deg: 10.0}
    expect:
      run:
        - {metric: converged, "==": 1, source: "goal: one mode after turning on the spot"}
        - {metric: final_position_error, "<=": 0.10, unit: m, source: "goal: within one grid cell (cell_size 0.10 m)"}
        - {metric: final_heading_error, "<=": 4.0, unit: deg, source: "goal: within one heading step (4 deg)"}
compare_expect:
  # Paper 000 sec. 4.2: SFML's measurement update costs 1/325 of the full Markov update
  # (held in benchmarks/test_sfml_benchmark.py, measured interleaved). update_time_ratio
  # times the whole cycle of a scan (prediction over all 90 headings, the update, the
  # estimate): SFML's measurement update is about a quarter of its cycle in this room
  # (profiled: 0.28 s of 1.0 s over 83 updates), Markov's cycle is its update, so the cycle
  # is asserted at 1/20. Measured, seeds 0-2, load average 5-7.7: SFML 1.11 / 1.09 / 1.07,
  # Markov 40.9 / 40.7 / 42.6 reference works, 1/38 (wall time). In CPU time, as the pump
  # times updates now: 0.029-0.036 (1/30 median) in 24 runs, 12 of them beside a process
  # burning a core, load 4.4-7.4 (docs/timing.md, timing gate flake counts).
  - {metric: update_time_ratio, of: SFML, "<": Markov, times: 0.05,
     source: "paper 000 sec. 4.2 (update 1/325 of Markov's), for the whole cycle: goal 1/20"}
