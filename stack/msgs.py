"""Plain message types that mirror the ROS 2 messages field for field.

The stack consumes only these, so a recorded real-robot log converted from a ROS 2 bag
feeds it exactly as the twin does. Field names and meanings follow
sensor_msgs/LaserScan, nav_msgs/Odometry, sensor_msgs/Image, sensor_msgs/CameraInfo and
geometry_msgs. Arrays are numpy arrays rather than Python lists so hot loops stay
vectorised; the covariance layouts are the ROS row-major 6x6 (x, y, z, rot x, rot y, rot z).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields

import numpy as np


def positional(cls):
    """A constructor of the frozen dataclass `cls` taking every field positionally, in the
    class's order, with no defaults: the object `cls(...)` makes, equal field for field, made
    without the frozen __init__'s object.__setattr__ per field (a third of the time; the
    twin builds an 11-object Odometry 50 times a simulated second). The same fields, the
    same types; for the hot paths that always pass every field."""
    if hasattr(cls, "__post_init__"):  # it would be skipped: such a class needs its own __init__
        raise TypeError(f"positional({cls.__name__}): the class has a __post_init__")
    names = [f.name for f in fields(cls)]
    # the function's own names cannot be a field's (a field is never a dunder here)
    body = "".join(f"    __d__[{name!r}] = {name}\n" for name in names)
    source = (f"def make({', '.join(names)}):\n    __o__ = __new__(__cls__)\n    __d__ = __o__.__dict__\n"
              f"{body}    return __o__\n")
    scope = {"__new__": object.__new__, "__cls__": cls}
    exec(source, scope)  # as dataclasses writes its __init__
    make = scope["make"]
    make.__qualname__ = make.__name__ = f"{cls.__name__}_positional"
    return make


@dataclass(frozen=True)
class Time:
    """builtin_interfaces/Time."""

    sec: int = 0
    nanosec: int = 0

    @staticmethod
    def from_seconds(t: float) -> Time:
        ns = int(round(t * 1e9))
        return _time(ns // 1_000_000_000, ns % 1_000_000_000)

    def to_seconds(self) -> float:
        return self.sec + self.nanosec * 1e-9


@dataclass(frozen=True)
class Header:
    """std_msgs/Header."""

    stamp: Time = field(default_factory=Time)
    frame_id: str = ""


@dataclass(frozen=True)
class Point:
    x: float = 0.0
    y: float = 0.0
    z: float = 0.0


@dataclass(frozen=True)
class Quaternion:
    x: float = 0.0
    y: float = 0.0
    z: float = 0.0
    w: float = 1.0

    @staticmethod
    def from_yaw(yaw: float) -> Quaternion:
        return _quaternion(0.0, 0.0, math.sin(yaw / 2.0), math.cos(yaw / 2.0))

    def yaw(self) -> float:
        return math.atan2(2.0 * (self.w * self.z + self.x * self.y),
                          1.0 - 2.0 * (self.y * self.y + self.z * self.z))


@dataclass(frozen=True)
class Vector3:
    x: float = 0.0
    y: float = 0.0
    z: float = 0.0


@dataclass(frozen=True)
class Pose:
    """geometry_msgs/Pose."""

    position: Point = field(default_factory=Point)
    orientation: Quaternion = field(default_factory=Quaternion)

    @staticmethod
    def from_xyyaw(x: float, y: float, yaw: float, z: float = 0.0) -> Pose:
        return _pose(_point(x, y, z), Quaternion.from_yaw(yaw))

    def xyyaw(self) -> tuple[float, float, float]:
        return (self.position.x, self.position.y, self.orientation.yaw())


@dataclass(frozen=True)
class Twist:
    """geometry_msgs/Twist."""

    linear: Vector3 = field(default_factory=Vector3)
    angular: Vector3 = field(default_factory=Vector3)


def _zero_cov() -> np.ndarray:
    return np.zeros(36)


@dataclass(frozen=True)
class PoseWithCovariance:
    pose: Pose = field(default_factory=Pose)
    covariance: np.ndarray = field(default_factory=_zero_cov)


@dataclass(frozen=True)
class TwistWithCovariance:
    twist: Twist = field(default_factory=Twist)
    covariance: np.ndarray = field(default_factory=_zero_cov)


@dataclass(frozen=True)
class LaserScan:
    """sensor_msgs/LaserScan. Beam i points at angle_min + i * angle_increment and was
    measured at header.stamp + i * time_increment. Ranges follow REP 117: +inf for no
    return within range_max, NaN for an invalid reading."""

    header: Header
    angle_min: float
    angle_max: float
    angle_increment: float
    time_increment: float
    scan_time: float
    range_min: float
    range_max: float
    ranges: np.ndarray
    intensities: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.float32))

    def angles(self) -> np.ndarray:
        return self.angle_min + self.angle_increment * np.arange(len(self.ranges))

    def counter_clockwise(self) -> LaserScan:
        """The same beams with angle_increment > 0 (a scanner that sweeps clockwise publishes a
        negative one): ranges and intensities reversed, angle_min the last beam's angle. The
        per-beam timing is dropped (time_increment 0): for the methods that use none; AMCL
        takes either direction as nav2 does."""
        if self.angle_increment >= 0:
            return self
        n = len(self.ranges)
        last = self.angle_min + self.angle_increment * (n - 1)
        intensities = self.intensities[::-1] if len(self.intensities) == n else self.intensities
        return LaserScan(self.header, last, self.angle_min, -self.angle_increment, 0.0, self.scan_time,
                         self.range_min, self.range_max, np.ascontiguousarray(self.ranges[::-1]),
                         np.ascontiguousarray(intensities))


@dataclass(frozen=True)
class Odometry:
    """nav_msgs/Odometry: pose in header.frame_id (odom), twist in child_frame_id."""

    header: Header
    child_frame_id: str
    pose: PoseWithCovariance
    twist: TwistWithCovariance


@dataclass(frozen=True)
class Image:
    """sensor_msgs/Image. `data` is the row-major pixel buffer as a numpy array of shape
    (height, width, channels) for encoding rgb8 or (height, width) for mono8."""

    header: Header
    height: int
    width: int
    encoding: str
    is_bigendian: int
    step: int
    data: np.ndarray


@dataclass(frozen=True)
class CameraInfo:
    """sensor_msgs/CameraInfo with the plumb_bob model (no distortion in the twin)."""

    header: Header
    height: int
    width: int
    distortion_model: str
    d: tuple[float, ...]
    k: tuple[float, ...]  # 3x3 row-major intrinsics
    r: tuple[float, ...]
    p: tuple[float, ...]  # 3x4 row-major projection
    binning_x: int = 0
    binning_y: int = 0


# the constructors the static constructors above build with (positional: every field given)
_time, _point, _quaternion, _pose = positional(Time), positional(Point), positional(Quaternion), positional(Pose)
