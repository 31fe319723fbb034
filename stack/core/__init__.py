"""The stack core: what every localizer shares, one small module per job.

| module | one job |
|---|---|
| `se2` | SE(2) poses: compose, inverse, relative, points; the angle wraps |
| `odometry_buffer` | "the odometry at this stamp", by a named rule (tf2's interpolation and the methods' departures) |
| `update_policy` | when a filter update runs: nav2's motion gate, the grid methods' travel gate, every-N |
| `mount` | a sensor's mount on the base: the method's parameters win over /tf_static |
| `params` | one way to declare parameters (`Param`: default, kind, unit, doc, check), one resolver |
| `yaml_input` | reading a user's YAML within bounds: size, values with aliases expanded, nesting (no "billion laughs") |
| `modes` | how many pose hypotheses a grid belief holds (the grid methods; scipy connected components) |
"""
