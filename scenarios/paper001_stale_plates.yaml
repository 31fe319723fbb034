# Issue 12: the map is not the world. Plates 504 and 506 were swapped after the corridor
# was mapped; the stack keeps the map and text landmarks as mapped, the twin has the swap.
name: paper001_stale_plates
description: >
  The Kobuki starts tracking at a known pose at x = 6 m (between doors 501 and 502; the
  west end is within the laser's 8 m, so the strategy goes east) and drives by paper
  001's moving strategy past four doors, 502 to 505, reading each plate (the default
  suite's short version; paper001_stale_plates_full.yaml drives on to 507 over 5 seeds).
  After mapping, the plates of 504 and 506 were swapped: the door at x = 18.45 m now
  shows 506 and the one at x = 28.75 m shows 504. A Text-MCL that trusts every plate
  re-seeds 10.3 m away while it was tracking at centimetres; one that asks a
  contradicting plate to be confirmed by the next plate keeps its track.
world: {preset: paper001_corridor, floor: 5}
changes:
  - swap_plates: [504, 506]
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
        - {metric: wrong_jumps, ">=": 1, source: "stack/text/plate_confirmation.py: re-seeding at every plate (paper 001 Algorithm 2) follows a plate that moved after mapping; this row shows the hazard the other guards against"}
        - {metric: final_position_error, "<=": 0.05, unit: m, source: "paper 001 sec. 4.2: 0.05 m (the next, unmoved plate brings it back: the end point hides the jumps)"}
  - label: Text-MCL second plate
    stack:
      method: text_mcl
      params: {<<: *text_mcl, plate_confirmation: second_plate}
    expect:
      run:
        - {metric: wrong_jumps, "==": 0, source: "goal: a plate that moved after mapping never moves a confident track"}
        - {metric: max_position_error_after_first_metre, "<=": 0.10, unit: m, source: "goal: the track holds through the moved plate (twice paper 001 sec. 4.2's 0.05 m)"}
        - {metric: final_position_error, "<=": 0.05, unit: m, source: "paper 001 sec. 4.2: 0.05 m"}
start:
  pose: {x: 6.0, y: 0.925, yaw_deg: 0}
  initial_pose_known: true
  initial_covariance: [0.05, 0.05, 2.0]
script:
  - strategy: {name: paper001_moving, params: {doors: 4, max_distance: 22.0}}
  - drive: {distance: 1.0, speed: 0.3}
duration_limit: 200
