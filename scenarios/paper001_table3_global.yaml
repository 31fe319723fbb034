# Paper 001 Table 3: AMCL 500, AMCL 5000 and Text-MCL 100, 20 start locations x 10 seeds each (600 runs).
# Long: twin sweep scenarios/paper001_table3_global.yaml --jobs 2, or pytest -m slow.
name: paper001_table3_global
description: >
  Paper 001's Tables 2 and 3 in one sweep: global localization in the corridor of ten
  identical doors at 5.15 m spacing (floors 5 and 6 built the same; the robot starts on
  5), three stacks over the same start locations and seeds. AMCL as paper 001 ran it (ROS 1
  amcl's defaults, scenarios/params/ros1_amcl_defaults.yaml) with 500 and with 5000
  particles, particles uniform over the free space, driving 20 m along the corridor at
  0.5 m/s (pure translation, as the paper's AMCL rows). Text-MCL with 100 particles, no
  particles until a plate is read, driving by paper 001's moving strategy (Algorithm 1)
  past two doors, reading each plate three times, then 2 m on. Iterations are filter
  updates at AMCL's motion gate from start-up for all three rows (paper 001 counts from
  start-up); success is converged and within 0.05 m / 0.5 deg at the end, on the right floor.
tags: [long]
world: {preset: paper001_corridor, overrides: {floors: [5, 6]}, floor: 5}
robot:
  name: kobuki
  lidar: {range_max: 8.0}   # paper 001: 8 m
  # the twin renders only the window Text-MCL's doorplate reader searches (its reader_rows and
  # reader_columns below): the moving strategy stops facing the door at the corridor's middle, so
  # the plate lands mid-image, its text in rows 91-331 and columns 539-744 of 1280 x 960 in all
  # 1200 captures of seeds 0-9, every start (docs/sweeps.md). The window (rows 67-356, columns
  # 512-768: the text and ~25 px around it) is the full frame's render but for a pixel or two on a
  # triangle's edge (48 of 1200 captures); the rest of the image is flat. What the reader reads
  # from the window is what the default reader (the upper half, full width) reads from the full
  # render: 1200 of 1200 captures.
  camera_band: [0.07, 0.37]
  camera_columns: [0.4, 0.6]
compare:
  - label: AMCL 500
    stack:
      method: amcl
      params: &amcl_ros1
        params_file: params/ros1_amcl_defaults.yaml
        max_particles: 500
        likelihood_field_subdivision: 5   # harness extras, as in amcl_corridor_tracking.yaml
        scan_deskew: true
    expect: &amcl_expect
      run:
        - {metric: distance_travelled, ">=": 19.5, unit: m, source: "goal: the 20 m drive completes within duration_limit"}
      sweep:
        - {metric: success_rate, "<=": 0.5, source: "paper 001 Table 3: AMCL fails in the symmetric corridor (19.6 % / 22.9 %)"}
        - {metric: wrong_door_rate, ">": 0, source: "paper 001 sec. 4.3, fig. 10: AMCL converges at a wrong door that looks like the true one"}
        - {metric: crashed_runs, "==": 0, source: "goal"}
  - label: AMCL 5000
    stack:
      method: amcl
      params: {<<: *amcl_ros1, max_particles: 5000}
    expect: *amcl_expect
  - label: Text-MCL 100
    stack:
      method: text_mcl
      params:
        landmarks: maps/paper001_text_landmarks.yaml
        particles: 100                    # paper 001
        reader_rows: [0.07, 0.37]         # the plate lands mid-image (robot.camera_band above)
        reader_columns: [0.4, 0.6]        # (robot.camera_columns above)
        amcl:                             # AMCL between plates: the Kobuki's tuned nav2 file
          params_file: params/nav2_amcl_kobuki.yaml
          likelihood_field_subdivision: 5
          scan_deskew: true
    script:
      - strategy: {name: paper001_moving, params: {doors: 2, max_distance: 30.0}}
      - drive: {distance: 2.0, speed: 0.3}
    expect:
      sweep:
        - {metric: success_rate, ">=": 0.962, source: "paper 001 Table 3: Text-MCL 96.2 %"}
        - {metric: mean_convergence_distance, "<=": 2.72, unit: m, source: "paper 001 Table 3: 2.72 m moved on average"}
        - {metric: crashed_runs, "==": 0, source: "goal"}
start:
  initial_pose_known: false
  named:          # facing the longer part of the corridor, so a 20 m drive fits
    - {name: L01, x: 2.0, y: 0.925, yaw_deg: 0}
    - {name: L02, x: 4.5, y: 0.925, yaw_deg: 0}
    - {name: L03, x: 7.0, y: 0.925, yaw_deg: 0}
    - {name: L04, x: 9.5, y: 0.925, yaw_deg: 0}
    - {name: L05, x: 12.0, y: 0.925, yaw_deg: 0}
    - {name: L06, x: 14.5, y: 0.925, yaw_deg: 0}
    - {name: L07, x: 17.0, y: 0.925, yaw_deg: 0}
    - {name: L08, x: 19.5, y: 0.925, yaw_deg: 0}
    - {name: L09, x: 22.0, y: 0.925, yaw_deg: 0}
    - {name: L10, x: 24.5, y: 0.925, yaw_deg: 0}
    - {name: L11, x: 27.0, y: 0.925, yaw_deg: 180}
    - {name: L12, x: 29.5, y: 0.925, yaw_deg: 180}
    - {name: L13, x: 32.0, y: 0.925, yaw_deg: 180}
    - {name: L14, x: 34.5, y: 0.925, yaw_deg: 180}
    - {name: L15, x: 37.0, y: 0.925, yaw_deg: 180}
    - {name: L16, x: 39.5, y: 0.925, yaw_deg: 180}
    - {name: L17, x: 42.0, y: 0.925, yaw_deg: 180}
    - {name: L18, x: 44.5, y: 0.925, yaw_deg: 180}
    - {name: L19, x: 47.0, y: 0.925, yaw_deg: 180}
    - {name: L20, x: 49.5, y: 0.925, yaw_deg: 180}
script:
  - drive: {distance: 20.0, speed: 0.5}
compare_expect:   # the speed side of Table 3, as ratios against reference work timed in the same runs
  # Text-MCL 100 against AMCL 500 is not asserted: measured equal on the smoke version's runs
  # (paper001_table3_global_smoke.yaml, where the reason is).
  - {metric: update_time_ratio, of: Text-MCL 100, "<": AMCL 5000,
     source: "paper 001 Table 3: Text-MCL localizes with 100 particles where AMCL runs 5000; its update costs less"}
seeds: 10
duration_limit: 150
