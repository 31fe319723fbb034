"""The odometry a localizer has received, answering "where was the base (odom frame) at
this stamp?" the way tf2 answers a lookup, plus the named departures the methods use.

The buffer keeps the messages of the last `keep_seconds` (at least two), in time order;
a message older than the newest is dropped (tf2 would insert it; the twin and the traces
deliver odometry in order). A query names its rule:

* ``INTERPOLATE`` (tf2's lookupTransform): a stamp between two messages gets x and y
  interpolated linearly and the yaw along the shorter arc (slerp about z); a stamp older
  than the oldest or newer than the latest message is not answered (None), as tf2 raises
  an extrapolation error.
* ``INTERPOLATE_OR_HOLD``: as INTERPOLATE inside the buffer; outside it the nearest
  message's pose, unmoved, flagged ``held`` (and stamped with that message's time).
  AMCL and Text-MCL use it: nav2 looks the odometry up at the scan's stamp through tf2;
  the harness delivers a scan as soon as it is stamped, often just after the latest
  odometry message, and the filter then uses that message rather than skip the scan.
* ``EXTRAPOLATE``: the latest message moved by its own twist (v along the heading, w
  about z, integrated at the mid heading) to the stamp, the time step clamped to
  +-`max_extrapolation` (then flagged ``held``). The angle-histogram methods
  (`angle_histogram`, `sfml`) use it: their prediction needs the pose at the scan's
  stamp even when it falls between odometry messages, and they were measured this way.
* ``LATEST``: the latest message as it is, whatever the stamp, with its own stamp.
  Full grid Markov uses it (its motion step is whatever odometry arrived since the last
  update), and dead reckoning, which reports that pose at that stamp (its estimate
  carries the odometry's time, not the scan's).

An answer is an `OdometryAt`: the pose, the time it is the pose at, and `held`.
"""

from __future__ import annotations

import bisect
import enum
import math
from dataclasses import dataclass

import numpy as np

from stack.core.se2 import wrap_angle
from stack.msgs import Odometry

_CAPACITY = 256  # messages the arrays of poses_at hold before they are compacted (or grown)
KEEP_SECONDS = 2.0  # s of odometry kept (at least two messages)
MAX_EXTRAPOLATION = 0.2  # s: EXTRAPOLATE moves the latest message at most this far in time


class Rule(enum.Enum):
    INTERPOLATE = "interpolate"
    INTERPOLATE_OR_HOLD = "interpolate_or_hold"
    EXTRAPOLATE = "extrapolate"
    LATEST = "latest"


@dataclass(frozen=True)
class OdometryAt:
    stamp: float  # [s] the time `pose` is the base's pose at
    pose: tuple[float, float, float]  # x, y, yaw in the odom frame
    held: bool = False  # the stamp asked for was outside what the rule answers exactly


def _unwrap(a: np.ndarray) -> np.ndarray:
    """np.unwrap(a) of a 1-D float64 array (period 2 pi), its steps without its generic
    overhead (AMCL's deskew asks once per scan)."""
    dd = a[1:] - a[:-1]
    ddmod = np.mod(dd + math.pi, 2.0 * math.pi) - math.pi
    np.copyto(ddmod, math.pi, where=(ddmod == -math.pi) & (dd > 0))
    correct = ddmod - dd
    np.copyto(correct, 0.0, where=np.abs(dd) < math.pi)
    up = a.copy()
    up[1:] = a[1:] + correct.cumsum()
    return up


