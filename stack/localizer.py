"""The one interface every localization method implements, and the method registry.

A localizer is fed messages in time order, exactly as a ROS node would receive them:
odometry, scans, camera images. Each scan it consumes is one filter update (one
"iteration" in paper 001's counting) and returns a PoseEstimate. The harness reads the
estimates and nothing else; ground truth never reaches a localizer.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Protocol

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


class Localizer(Protocol):
    name: str

    def initialize(self, pose: PoseWithCovariance | None) -> None:
        """Start tracking from `pose` (with its covariance), or globally when None."""

    def on_odometry(self, msg: Odometry) -> None: ...

    def on_scan(self, msg: LaserScan) -> PoseEstimate | None:
        """Consume a scan; return the estimate when this was a filter update."""

    def on_image(self, image: Image, info: CameraInfo) -> None: ...

    # Optional: `on_static_transform(parent, child, x, y, yaw)`, the robot's fixed sensor
    # mounts as /tf_static carries them (base_footprint -> laser_link). The harness and
    # `twin replay` call it before `initialize` when the method has it; a mount given in the
    # method's own parameters wins over it.
    #
    # Optional: `take_notes() -> list[tuple[float, str]]`, what the method decided since the
    # last call, as (stamp [s], sentence) (Text-MCL: "re-seeded at 505", "ignored '555': not in
    # the text map"). The harness logs them to the run's events and the trace's /events.


LocalizerFactory = Callable[[OccupancyGrid, dict, np.random.Generator], Localizer]
_METHODS: dict[str, LocalizerFactory] = {}


def register(name: str) -> Callable[[LocalizerFactory], LocalizerFactory]:
    def add(factory: LocalizerFactory) -> LocalizerFactory:
        _METHODS[name] = factory
        return factory
    return add


def methods() -> list[str]:
    _load_builtin_methods()
    return sorted(_METHODS)


def create_localizer(method: str, grid: OccupancyGrid, params: dict | None, rng: np.random.Generator) -> Localizer:
    _load_builtin_methods()
    if method not in _METHODS:
        raise StackConfigError(f"stack.method {method!r}: unknown; known methods: {', '.join(sorted(_METHODS))}")
    return _METHODS[method](grid, dict(params or {}), rng)


def _load_builtin_methods() -> None:
    import stack.grid.angle_histogram  # noqa: F401  (registers angle_histogram and sfml)
    import stack.dead_reckoning  # noqa: F401  (registers itself)
    import stack.amcl  # noqa: F401  (registers 'amcl')
    import stack.grid.markov  # noqa: F401
    import stack.text.text_mcl  # noqa: F401  (registers 'text_mcl')


def check_params(method: str, params: dict, allowed: dict[str, type]) -> dict:
    """Refuse unknown or mistyped parameters with a message naming them."""
    unknown = sorted(set(params) - set(allowed))
    if unknown:
        raise StackConfigError(f"stack.params.{unknown[0]}: unknown for method {method!r}; "
                               f"allowed: {', '.join(sorted(allowed)) or 'none'}")
    for key, value in params.items():
        kind = allowed[key]
        ok = isinstance(value, (int, float)) and not isinstance(value, bool) if kind is float else isinstance(value, kind)
        if not ok:
            raise StackConfigError(f"stack.params.{key}: must be {kind.__name__}, got {value!r}")
    return params
