"""A bag's TF tree as ROS's tf2 buffer keeps it: /tf_static transforms hold forever,
/tf transforms are interpolated in time (linear in translation, slerp in rotation) and
never extrapolated. `lookup(target, source, times)` is tf2's lookupTransform: the pose of
`source` in `target`, composed along the tree whatever the frames are called.

Frames that are not in the tree, or not connected, raise :class:`TfError` naming the frame
and the frames the tree has.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from harness.stream import SensorMount

from .fixed_layout import Transform


def _scipy_rotation():
    """scipy's Rotation and Slerp, imported when a transform is first composed: importing
    scipy.spatial costs a replay ~0.3 s of CPU, and a bag whose sensors sit on single
    /tf_static transforms and that has an odometry topic needs none of it (docs/amcl_speed.md)."""
    from scipy.spatial.transform import Rotation, Slerp

    return Rotation, Slerp


class TfError(ValueError):
    """A frame the TF tree cannot resolve."""


@dataclass
class _Edge:
    parent: str
    static: bool
    times: list[float] = field(default_factory=list)  # header stamps [s]
    log_times: list[float] = field(default_factory=list)  # when the bag received each [s]
    orders: list[int] = field(default_factory=list)  # each one's message's place in the bag
    xyz: list[tuple[float, float, float]] = field(default_factory=list)
    quat: list[tuple[float, float, float, float]] = field(default_factory=list)  # x, y, z, w
    _arrays: tuple | None = None

    def arrays(self):
        if self._arrays is None:
            t = np.asarray(self.times, dtype=np.float64)
            order = np.argsort(t, kind="stable")
            t = t[order]
            keep = np.append(np.diff(t) > 0.0, True)  # a repeated stamp: the last one written
            idx = order[keep]
            Rotation, _ = _scipy_rotation()
            self._arrays = (t[keep], np.asarray(self.xyz, dtype=np.float64)[idx],
                            Rotation.from_quat(np.asarray(self.quat, dtype=np.float64)[idx]),
                            np.asarray(self.log_times, dtype=np.float64)[idx],
                            np.asarray(self.orders, dtype=np.int64)[idx])
        return self._arrays


class TfBuffer:
    def __init__(self) -> None:
        self._edges: dict[str, _Edge] = {}  # child frame -> its transform from the parent

    def add(self, tf: Transform, static: bool, log_time: float, order: int = 0) -> None:
        """One TransformStamped (`harness.trace.fixed_layout.Transform`, as read from a bag),
        received at `log_time` [s] in the bag's message number `order`."""
        parent, child = _frame(tf.frame_id), _frame(tf.child_frame_id)
        quat, xyz = tf.rotation, tf.translation
        if not all(map(math.isfinite, quat)) or not any(quat):  # per transform: math, not numpy (a bag has 10^4)
            raise TfError(f"the transform {parent} -> {child} has no valid rotation {quat}")
        if not all(map(math.isfinite, xyz)):
            raise TfError(f"the transform {parent} -> {child} has a translation that is not finite {xyz}")
        edge = self._edges.get(child)
        if edge is None or edge.parent != parent or edge.static != static:
            edge = self._edges[child] = _Edge(parent, static)  # tf2: a frame has one parent, the latest wins
        if static:  # a static transform replaces the one before it
            edge.times, edge.log_times, edge.orders, edge.xyz, edge.quat = [], [], [], [], []
        edge.times.append(tf.sec + tf.nanosec * 1e-9)
        edge.log_times.append(log_time)
        edge.orders.append(order)
        edge.xyz.append(xyz)
        edge.quat.append(quat)
        edge._arrays = None

    def __bool__(self) -> bool:
        return bool(self._edges)

    def frames(self) -> list[str]:
        return sorted(set(self._edges) | {e.parent for e in self._edges.values()})

    def describe(self) -> str:
        """The tree as `parent -> child` pairs (static ones marked), for error messages."""
        if not self._edges:
            return "the bag has no TF (/tf, /tf_static)"
        pairs = [f"{e.parent} -> {c}{' (static)' if e.static else ''}" for c, e in sorted(self._edges.items())]
        return "the bag's TF tree: " + ", ".join(pairs)

    def has(self, frame: str) -> bool:
        frame = _frame(frame)
        return frame in self._edges or any(e.parent == frame for e in self._edges.values())

    def parent(self, frame: str) -> str | None:
        edge = self._edges.get(_frame(frame))
        return None if edge is None else edge.parent

    def is_static(self, frame: str) -> bool:
        edge = self._edges.get(_frame(frame))
        return edge is not None and edge.static

    def raw(self, child: str):
        """The /tf_static transform to `child` as stored: a `harness.stream.SensorMount`."""
        edge = self._edges[_frame(child)]
        return SensorMount(edge.parent, _frame(child), edge.xyz[-1], edge.quat[-1])

    def children(self, frame: str, static: bool | None = None) -> list[str]:
        frame = _frame(frame)
        return sorted(c for c, e in self._edges.items() if e.parent == frame and (static is None or e.static == static))

    def chain(self, target: str, source: str) -> tuple[list[str], list[str]]:
        """The frames from the common ancestor down to `target` and to `source` (each list
        ends with the frame itself; the ancestor is not in them)."""
        target, source = _frame(target), _frame(source)
        for frame in (target, source):
            if not self.has(frame):
                raise TfError(f"frame '{frame}' is not in the bag's TF tree; its frames: "
                              f"{', '.join(self.frames()) or 'none'} ({self.describe()})")
        up_t, up_s = self._to_root(target), self._to_root(source)
        if up_t[-1] != up_s[-1]:
            raise TfError(f"frames '{target}' and '{source}' are not connected in the bag's TF tree "
                          f"(roots '{up_t[-1]}' and '{up_s[-1]}'; {self.describe()})")
        while len(up_t) > 1 and len(up_s) > 1 and up_t[-2] == up_s[-2]:
            up_t.pop()
            up_s.pop()
        return up_t[-2::-1], up_s[-2::-1]

    def dynamic_edges(self, target: str, source: str) -> list[str]:
        """The child frames of the /tf (time-varying) transforms between `target` and `source`."""
        a, b = self.chain(target, source)
        return [c for c in a + b if not self._edges[c].static]

    def stamps(self, child: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The stamps, receive times and bag message numbers of the transforms to `child`."""
        t, _, _, log_t, order = self._edges[_frame(child)].arrays()
        return t, log_t, order

    def lookup(self, target: str, source: str, times, clamp: bool = False):
        """The pose of `source` in `target` at `times` [s]: (xyz (N, 3), Rotation (N), valid (N,)).
        valid is False where a /tf transform on the chain would have to be extrapolated
        (outside the stamps it was published at); `clamp` takes its first/last value there."""
        times = np.atleast_1d(np.asarray(times, dtype=np.float64))
        down_t, down_s = self.chain(target, source)
        valid = np.ones(len(times), dtype=bool)
        xyz_t, rot_t = self._compose(down_t, times, valid, clamp)
        xyz_s, rot_s = self._compose(down_s, times, valid, clamp)
        inv = rot_t.inv()
        return inv.apply(xyz_s - xyz_t), inv * rot_s, valid

    # ------------------------------------------------------------------ internals
    def _to_root(self, frame: str) -> list[str]:
        path = [frame]
        while path[-1] in self._edges:
            parent = self._edges[path[-1]].parent
            if parent in path:
                raise TfError(f"the bag's TF tree has a loop through '{parent}' ({self.describe()})")
            path.append(parent)
        return path

    def _compose(self, frames: list[str], times: np.ndarray, valid: np.ndarray, clamp: bool):
        xyz = np.zeros((len(times), 3))
        rot = _scipy_rotation()[0].identity(len(times))
        for child in frames:
            e_xyz, e_rot = self._edge_at(self._edges[child], times, valid, clamp)
            xyz = xyz + rot.apply(e_xyz)
            rot = rot * e_rot
        return xyz, rot

    @staticmethod
    def _edge_at(edge: _Edge, times: np.ndarray, valid: np.ndarray, clamp: bool):
        t, xyz, rot, _, _ = edge.arrays()
        n = len(times)
        if edge.static or len(t) == 1:
            if not edge.static and not clamp:
                valid &= times == t[0]
            last = np.full(n, len(t) - 1)
            return xyz[last], rot[last]
        inside = (times >= t[0]) & (times <= t[-1])
        if not clamp:
            valid &= inside
        tc = np.clip(times, t[0], t[-1])
        i = np.clip(np.searchsorted(t, tc, side="right") - 1, 0, len(t) - 2)
        w = ((tc - t[i]) / (t[i + 1] - t[i]))[:, None]
        return xyz[i] * (1.0 - w) + xyz[i + 1] * w, _scipy_rotation()[1](t, rot)(tc)


def _frame(name: str) -> str:
    return str(name).lstrip("/")  # tf2 drops a leading slash (ROS 1 style "/base_link")


def yaw_of(rot) -> np.ndarray:
    """The heading of each rotation's x axis in the horizontal plane [rad]."""
    x = rot.apply(np.array([1.0, 0.0, 0.0]))
    return np.arctan2(np.atleast_2d(x)[:, 1], np.atleast_2d(x)[:, 0])


def tilt_of(rot) -> np.ndarray:
    """The angle between each rotation's (scipy Rotation) z axis and the vertical [rad]."""
    z = np.atleast_2d(rot.apply(np.array([0.0, 0.0, 1.0])))
    return np.arccos(np.clip(z[:, 2], -1.0, 1.0))


def quaternion_tilt(quat) -> float:
    """tilt_of for one quaternion (x, y, z, w, any norm > 0) without scipy: the z component of
    the rotated z axis is 1 - 2 (x^2 + y^2) / |q|^2 [rad]."""
    x, y, z, w = map(float, quat)
    zz = 1.0 - 2.0 * (x * x + y * y) / (x * x + y * y + z * z + w * w)
    return math.acos(min(1.0, max(-1.0, zz)))
