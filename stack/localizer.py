"""The one interface every localization method implements (the registry is stack.registry).

A localizer is fed messages in time order, exactly as a ROS node would receive them:
odometry, scans, camera images. Each scan it consumes is one filter update (one
"iteration" in paper 001's counting) and returns a PoseEstimate. The harness reads the
estimates and nothing else; ground truth never reaches a localizer.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol, runtime_checkable
from collections.abc import Callable

import numpy as np

from stack.maps import OccupancyGrid
from stack.msgs import CameraInfo, Image, LaserScan, Odometry, PoseWithCovariance, Time


class StackConfigError(ValueError):
    """A method name or parameter the stack cannot use; the message names it."""


@dataclass(frozen=True)
class PoseEstimate:
    """The localizer's belief after one update, in the map frame."""

    stamp: Time
    pose: PoseWithCovariance
    hypotheses: int  # clusters (particle filters) or modes (grids); 1 when unimodal
    particles: np.ndarray | None = None  # (N, 3) x, y, yaw, where the method has them
    weights: np.ndarray | None = None
    best_probability: float | None = None  # grid methods: probability mass at the best state
    floor: int | None = None  # methods that know the building's floors (Text-MCL)


@runtime_checkable
class Localizer(Protocol):
    """What the harness, `twin replay` and a robot's node call. Derive from `LocalizerBase`
    to get the optional hooks as no-ops."""

    name: str

    def initialize(self, pose: PoseWithCovariance | None) -> None:
        """Start tracking from `pose` (with its covariance), or globally when None."""

    def on_odometry(self, msg: Odometry) -> None: ...

    def on_scan(self, msg: LaserScan) -> PoseEstimate | None:
        """Consume a scan; return the estimate when this was a filter update."""

    def on_image(self, image: Image, info: CameraInfo) -> None: ...

    def on_static_transform(self, parent: str, child: str, x: float, y: float, yaw: float) -> None:
        """A fixed sensor mount as /tf_static carries it (base_footprint -> laser_link),
        delivered before `initialize`; a mount in the method's own parameters wins over it
        (stack.core.mount)."""

    def take_notes(self) -> list[tuple[float, str]]:
        """What the method decided since the last call, as (stamp [s], sentence), e.g.
        Text-MCL's "re-seeded at 505"; the harness logs them as run events and /events."""


class LocalizerBase:
    """The optional hooks of `Localizer` as no-ops: a method overrides what it uses."""

    name = "localizer"

    def on_image(self, image: Image, info: CameraInfo) -> None:
        pass

    def on_static_transform(self, parent: str, child: str, x: float, y: float, yaw: float) -> None:
        pass

    def take_notes(self) -> list[tuple[float, str]]:
        return []


LocalizerFactory = Callable[[OccupancyGrid, dict, np.random.Generator], Localizer]
