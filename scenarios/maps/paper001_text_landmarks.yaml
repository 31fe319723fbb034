# Text landmark map of paper001_corridor, floors 5 and 6, from text-mapping runs (paper 001
# sec. 3.3): `twin map-text paper001_corridor --floors 5,6 --floor N` for N = 5 and 6 (seed N), merged.
frame_id: map
map_floor: null
note: 'pose: centre of the plate projected to the floor, yaw_deg: the direction its
  face points'
landmarks:
- text: '501'
  floor: 5
  kind: door
  pose:
    x: 2.9766
    y: 1.9999
    yaw_deg: -89.899
- text: '502'
  floor: 5
  kind: door
  pose:
    x: 8.1237
    y: 1.9995
    yaw_deg: -89.927
- text: '503'
  floor: 5
  kind: door
  pose:
    x: 13.263
    y: 2.0
    yaw_deg: -89.898
- text: '504'
  floor: 5
  kind: door
  pose:
    x: 18.4272
    y: 1.9998
    yaw_deg: -89.966
- text: '505'
  floor: 5
  kind: door
  pose:
    x: 23.5793
    y: 2.0001
    yaw_deg: -89.899
- text: '506'
  floor: 5
  kind: door
  pose:
    x: 28.7211
    y: 2.0001
    yaw_deg: -89.955
- text: '507'
  floor: 5
  kind: door
  pose:
    x: 33.8701
    y: 1.9999
    yaw_deg: -89.943
- text: '508'
  floor: 5
  kind: door
  pose:
    x: 39.017
    y: 1.9998
    yaw_deg: -89.931
- text: '509'
  floor: 5
  kind: door
  pose:
    x: 44.1786
    y: 2.0
    yaw_deg: -89.96
- text: '510'
  floor: 5
  kind: door
  pose:
    x: 49.3341
    y: 1.9998
    yaw_deg: -89.905
- text: 5F
  floor: 5
  kind: elevator
  pose:
    x: 51.5749
    y: 2.1499
    yaw_deg: -89.956
- text: '601'
  floor: 6
  kind: door
  pose:
    x: 2.9757
    y: 1.9998
    yaw_deg: -89.897
- text: '602'
  floor: 6
  kind: door
  pose:
    x: 8.1128
    y: 2.0
    yaw_deg: -89.912
- text: '603'
  floor: 6
  kind: door
  pose:
    x: 13.2646
    y: 1.9997
    yaw_deg: -89.917
- text: '604'
  floor: 6
  kind: door
  pose:
    x: 18.4268
    y: 2.0
    yaw_deg: -89.972
- text: '605'
  floor: 6
  kind: door
  pose:
    x: 23.5796
    y: 1.9998
    yaw_deg: -89.835
- text: '606'
  floor: 6
  kind: door
  pose:
    x: 28.7228
    y: 1.9996
    yaw_deg: -89.957
- text: '607'
  floor: 6
  kind: door
  pose:
    x: 33.8682
    y: 1.9999
    yaw_deg: -89.92
- text: '608'
  floor: 6
  kind: door
  pose:
    x: 39.0101
    y: 2.0002
    yaw_deg: -89.922
- text: '609'
  floor: 6
  kind: door
  pose:
    x: 44.1789
    y: 2.0
    yaw_deg: -89.925
- text: '610'
  floor: 6
  kind: door
  pose:
    x: 49.31
    y: 2.0
    yaw_deg: -89.922
- text: 6F
  floor: 6
  kind: elevator
  pose:
    x: 51.5653
    y: 2.1497
    yaw_deg: -89.894
