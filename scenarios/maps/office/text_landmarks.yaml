frame_id: map
map_floor: 3
note: 'pose: centre of the plate projected to the floor, yaw_deg: the direction its
  face points'
landmarks:
- text: '301'
  floor: 3
  kind: door
  pose:
    x: 2.9978
    y: 4.8504
    yaw_deg: 90.068
- text: '302'
  floor: 3
  kind: door
  pose:
    x: 8.1432
    y: 4.8499
    yaw_deg: 90.096
- text: '303'
  floor: 3
  kind: door
  pose:
    x: 13.2916
    y: 4.8501
    yaw_deg: 90.036
- text: '304'
  floor: 3
  kind: door
  pose:
    x: 18.4439
    y: 4.8501
    yaw_deg: 90.106
