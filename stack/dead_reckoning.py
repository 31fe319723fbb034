"""Odometry-only dead reckoning: the baseline every other method has to beat.

It composes the initial pose with the odometry accumulated since, and lets the position
variance grow with the distance driven (`variance_per_metre`) and the heading variance
with the angle turned. Without an initial pose it starts at the map origin with a huge
covariance: it cannot localize globally, and it never notices a kidnap.
"""

from __future__ import annotations

import math

import numpy as np

from stack.core.odometry_buffer import OdometryBuffer, Rule
from stack.core.params import NON_NEGATIVE, POSITIVE, Param, resolve
from stack.core.se2 import relative, transform_point, wrap_angle
from stack.localizer import LocalizerBase, PoseEstimate
from stack.maps import OccupancyGrid
from stack.msgs import LaserScan, Odometry, Pose, PoseWithCovariance, Time

PARAMS: dict[str, Param] = {
    "variance_per_metre": Param(0.01, unit="m^2/m", doc="position variance added per metre driven",
                                check=NON_NEGATIVE),
    "heading_variance_per_radian": Param(0.005, unit="rad^2/rad", doc="heading variance added per radian "
                                         "turned", check=NON_NEGATIVE),
    "unknown_variance": Param(1e4, unit="m^2", doc="position variance reported without an initial pose",
                              check=POSITIVE),
}
ODOMETRY_RULE = Rule.LATEST  # the latest odometry, reported at its own stamp


def create(grid: OccupancyGrid, params: dict, rng: np.random.Generator) -> DeadReckoning:
    return DeadReckoning(resolve("dead_reckoning", PARAMS, params))


class DeadReckoning(LocalizerBase):
    name = "dead_reckoning"

    def __init__(self, params: dict):
        self.params = params
        self._origin = (0.0, 0.0, 0.0)
        self._variance = np.array([params["unknown_variance"]] * 2 + [math.pi ** 2])
        self.odometry = OdometryBuffer()
        self._odom_start: tuple[float, float, float] | None = None
        self._known = False

    def initialize(self, pose: PoseWithCovariance | None) -> None:
        if pose is None:
            self._origin, self._known = (0.0, 0.0, 0.0), False
            self._variance = np.array([self.params["unknown_variance"]] * 2 + [math.pi ** 2])
        else:
            self._origin, self._known = pose.pose.xyyaw(), True
            cov = np.asarray(pose.covariance).reshape(6, 6)
            self._variance = np.array([cov[0, 0], cov[1, 1], cov[5, 5]])
        latest = self.odometry.latest()
        self._odom_start = None if latest is None else latest.pose

    def on_odometry(self, msg: Odometry) -> None:
        previous = self.odometry.latest()
        if not self.odometry.add(msg):
            return  # older than the latest: the buffer drops it
        now = self.odometry.latest().pose
        if self._odom_start is None:
            self._odom_start = now
        if previous is not None:
            last = previous.pose
            step = math.hypot(now[0] - last[0], now[1] - last[1])
            turn = abs(wrap_angle(now[2] - last[2]))
            self._variance = self._variance + np.array([step, step, 0.0]) * self.params["variance_per_metre"] \
                + np.array([0.0, 0.0, turn]) * self.params["heading_variance_per_radian"]

    def on_scan(self, msg: LaserScan) -> PoseEstimate | None:
        latest = self.odometry.at(msg.header.stamp.to_seconds(), ODOMETRY_RULE)
        if latest is None:
            return None
        x, y, yaw = self._pose(latest.pose)
        cov = np.zeros((6, 6))
        cov[0, 0], cov[1, 1], cov[5, 5] = self._variance
        cov[2, 2] = cov[3, 3] = cov[4, 4] = 1e6
        # the pose is the odometry's latest, so the estimate carries that time, not the scan's
        return PoseEstimate(stamp=Time.from_seconds(latest.stamp),
                            pose=PoseWithCovariance(Pose.from_xyyaw(x, y, yaw), cov.ravel()),
                            hypotheses=1 if self._known else 0)

    def on_image(self, image, info) -> None:
        pass  # dead reckoning has no use for the camera

    def _pose(self, last: tuple[float, float, float]) -> tuple[float, float, float]:
        start = self._odom_start
        # the odometry motion since the start, expressed in the start's frame, applied to the origin
        dx, dy, _ = relative(start, last)
        x, y = transform_point(self._origin, dx, dy)
        # the heading summed in this order (origin + last - start), as the results were measured
        return x, y, wrap_angle(self._origin[2] + last[2] - start[2])
