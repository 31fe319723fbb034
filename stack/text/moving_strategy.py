"""The autonomous moving strategy of paper 001 (Algorithm 1), for mapping and localization.

From the laser alone: move along the corridor (toward the one invalid area, or toward a
randomly chosen one of two), keep to the middle and parallel to the walls, and at every
door or elevator area (eqs. 3 to 5) stop in front of its centre, turn to face it, take
three captures from slightly different headings, turn back and move on. At a corridor
end it turns around. Production code: it sees only scans and odometry and answers with
velocity commands and capture requests, so it runs unchanged on a real robot.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from stack.core.se2 import wrap_angle
from stack.msgs import LaserScan, Odometry
from stack.text.laser_areas import AreaReading, CorridorModel, analyse

ALONG_WINDOW = 1.2  # m either side of the robot in which recess points are looked for
WALL_SAMPLE = (0.65, 1.4)  # |along| range [m] where the plain wall next to a door is sampled


@dataclass(frozen=True)
class StrategyParams:
    corridor_width: float = 1.85  # paper 001
    door_depth: float = 0.15  # paper 001
    door_width: float = 0.90
    speed: float = 0.3  # m/s along the corridor
    approach_speed: float = 0.1  # m/s when centring on a door
    turn_rate: float = 1.0  # rad/s
    heading_gain: float = 1.5
    centring_gain: float = 1.0
    centre_tolerance: float = 0.02  # m: stopped in front of the door's centre
    capture_offsets_deg: tuple[float, ...] = (-3.0, 0.0, 3.0)  # three captures, slightly different headings
    settle_scans: int = 2  # scans to wait after a turn before capturing
    end_distance: float = 0.8  # m to the wall ahead: a corridor end, turn around
    revisit_distance: float = 1.5  # m: a door closer than this to the last capture is the same door


@dataclass
class Command:
    v: float
    omega: float
    capture: bool = False  # take a camera image now (the robot is standing still)
    note: str = ""


@dataclass
class _State:
    mode: str = "start"  # start | cruise | centre | face | capture | back | turn_around
    direction: float | None = None  # travel direction in the odom frame [rad]
    target_yaw: float | None = None
    captures_left: list[float] = field(default_factory=list)
    settle: int = 0
    last_capture_xy: tuple[float, float] | None = None
    door_side: int = 0  # +1 left, -1 right of the travel direction


class MovingStrategy:
    def __init__(self, params: StrategyParams = StrategyParams(), rng: np.random.Generator | None = None):
        self.p = params
        self.model = CorridorModel(params.corridor_width, params.door_depth)
        self.rng = rng or np.random.default_rng(0)
        self.s = _State()
        self.odom: tuple[float, float, float] | None = None
        self.captures_done = 0
        self.doors_visited = 0

    def on_odometry(self, msg: Odometry) -> None:
        self.odom = msg.pose.pose.xyyaw()

    def on_scan(self, scan: LaserScan) -> Command:
        """One step of Algorithm 1: the command for this scan. A step may pass through
        several modes (a finished turn goes on to capture or cruise in the same scan)."""
        if self.odom is None:
            return Command(0.0, 0.0, note="waiting for odometry")
        x, y, yaw = self.odom
        reading = analyse(scan, self.model)
        if self.s.mode == "start":
            if reading.axis is None:
                return Command(0.0, self.p.turn_rate, note="looking for the corridor")
            self._choose_direction(reading, yaw)
        if self.s.mode in ("face", "back", "turn_around"):
            turning = self._turn_step(yaw)
            if turning is not None:
                return turning
        if self.s.mode == "capture":
            return self._capture_step(x, y)
        return self._cruise_step(scan, reading, x, y, yaw)

    def _choose_direction(self, reading: AreaReading, yaw: float) -> None:
        """Start: travel along the corridor axis, one way chosen at random when both are open."""
        s = self.s
        axes = [reading.axis, reading.axis + math.pi] if reading.along_corridor else [reading.axis]
        local = axes[int(self.rng.integers(len(axes)))] if len(axes) > 1 else axes[0]
        s.direction = wrap_angle(yaw + local)
        s.mode = "cruise"

    def _turn_step(self, yaw: float) -> Command | None:
        """Face / back / turn around: turn toward the target heading; once there (None),
        switch to the mode that follows the turn."""
        s, p = self.s, self.p
        error = wrap_angle(s.target_yaw - yaw)
        if abs(error) > math.radians(1.0):
            return Command(0.0, math.copysign(min(p.turn_rate, max(0.2, 2.0 * abs(error))), error), note=s.mode)
        if s.mode == "face":
            s.mode, s.settle = "capture", p.settle_scans
        elif s.mode == "back":
            s.mode = "cruise"
            self.doors_visited += 1  # a visit ends facing the way on again
        else:
            s.direction, s.mode = wrap_angle(s.direction + math.pi), "cruise"
        return None

    def _capture_step(self, x: float, y: float) -> Command:
        """Capture: settle, take one capture, then face the next capture heading or turn back."""
        s, p = self.s, self.p
        if s.settle > 0:
            s.settle -= 1
            return Command(0.0, 0.0, note="settling")
        self.captures_done += 1
        s.captures_left.pop(0)
        if s.captures_left:
            s.target_yaw = wrap_angle(s.target_yaw + math.radians(p.capture_offsets_deg[-len(s.captures_left)]
                                                             - p.capture_offsets_deg[-len(s.captures_left) - 1]))
            s.mode = "face"
        else:
            s.last_capture_xy = (x, y)
            s.target_yaw, s.mode = s.direction, "back"
        return Command(0.0, 0.0, capture=True, note="capture")

    def _cruise_step(self, scan: LaserScan, reading: AreaReading, x: float, y: float, yaw: float) -> Command:
        """Cruise / centre: keep parallel and in the middle, watch for doors and the end."""
        s, p = self.s, self.p
        if reading.axis is not None:
            axis_odom = wrap_angle(yaw + reading.axis)
            if abs(wrap_angle(axis_odom - s.direction)) > math.pi / 2:
                axis_odom = wrap_angle(axis_odom + math.pi)
            s.direction = axis_odom  # re-anchor the direction on the walls each scan
        ahead = _range_at(scan, wrap_angle(s.direction - yaw))
        if ahead is not None and ahead < p.end_distance:
            s.target_yaw, s.mode = wrap_angle(s.direction + math.pi), "turn_around"
            return Command(0.0, p.turn_rate, note="corridor end")
        heading_error = wrap_angle(s.direction - yaw)
        lateral = 0.0
        if reading.kind == "corridor" and reading.d_left is not None:
            left, right = (reading.d_left, reading.d_right) if _same_sense(reading.axis, s.direction - yaw) \
                else (reading.d_right, reading.d_left)
            lateral = (left - right) / 2  # > 0: the middle is to the left
        omega = p.heading_gain * heading_error + p.centring_gain * lateral
        if reading.kind in ("door", "elevator") and not self._recently_captured(x, y):
            at_door = self._door_step(scan, yaw, heading_error)
            if at_door is not None:
                return at_door
        s.mode = "cruise"
        return Command(p.speed, max(-p.turn_rate, min(p.turn_rate, omega)), note="cruise")

    def _door_step(self, scan: LaserScan, yaw: float, heading_error: float) -> Command | None:
        """Beside a door or elevator: stop and face it once in front of its centre, else
        creep toward the centre; None when no recess is seen."""
        s, p = self.s, self.p
        side, offset = _recess(scan, wrap_angle(s.direction - yaw), self.model)
        if side == 0:
            return None
        if abs(offset) <= p.centre_tolerance:
            s.door_side = side
            s.target_yaw = wrap_angle(s.direction + side * math.pi / 2 + math.radians(p.capture_offsets_deg[0]))
            s.captures_left = list(p.capture_offsets_deg)
            s.mode = "face"
            return Command(0.0, 0.0, note="at a door")
        s.mode = "centre"
        v = math.copysign(min(p.approach_speed, max(0.03, abs(offset))), offset)
        return Command(v, p.heading_gain * heading_error, note="centring on a door")

    def _recently_captured(self, x: float, y: float) -> bool:
        last = self.s.last_capture_xy
        return last is not None and math.hypot(x - last[0], y - last[1]) < self.p.revisit_distance


def _same_sense(axis: float, direction: float) -> bool:
    return abs(wrap_angle(axis - direction)) < math.pi / 2


def _range_at(scan: LaserScan, angle: float, half_width: float = math.radians(5)) -> float | None:
    r = np.asarray(scan.ranges, dtype=float)
    a = scan.angle_min + scan.angle_increment * np.arange(len(r))
    sel = (np.abs(wrap_angle(a - angle)) <= half_width) & np.isfinite(r)
    return float(np.min(r[sel])) if sel.any() else None


def _recess(scan: LaserScan, direction: float, model: CorridorModel) -> tuple[int, float]:
    """Which side the door recess is on (+1 left, -1 right, 0 none seen) and how far its
    centre is ahead (+) or behind (-) along the travel direction [m]."""
    r = np.asarray(scan.ranges, dtype=float)
    a = scan.angle_min + scan.angle_increment * np.arange(len(r))
    ok = np.isfinite(r)
    rel = a[ok] - direction
    along, across = r[ok] * np.cos(rel), r[ok] * np.sin(rel)
    best = (0, 0.0, 0)
    for side in (+1, -1):
        lateral = side * across
        near = (lateral > 0) & (np.abs(along) < ALONG_WINDOW + WALL_SAMPLE[1])
        wall = near & (np.abs(along) >= WALL_SAMPLE[0]) & (np.abs(along) <= WALL_SAMPLE[1])
        if wall.sum() < 5:
            continue
        level = np.median(lateral[wall])
        deep = near & (np.abs(along) < ALONG_WINDOW) & (lateral > level + model.door_depth / 2)
        if deep.sum() > best[2]:
            span = along[deep]
            best = (side, float((span.min() + span.max()) / 2), int(deep.sum()))
    return best[0], best[1]
