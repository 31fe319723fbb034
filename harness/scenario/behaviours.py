"""Behaviours: robot software that drives the robot from its own sensors during a script
step (`script: - strategy: {name, params}`), behind one small protocol.

A behaviour sees what the robot's sensors produced (odometry, scans), never the truth, and
answers each scan with a velocity command and, when it wants one, a camera capture. The
step ends when the behaviour says it is finished (its `goal` reached) or that it gave up,
or at the step's generic limits (`max_distance` m, `max_time` s). What it notes
(`take_notes`) goes to /events; a behaviour that gave up, or that has a goal and had not
reached it when a limit ended its step, fails the run with its reason. Names resolve as localizers do (`stack.plugins`):
built-ins and installed packages through entry points of group `loc_twin.behaviours`, or
a `package.module:factory` path; a factory takes `(params: dict, rng)`.
"""

from __future__ import annotations

import math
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
    def finished(self) -> bool: ...  # its goal is reached

    @property
    def goal(self) -> str | None: ...  # what finishing means, with the progress so far; None: runs to its limits

    @property
    def gave_up(self) -> str | None: ...  # why it cannot go on

    def take_notes(self) -> list[str]: ...  # what it found or could not do since the last call


class BehaviourBase:
    """No goal, never gives up, nothing to note: a behaviour subclasses this and overrides
    what it has."""

    goal: str | None = None
    gave_up: str | None = None

    def take_notes(self) -> list[str]:
        return []


PROTOCOL = ("on_odometry", "on_scan", "finished", "goal", "gave_up", "take_notes")


BEHAVIOURS = Plugins("loc_twin.behaviours", "behaviour", "strategy.name")


class Paper001Moving:
    """Algorithm 1 of paper 001 (stack/text/moving_strategy.py); `doors`: finish after
    visiting that many doors (its goal)."""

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
        for name, value in params.items():
            _check_param(name, value, StrategyParams.__dataclass_fields__[name].default)
        if "capture_offsets_deg" in params:
            params["capture_offsets_deg"] = tuple(params["capture_offsets_deg"])
        self.strategy = MovingStrategy(StrategyParams(**params), rng)

    def on_odometry(self, msg: Odometry) -> None:
        self.strategy.on_odometry(msg)

    def on_scan(self, msg: LaserScan) -> BehaviourCommand:
        cmd = self.strategy.on_scan(msg)
        return BehaviourCommand(cmd.v, cmd.omega, cmd.capture)

    @property
    def finished(self) -> bool:
        return self.doors is not None and self.strategy.doors_visited >= self.doors

    @property
    def goal(self) -> str | None:
        if self.doors is None:
            return None
        return f"visit {self.doors} door(s) ({self.strategy.doors_visited} visited)"

    @property
    def gave_up(self) -> str | None:
        return self.strategy.gave_up

    def take_notes(self) -> list[str]:
        return self.strategy.take_notes()


def _check_param(name: str, value, default) -> None:
    """A strategy parameter of the right kind: a positive finite number (or unset where the
    default is unset), a count, or a list of angles."""
    def number(v) -> bool:
        return isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v)

    if isinstance(default, tuple):
        if not isinstance(value, list | tuple) or not value or not all(number(v) for v in value):
            raise BehaviourError(f"params.{name}: must be a non-empty list of numbers, got {value!r}")
    elif isinstance(default, int) and not isinstance(default, bool):
        if not isinstance(value, int) or isinstance(value, bool) or not 0 <= value <= 1000:
            raise BehaviourError(f"params.{name}: must be an int from 0 to 1000, got {value!r}")
    elif not (value is None and default is None) and not (number(value) and 0 < value <= 1000):
        raise BehaviourError(f"params.{name}: must be a number above 0 and at most 1000"
                             f"{' or null (measure it)' if default is None else ''}, got {value!r}")


def create_behaviour(name: str, params: dict, rng) -> Behaviour:
    """The behaviour `name` with its own parameters (the step limits taken out)."""
    try:
        factory = BEHAVIOURS.factory(name)
    except PluginError as err:
        raise BehaviourError(str(err)) from None
    own = {k: v for k, v in params.items() if k not in STEP_LIMITS}
    behaviour = factory(own, rng)
    missing = [m for m in PROTOCOL if not hasattr(behaviour, m)]
    if missing:
        raise BehaviourError(f"name {name!r}: the behaviour lacks {', '.join(missing)} "
                             f"(harness.scenario.behaviours.Behaviour; subclass BehaviourBase for the defaults)")
    return behaviour