class OdometryBuffer:
    def __init__(self, keep_seconds: float = KEEP_SECONDS, max_extrapolation: float = MAX_EXTRAPOLATION):
        self.keep = keep_seconds
        self.max_extrapolation = max_extrapolation
        self.t: list[float] = []
        self.poses: list[tuple[float, float, float]] = []
        self.twists: list[tuple[float, float]] = []  # (v = linear.x, w = angular.z)
        # The same messages appended to arrays, the kept ones at [_lo, _hi): poses_at reads
        # views of them instead of rebuilding arrays from the lists after every message.
        self._ta = np.empty(_CAPACITY)
        self._pa = np.empty((3, _CAPACITY))  # rows x, y, yaw
        self._lo = self._hi = 0
        self._arrays: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None = None

    def add(self, msg: Odometry) -> bool:
        """Keep one nav_msgs/Odometry; False when it was dropped (older than the latest)."""
        tw = msg.twist.twist
        return self.add_pose(msg.header.stamp.to_seconds(), msg.pose.pose.xyyaw(), tw.linear.x, tw.angular.z)

    def add_pose(self, t: float, pose: tuple[float, float, float], v: float = 0.0, w: float = 0.0) -> bool:
        if self.t and t < self.t[-1]:
            return False
        self.t.append(t)
        self.poses.append(pose)
        self.twists.append((v, w))
        self._arrays = None
        hi = self._hi
        if hi == len(self._ta):
            hi = self._compact()
        self._ta[hi] = t
        pa = self._pa
        pa[0, hi], pa[1, hi], pa[2, hi] = pose
        self._hi = hi + 1
        while len(self.t) > 2 and self.t[0] < t - self.keep:
            self.t.pop(0)
            self.poses.pop(0)
            self.twists.pop(0)
            self._lo += 1
        return True

    def _compact(self) -> int:
        """Move the kept messages to the arrays' start (into larger arrays when they fill
        more than half); the index after them."""
        lo, hi = self._lo, self._hi
        n = hi - lo
        cap = len(self._ta) if 2 * n <= len(self._ta) else 2 * len(self._ta)
        ta, pa = np.empty(cap), np.empty((3, cap))
        ta[:n], pa[:, :n] = self._ta[lo:hi], self._pa[:, lo:hi]
        self._ta, self._pa, self._lo, self._hi = ta, pa, 0, n
        return n

    def __bool__(self) -> bool:
        return bool(self.t)

    def at(self, t: float, rule: Rule = Rule.INTERPOLATE) -> OdometryAt | None:
        """The odometry at stamp `t` [s] by `rule` (module docstring); None when empty."""
        if not self.t:
            return None
        if rule is Rule.LATEST:
            return OdometryAt(self.t[-1], self.poses[-1])
        if rule is Rule.EXTRAPOLATE:
            return self._extrapolated(t)
        return self._interpolated(t, hold=rule is Rule.INTERPOLATE_OR_HOLD)

    def latest(self) -> OdometryAt | None:
        """The latest message (Rule.LATEST), or None when empty."""
        return self.at(0.0, Rule.LATEST)

    def poses_at(self, times) -> np.ndarray:
        """(len(times), 3) poses at `times`, vectorised: linear in x, y and the unwrapped
        heading, held at the first / last pose outside the buffer (AMCL's scan deskew)."""
        if self._arrays is None:
            lo, hi, pa = self._lo, self._hi, self._pa
            self._arrays = (self._ta[lo:hi], pa[0, lo:hi], pa[1, lo:hi], _unwrap(pa[2, lo:hi]))
        t, *p = self._arrays
        times = np.atleast_1d(np.asarray(times, dtype=np.float64))
        out = np.empty((len(times), 3))
        for k in range(3):
            out[:, k] = np.interp(times, t, p[k])
        return out

    def _interpolated(self, t: float, hold: bool) -> OdometryAt | None:
        ts = self.t
        i = bisect.bisect_left(ts, t)
        if i == 0 or i == len(ts):
            k = 0 if i == 0 else -1
            outside = t != ts[k]
            if outside and not hold:
                return None
            return OdometryAt(ts[k], self.poses[k], held=outside)
        t0, t1 = ts[i - 1], ts[i]
        (x0, y0, a0), (x1, y1, a1) = self.poses[i - 1], self.poses[i]
        f = (t - t0) / (t1 - t0) if t1 > t0 else 1.0
        da = wrap_angle(a1 - a0)
        return OdometryAt(t, (x0 + f * (x1 - x0), y0 + f * (y1 - y0), a0 + f * da))

    def _extrapolated(self, t: float) -> OdometryAt:
        t0, (x, y, yaw), (v, w) = self.t[-1], self.poses[-1], self.twists[-1]
        m = self.max_extrapolation
        dt = max(-m, min(m, t - t0))
        mid = yaw + 0.5 * w * dt
        pose = (x + v * math.cos(mid) * dt, y + v * math.sin(mid) * dt, yaw + w * dt)
        return OdometryAt(t0 + dt, pose, held=abs(t - t0) > m)
