"""The scenario's operator: turns the script's steps into (v, omega) commands.

Like the person with the joystick in a real test, the operator sees the true pose; the
stack never does. Steps run one after the other; `command` returns None when the script
is over.
"""

from __future__ import annotations

import math

from harness.scenario.behaviours import Behaviour, BehaviourError, create_behaviour
from harness.scenario.model import DriveStep, GotoStep, RotateStep, StrategyStep, WaitStep
from harness.stream import TruePose
from stack.core.se2 import wrap_angle
from twin.driver import WaypointFollower

HEADING_HOLD_GAIN = 2.0  # omega per radian while driving straight
ROTATE_SLOWDOWN = math.radians(10)  # start easing off this far from the target angle
ROTATE_TOLERANCE = math.radians(0.2)
MIN_ROTATE_RATE = 0.1  # rad/s, so the last degrees still get done


class ScriptError(ValueError):
    """A step the operator cannot carry out."""


class Operator:
    def __init__(self, steps, max_omega: float, rng=None):
        self.behaviours: dict[int, Behaviour] = {}
        for i, step in enumerate(steps):
            if isinstance(step, StrategyStep):
                self.behaviours[i] = _make_behaviour(i, step, rng)
        self.steps = list(steps)
        self.max_omega = max_omega
        self.index = 0
        self._state: dict | None = None
        self.capture_requested = False

    def observe(self, out) -> None:
        """Sensor messages of the last step, for a running behaviour (the robot's own
        software: it sees what the robot's sensors produced, never the truth)."""
        behaviour = self.behaviours.get(self.index)
        if behaviour is None or self.done:
            return
        for odom in out.odometry:
            behaviour.on_odometry(odom)
        for scan in out.scans:
            cmd = behaviour.on_scan(scan)
            self._state["command"] = (cmd.v, cmd.omega)
            self.capture_requested = self.capture_requested or cmd.capture

    @property
    def done(self) -> bool:
        return self.index >= len(self.steps)

    def on_kidnap(self) -> None:
        """The robot was carried away: a straight drive holds its new heading."""
        if self._state is not None and "heading" in self._state:
            self._state["heading"] = None

    def command(self, pose: TruePose, time: float, travelled: float) -> tuple[float, float] | None:
        while not self.done:
            step = self.steps[self.index]
            if self._state is None:
                self._state = {"t0": time, "d0": travelled, "heading": pose.yaw, "turned": 0.0, "yaw": pose.yaw}
            cmd = self._step_command(step, pose, time, travelled)
            if cmd is not None:
                return cmd
            self.index += 1
            self._state = None
        return None

    def _step_command(self, step, pose: TruePose, time: float, travelled: float):
        s = self._state
        if isinstance(step, StrategyStep):
            limits, behaviour = step.params, self.behaviours[self.index]
            if travelled - s["d0"] >= limits.get("max_distance", math.inf) or \
                    time - s["t0"] >= limits.get("max_time", math.inf) or behaviour.finished:
                return None
            return s.get("command", (0.0, 0.0))
        if isinstance(step, WaitStep):
            return (0.0, 0.0) if time - s["t0"] < step.duration else None
        if isinstance(step, DriveStep):
            if travelled - s["d0"] >= step.distance:
                return None
            if s["heading"] is None:
                s["heading"] = pose.yaw
            omega = HEADING_HOLD_GAIN * wrap_angle(s["heading"] - pose.yaw)
            return step.speed, max(-self.max_omega, min(self.max_omega, omega))
        if isinstance(step, RotateStep):
            s["turned"] += abs(wrap_angle(pose.yaw - s["yaw"]))
            s["yaw"] = pose.yaw
            remaining = abs(step.angle) - s["turned"]
            if remaining <= ROTATE_TOLERANCE:
                return None
            rate = step.rate * min(1.0, remaining / ROTATE_SLOWDOWN)
            return 0.0, math.copysign(max(rate, MIN_ROTATE_RATE), step.angle)
        if isinstance(step, GotoStep):
            if "follower" not in s:
                s["follower"] = WaypointFollower([(step.x, step.y)], speed=step.speed, max_omega=self.max_omega)
            follower = s["follower"]
            if not follower.done:
                v, w = follower.command(pose.x, pose.y, pose.yaw)
                if not follower.done:
                    return v, w
            if step.yaw is None:
                return None
            error = wrap_angle(step.yaw - pose.yaw)
            if abs(error) <= ROTATE_TOLERANCE:
                return None
            rate = min(self.max_omega, max(MIN_ROTATE_RATE, HEADING_HOLD_GAIN * abs(error)))
            return 0.0, math.copysign(rate, error)
        raise ScriptError(f"unknown step {step!r}")


def _make_behaviour(index: int, step: StrategyStep, rng) -> Behaviour:
    try:
        return create_behaviour(step.name, step.params, rng)
    except BehaviourError as err:
        raise ScriptError(f"script[{index}].strategy.{err}") from None
