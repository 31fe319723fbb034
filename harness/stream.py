"""The one message stream of a run: time-ordered (receive time, topic, message).

The simulator (`harness.live`) and a recorded trace (`harness.trace.source`) both yield
it; `harness.pump.pump` feeds a localizer from it and hands every message, input or
output, to the run's subscribers (the scorer, the trace recorder). Messages with equal
receive times are delivered in the order they were yielded, which is also the order a
trace stores them in, so a replay delivers them exactly as the live run did.

Inputs the stack sees: ODOM (`stack.msgs.Odometry`), SCAN (`LaserScan`; a robot with
several lidars publishes each on its own topic, and the pump hands the stack the one the
scenario chose, `stack.scan_topic`), IMAGE (an
`(Image, CameraInfo)` pair; each camera of a robot publishes under its own namespace,
`image_topic(namespace)`, and the pump hands the stack the one of `stack.camera_topic`), TF_STATIC (`SensorMount`s), INITIAL_POSE
(`PoseWithCovariance`, or None for a global start). Beside them, never reaching the
stack: MAP (the `OccupancyGrid` the stack was given), GROUND_TRUTH (`TruePose`), EVENT
(`Event`: kidnaps, sensor faults, and the localizer's own notes), ESTIMATE (`Estimate`,
an output of the pump).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, NamedTuple

from stack.localizer import PoseEstimate
from stack.msgs import Pose, positional

ODOM = "/odom"
SCAN = "/scan"
IMAGE_RAW = "/image_raw"  # a camera's image topic is its namespace + this
IMAGE = "/camera" + IMAGE_RAW  # the first camera's
TF_STATIC = "/tf_static"
INITIAL_POSE = "/initialpose"
MAP = "/map"
GROUND_TRUTH = "/ground_truth"
EVENT = "/events"
ESTIMATE = "/estimate"
LOCALIZER_TF = "/localizer/tf"  # a twin trace's map -> odom of the stack (an output, apart from the robot's /tf)

LOCALIZER_NOTE = "localizer"  # Event.kind of what a localizer says it decided (an output, not an input)
BEHAVIOUR = "behaviour"  # Event.kind of what a script's behaviour noted (a door found, why it gave up)
CONTACT = "contact"  # Event.kind of the robot touching a wall or obstacle (detail "end" when it stops)
WORLD_CHANGE = "world_change"  # Event.kind, at t = 0, of each change made to the world after mapping


def image_topic(namespace: str) -> str:
    """The stream topic of the images (with their CameraInfo) of the camera under `namespace`."""
    return namespace + IMAGE_RAW


class Delivery(NamedTuple):
    time: float  # receive time [s]: when the harness delivers the message
    topic: str
    msg: Any


@dataclass(frozen=True)
class TruePose:
    """Where the robot really is (the twin's physics, or a reference system on a real robot),
    as a geometry_msgs/PoseStamped carries it: the heading as a quaternion, so a live run and
    its trace score against the very same numbers."""

    stamp: float  # s
    pose: Pose
    floor: int | None = None  # None: the source does not know floors

    @staticmethod
    def at(stamp: float, x: float, y: float, yaw: float, floor: int | None = None) -> TruePose:
        return _true_pose(stamp, Pose.from_xyyaw(x, y, yaw), floor)

    @property
    def x(self) -> float:
        return self.pose.position.x

    @property
    def y(self) -> float:
        return self.pose.position.y

    @property
    def yaw(self) -> float:
        return self.pose.orientation.yaw()


_true_pose = positional(TruePose)  # the truth is made at every physics step


@dataclass(frozen=True)
class SensorMount:
    """A fixed transform of /tf_static: a sensor's frame on the robot's base frame."""

    parent: str
    child: str
    xyz: tuple[float, float, float]
    quaternion: tuple[float, float, float, float]  # x, y, z, w


@dataclass(frozen=True)
class Event:
    """Something that happened to the run (kind: kidnap, lidar_dropout, ..., localizer)."""

    kind: str
    detail: str


@dataclass(frozen=True)
class Estimate:
    """One filter update's answer, with the CPU time the update took and the reference
    work's CPU time at that moment (harness/timing.py; nan when none was timed)."""

    estimate: PoseEstimate
    update_seconds: float
    reference_seconds: float = float("nan")
