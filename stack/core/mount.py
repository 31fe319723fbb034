"""Where a sensor sits on the robot's base, by the stack's one rule: a mount given in the
method's parameters wins over /tf_static.

The harness (and `twin replay`) hand a localizer the robot's fixed transforms through
`on_static_transform(parent, child, x, y, yaw)` before `initialize`
(`stack/localizer.py`). A method keeps its sensor's mount in a `SensorMount`, built from
its parameters (`given`: the parameters named it), and forwards those calls to it: a
transform to a frame whose name starts with `frame_prefix` replaces the mount unless the
parameters gave one.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass
class SensorMount:
    pose: tuple[float, float, float] = (0.0, 0.0, 0.0)  # x [m], y [m], yaw [rad] in the base frame
    given: bool = False  # named in the method's parameters: /tf_static does not override it
    frame_prefix: str = "laser"

    def on_static_transform(self, parent: str, child: str, x: float, y: float, yaw: float) -> bool:
        """Take the transform as the mount unless the parameters gave one or it is another
        sensor's; True when it was taken."""
        if self.given or not child.startswith(self.frame_prefix):
            return False
        self.pose = (float(x), float(y), float(yaw))
        return True
