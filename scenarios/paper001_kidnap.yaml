# Paper 001 fig. 13 / 14: a tracked robot kidnapped 15.45 m down the corridor (three door
# spacings), AMCL against Text-MCL on the same run. `twin run ... --report kidnap.png`
# draws the error against distance for both (fig. 14a and 14b in one plot).
name: paper001_kidnap
description: >
  The Kobuki starts at a known pose near the corridor's west end and drives by paper
  001's moving strategy (Algorithm 1), reading every door's plate. After 4.65 m (x = 5.65)
  it is lifted to x = 21.10 m, 15.45 m further on and 2.50 m before door 505, as B is
  2.50 m before door D in paper 001's fig. 13, and carries on to door 505 and 2 m past
  it. The scans at the two places look the same. AMCL (the Kobuki's tuned nav2 file,
  recovery switched on as nav2's docs suggest) stays three doors behind; Text-MCL reads
  505 and re-seeds there.
world: {preset: paper001_corridor, overrides: {floors: [5, 6]}, floor: 5}
robot: {name: kobuki, lidar: {range_max: 8.0}}   # paper 001: 8 m
compare:
  - label: AMCL
    stack:
      method: amcl
      params:
        params_file: params/nav2_amcl_kobuki.yaml
        recovery_alpha_slow: 0.001
        recovery_alpha_fast: 0.1
        likelihood_field_subdivision: 5   # harness extras, as in amcl_corridor_tracking.yaml
        scan_deskew: true
    expect:
      run:
        - {metric: recovered_after_kidnap_distance, ">": 10.0, unit: m,
           source: "paper 001 fig. 14b: AMCL does not recover from the kidnap"}
        - {metric: final_position_error, ">=": 10.0, unit: m,
           source: "paper 001 fig. 14b: the error stays near the 15.45 m jump"}
      sweep:
        - {metric: recovery_rate, "==": 0, source: "paper 001 fig. 14b: AMCL does not recover from the kidnap"}
        - {metric: crashed_runs, "==": 0, source: "goal"}
  - label: Text-MCL
    stack:
      method: text_mcl
      params:
        landmarks: maps/paper001_text_landmarks.yaml
        particles: 100                    # paper 001
        plate_confirmation: none          # paper 001 as written: re-seed at every plate (fig. 14a)
        amcl:
          params_file: params/nav2_amcl_kobuki.yaml
          likelihood_field_subdivision: 5
          scan_deskew: true
    expect:
      run:
        - {metric: recovered_after_kidnap_distance, "<=": 3.5, unit: m,
           source: "goal: within 0.05 m / 0.5 deg by 1 m past the next doorplate, 2.50 m after the kidnap (paper 001 fig. 14a: 2.50 m)"}
        - {metric: final_position_error, "<=": 0.05, unit: m, source: "paper 001 sec. 4.2: 0.05 m"}
        - {metric: final_heading_error, "<=": 0.5, unit: deg, source: "paper 001 sec. 4.2: 0.5 deg"}
      sweep:
        - {metric: recovery_rate, "==": 1, source: "goal: Text-MCL recovers at the next doorplate in every run (paper 001 fig. 14a)"}
        - {metric: mean_recovery_distance, "<=": 3.5, unit: m,
           source: "goal: within 0.05 m / 0.5 deg by 1 m past the next doorplate, 2.50 m after the kidnap (paper 001 fig. 14a: 2.50 m)"}
        - {metric: crashed_runs, "==": 0, source: "goal"}
start:
  pose: {x: 1.0, y: 0.925, yaw_deg: 0}
  initial_pose_known: true
  initial_covariance: [0.05, 0.05, 2.0]
script:
  - strategy: {name: paper001_moving, params: {doors: 2, max_distance: 20.0}}
  - drive: {distance: 2.0, speed: 0.3}
events:
  - kidnap: {after_distance: 4.65, x: 21.10, y: 0.925, yaw_deg: 0}
seeds: 5   # twin sweep and pytest -m slow ([all seeds]) run seeds 0-4 for both stacks; the default suite seed 0 (loc_twin_seeds); twin run one seed (--seed)
duration_limit: 150
