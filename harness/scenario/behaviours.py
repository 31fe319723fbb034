"""Behaviours: robot software that drives the robot from its own sensors during a script
step (`script: - strategy: {name, params}`), behind one small protocol.

A behaviour sees what the robot's sensors produced (odometry, scans), never the truth, and
answers each scan with a velocity command and, when it wants one, a camera capture. The
step ends when the behaviour says it is finished, or at the step's generic limits
(`max_distance` m, `max_time` s). Names resolve as localizers do (`stack.plugins`):
built-ins and installed packages through entry points of group `loc_twin.behaviours`, or
a `package.module:factory` path; a factory takes `(params: dict, rng)`.
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from typing import Protocol

from stack.msgs import LaserScan, Odometry
from stack.plugins import PluginError, Plugins
from stack.text.moving_strategy import MovingStrategy, StrategyParams

STEP_LIMITS = {"max_distance": float, "max_time": float}  # every behaviour's step takes these


class BehaviourError(ValueError):
    """A behaviour name or parameter that cannot be used; the message names it."""


@dataclass(frozen=True)
class BehaviourCommand:
    v: float  # m/s
    omega: float  # rad/s
    capture: bool = False  # take a camera image now


class Behaviour(Protocol):
    def on_odometry(self, msg: Odometry) -> None: ...

    def on_scan(self, msg: LaserScan) -> BehaviourCommand: ...

    @property
    def finished(self) -> bool: ...


BEHAVIOURS = Plugins("loc_twin.behaviours", "behaviour", "strategy.name")


class Paper001Moving:
    """Algorithm 1 of paper 001 (stack/text/moving_strategy.py); `doors`: finish after
    visiting that many doors."""

    def __init__(self, params: dict, rng) -> None:
        params = dict(params)
        self.doors = params.pop("doors", None)
        if self.doors is not None and (not isinstance(self.doors, int) or isinstance(self.doors, bool)):
            raise BehaviourError(f"params.doors: must be an int, got {self.doors!r}")
        known = {f.name for f in fields(StrategyParams)}
        unknown = sorted(set(params) - known)
        if unknown:
            raise BehaviourError(f"params.{unknown[0]}: unknown; allowed: "
                                 f"{', '.join(sorted(known | {'doors'} | set(STEP_LIMITS)))}")
        try:
            self.strategy = MovingStrategy(StrategyParams(**params), rng)
        except TypeError as err:
            raise BehaviourError(f"params: {err}") from None

    def on_odometry(self, msg: Odometry) -> None:
        self.strategy.on_odometry(msg)

    def on_scan(self, msg: LaserScan) -> BehaviourCommand:
        cmd = self.strategy.on_scan(msg)
        return BehaviourCommand(cmd.v, cmd.omega, cmd.capture)

    @property
    def finished(self) -> bool:
        return self.doors is not None and self.strategy.doors_visited >= self.doors


def create_behaviour(name: str, params: dict, rng) -> Behaviour:
    """The behaviour `name` with its own parameters (the step limits taken out)."""
    try:
        factory = BEHAVIOURS.factory(name)
    except PluginError as err:
        raise BehaviourError(str(err)) from None
    own = {k: v for k, v in params.items() if k not in STEP_LIMITS}
    return factory(own, rng)
