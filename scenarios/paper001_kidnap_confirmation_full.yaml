# Long: paper001_kidnap.yaml with both plate_confirmation settings over seeds 0-4, and one more
# door after the kidnap so a second plate can confirm it (twin sweep FILE --jobs 2, or pytest -m slow).
# Paper 001 fig. 13 / 14: the kidnap.
name: paper001_kidnap_confirmation_full
tags: [long]
description: >
  paper001_kidnap's run (tracking from x = 1, lifted after 4.65 m to x = 21.10 m
  on the same floor, 2.50 m before door 505), with one more door after the kidnap: the
  moving strategy reads 505 and 506 and drives 2 m on. Two Text-MCL rows: one re-seeds at
  every plate (paper 001), so 505 recovers it; one holds a plate that contradicts its
  confident track until the next plate agrees, so 506 does, one door spacing later.
world: {preset: paper001_corridor, overrides: {floors: [5, 6]}, floor: 5}
robot: {name: kobuki, lidar: {range_max: 8.0}}   # paper 001: 8 m
compare:
  - label: Text-MCL trusts every plate
    stack:
      method: text_mcl
      params: &text_mcl
        landmarks: maps/paper001_text_landmarks.yaml
        particles: 100                    # paper 001
        plate_confirmation: none          # paper 001 as written: re-seed at every plate
        amcl:
          params_file: params/nav2_amcl_kobuki.yaml
          likelihood_field_subdivision: 5
          scan_deskew: true
    expect:
      run:
        - {metric: recovered_after_kidnap_distance, "<=": 8.65, unit: m,
           source: "goal: within 0.05 m / 0.5 deg by 1 m past the second doorplate after the kidnap at the latest (the metric asks the estimate to stay within to the end; a 0.051 m sample before the second plate counts as not yet recovered)"}
        - {metric: success, "==": 1, source: "paper 001 sec. 4.2: within 0.05 m / 0.5 deg at the end, on the right floor"}
      sweep:
        - {metric: recovery_rate, "==": 1, source: "goal: Text-MCL recovers after the kidnap in every run (paper 001 fig. 14a)"}
        - {metric: mean_recovery_distance, "<=": 5.15, unit: m,
           source: "goal: on average recovered at the first plate after the kidnap, before the second one a door spacing (5.15 m) on (paper 001 fig. 14a: 2.50 m)"}
        - {metric: crashed_runs, "==": 0, source: "goal"}
  - label: Text-MCL second plate
    stack:
      method: text_mcl
      params: {<<: *text_mcl, plate_confirmation: second_plate}
    expect:
      run:
        - {metric: recovered_after_kidnap_distance, "<=": 8.65, unit: m,
           source: "goal: within 0.05 m / 0.5 deg by 1 m past the second doorplate after the kidnap (2.50 m + one 5.15 m door spacing, paper 001 fig. 13/14a)"}
        - {metric: success, "==": 1, source: "paper 001 sec. 4.2: within 0.05 m / 0.5 deg at the end, on the right floor"}
      sweep:
        - {metric: recovery_rate, "==": 1, source: "goal: the second plate confirms the kidnap in every run"}
        - {metric: crashed_runs, "==": 0, source: "goal"}
start:
  pose: {x: 1.0, y: 0.925, yaw_deg: 0}
  initial_pose_known: true
  initial_covariance: [0.05, 0.05, 2.0]
script:
  - strategy: {name: paper001_moving, params: {doors: 3, max_distance: 20.0}}
  - drive: {distance: 2.0, speed: 0.3}
events:
  - kidnap: {after_distance: 4.65, x: 21.10, y: 0.925, yaw_deg: 0}
seeds: 5
duration_limit: 150
