"""Where a sensor sits on the robot's base, by the stack's one rule: a mount given in the
method's parameters wins over /tf_static.

The harness (and `twin replay`) hand a localizer the robot's fixed transforms through
`on_static_transform(parent, child, x, y, yaw)` before `initialize`
(`stack/localizer.py`). A method keeps its sensor's mount in a `SensorMount`, built from
its parameters (`given`: the parameters named it), and forwards those calls to it: a
transform to a frame whose name starts with `frame_prefix` replaces the mount unless the
parameters gave one. Every transform is kept: the sensor's messages name their frame (a
scan's header.frame_id, by which nav2 looks the laser up in TF), and `for_frame` makes the
transform to that frame the mount, so a laser on any frame name (a TurtleBot3's
`base_scan`) is found.
"""

from __future__ import annotations

from dataclasses import dataclass, field


@dataclass
class SensorMount:
    pose: tuple[float, float, float] = (0.0, 0.0, 0.0)  # x [m], y [m], yaw [rad] in the base frame
    given: bool = False  # named in the method's parameters: /tf_static does not override it
    frame_prefix: str = "laser"
    transforms: dict[str, tuple[float, float, float]] = field(default_factory=dict)  # child frame -> pose

    def on_static_transform(self, parent: str, child: str, x: float, y: float, yaw: float) -> bool:
        """Take the transform as the mount unless the parameters gave one or it is another
        sensor's; True when it was taken."""
        self.transforms[child] = (float(x), float(y), float(yaw))
        if self.given or not child.startswith(self.frame_prefix):
            return False
        self.pose = self.transforms[child]
        return True

    def for_frame(self, frame_id: str) -> bool:
        """The sensor's message comes from `frame_id`: the transform to it, when /tf_static had
        one, is the mount (unless the parameters gave one); True when the mount changed."""
        pose = self.transforms.get(frame_id)
        if self.given or pose is None or pose == self.pose:
            return False
        self.pose = pose
        return True
