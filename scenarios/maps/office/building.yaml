# The office map (tools/make_test_maps.py) as a world spec with its doorplates: floor 3,
# rooms 301 to 304 behind the closed doors recessed into the corridor's south wall. The
# plates sit on the door leaves (y = 4.85 m) 2 mm proud, facing north into the corridor.
name: office
floors: [3]
map:
  file: map.yaml
  plates:
    - {text: "301", x: 3.00, y: 4.852, yaw_deg: 90}
    - {text: "302", x: 8.15, y: 4.852, yaw_deg: 90}
    - {text: "303", x: 13.30, y: 4.852, yaw_deg: 90}
    - {text: "304", x: 18.45, y: 4.852, yaw_deg: 90}
