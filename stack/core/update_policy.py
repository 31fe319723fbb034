"""When a localizer runs a filter update: the motion gates and the every-N count.

* `Nav2MotionGate` is nav2 AMCL's gate (amcl_node.cpp, `laserReceived`): with
  ``delta`` = new - old odometry pose in the odom frame (`se2.odometry_delta`),
  ``fabs(delta.x) > update_min_d || fabs(delta.y) > update_min_d ||
  fabs(delta.yaw) > update_min_a``: x and y are tested separately, against the odom
  frame's axes, strictly. AMCL and Text-MCL (its "don't know" cadence) use it.
* `TravelGate` is the grid methods' gate (`markov`, `angle_histogram`, `sfml`): the
  motion since the last update, expressed in the robot's frame then, has travelled
  ``hypot(dx, dy) >= min_travel_distance`` or turned ``|dyaw| >= min_travel_angle``
  (Euclidean distance, inclusive). A different rule, so different parameter names: the
  grid methods' keys are `min_travel_distance` / `min_travel_angle`, nav2's
  `update_min_d` / `update_min_a` keep nav2's meaning.
* `EveryN` is due on every n-th call after a reset (nav2's `resample_interval`).

Each localizer decides itself what the gate is asked about (the first scan after an
initialisation always updates in all of them).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from stack.core.se2 import odometry_delta


@dataclass(frozen=True)
class Nav2MotionGate:
    update_min_d: float  # m
    update_min_a: float  # rad

    def moved(self, old, new) -> bool:
        """nav2's test between two odometry poses (x, y, yaw) in the odom frame."""
        dx, dy, dyaw = odometry_delta(old, new)
        return abs(dx) > self.update_min_d or abs(dy) > self.update_min_d or abs(dyaw) > self.update_min_a


@dataclass(frozen=True)
class TravelGate:
    min_travel_distance: float  # m
    min_travel_angle: float  # rad

    def moved(self, motion) -> bool:
        """The grid methods' test on a relative motion (dx, dy, dyaw) in the robot's frame."""
        return math.hypot(motion[0], motion[1]) >= self.min_travel_distance or \
            abs(motion[2]) >= self.min_travel_angle


@dataclass
class EveryN:
    """Due on every `n`-th call of `due` (the n-th, 2n-th, ...), counting from `reset`."""

    n: int = 1
    count: int = 0

    def reset(self) -> None:
        self.count = 0

    def due(self) -> bool:
        self.count += 1
        return self.count % self.n == 0
