"""A tiny localizer of a robot team's own: it follows the wheel odometry from the start pose.

It knows the harness only through `stack.localizer` (the interface), as any team's code would.
"""

from __future__ import annotations

import math

import numpy as np

from stack.localizer import LocalizerBase, PoseEstimate
from stack.msgs import Pose, PoseWithCovariance


class OdometryFollower(LocalizerBase):
    name = "team_odometry"

    def __init__(self, grid, params: dict, rng) -> None:
        self.start = (0.0, 0.0, 0.0)
        self.first = None  # odometry pose at the start
        self.latest = None

    def initialize(self, pose: PoseWithCovariance | None) -> None:
        self.start = pose.pose.xyyaw() if pose is not None else (0.0, 0.0, 0.0)
        self.first = None

    def on_odometry(self, msg) -> None:
        self.latest = msg.pose.pose.xyyaw()
        if self.first is None:
            self.first = self.latest

    def on_scan(self, msg) -> PoseEstimate | None:
        if self.latest is None:
            return None
        (x0, y0, a0), (x, y, a), (sx, sy, sa) = self.first, self.latest, self.start
        dx, dy = x - x0, y - y0
        c, s = math.cos(sa - a0), math.sin(sa - a0)
        pose = Pose.from_xyyaw(sx + c * dx - s * dy, sy + s * dx + c * dy, sa + a - a0)
        cov = np.diag([0.01, 0.01, 0.0, 0.0, 0.0, 0.01]).ravel()
        return PoseEstimate(stamp=msg.header.stamp, pose=PoseWithCovariance(pose, cov), hypotheses=1)


def create(grid, params, rng) -> OdometryFollower:
    return OdometryFollower(grid, params, rng)
