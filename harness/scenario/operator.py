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
        self.notes: list[str] = []  # what running behaviours noted, for /events (taken by the source)
        self.failures: list[str] = []  # behaviours that gave up or missed their goal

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
        self.notes += [f"{self._what()}: {note}" for note in behaviour.take_notes()]

    def _what(self) -> str:
        step = self.steps[self.index]
        return f"script[{self.index}] ({step.kind}{' ' + step.name if isinstance(step, StrategyStep) else ''})"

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
            return self._behaviour_command(step, time, travelled)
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


    def _behaviour_command(self, step: StrategyStep, time: float, travelled: float):
        """The behaviour's last command, or None when its step ends: goal reached, gave up
        (a failure), or a step limit reached (a failure when the goal was not)."""
        s, behaviour = self._state, self.behaviours[self.index]
        if behaviour.finished:
            return None
        if behaviour.gave_up is not None:
            self.failures.append(f"{self._what()} gave up: {behaviour.gave_up}")
            return None
        limits = step.params
        for limit, used in (("max_distance", travelled - s["d0"]), ("max_time", time - s["t0"])):
            if used >= limits.get(limit, math.inf):
                if behaviour.goal is not None:
                    self.failures.append(f"{self._what()} reached {limit} {limits[limit]:g} before its goal: "
                                         f"{behaviour.goal}")
                return None
        return s.get("command", (0.0, 0.0))


def _make_behaviour(index: int, step: StrategyStep, rng) -> Behaviour:
    try:
        return create_behaviour(step.name, step.params, rng)
    except BehaviourError as err:
        raise ScriptError(f"script[{index}].strategy.{err}") from None
