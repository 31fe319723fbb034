"""The autonomous moving strategy of paper 001 (Algorithm 1), for mapping and localization.

From the laser alone: move along the corridor (toward the one invalid area, or toward a
randomly chosen one of two), keep to the middle and parallel to the walls, and at every
door or elevator area (eqs. 3 to 5) stop in front of its centre, turn to face it, take
three captures from slightly different headings, turn back and move on. At a corridor
end it turns around. Production code: it sees only scans and odometry and answers with
velocity commands and capture requests, so it runs unchanged on a real robot.

The paper's building numbers (w_corridor 1.85 m, d_door 0.15 m) are not defaults: unless
a scenario gives them, the corridor width is measured from the laser as the robot goes
(`corridor_gauge.py`), a recess `min_door_depth` to `max_door_depth` deep and
`min_door_width` to `max_door_width` wide is a door, and each door's depth and width are
measured at its visit. What it finds and where it cannot go on are notes (`take_notes`, /events in a run):
each door measured, a width given that the laser contradicts, side sums that read a door
where no recess is seen, and `gave_up` when it finds no corridor or is boxed in.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy import ndimage

from stack.core.se2 import wrap_angle
from stack.msgs import LaserScan, Odometry
from stack.text import beams
from stack.text.corridor_gauge import CorridorGauge
from stack.text.laser_areas import AreaReading, CorridorModel, analyse
from stack.text.scan_kernels import wall_level_index

ALONG_WINDOW = 1.2  # m either side of the robot in which recess points are looked for
WALL_REACH = 1.4  # m beyond ALONG_WINDOW over which the plain wall's level is found
WALL_TOLERANCE = 0.02  # m: beams this close to a lateral distance are on it
WALL_SHARE, WALL_EXTENT = 0.1, 0.7  # the wall: the nearest lateral distance held by a tenth of the
#                                     beams and spanning 0.7 of the widest span along
MIN_RECESS_BEAMS = 3
NO_RECESS_TRAVEL = 0.5  # m of side sums reading a door with no recess seen before it is a note
FULL_TURN = 2 * math.pi


@dataclass(frozen=True)
class StrategyParams:
    corridor_width: float | None = None  # m; None: measured from the laser (paper 001's building: 1.85)
    door_depth: float | None = None  # m; given: eqs. 3 to 5 as the paper (0.15); None: any recess below
    min_door_depth: float = 0.05  # m; a shallower recess cannot be told from range noise
    max_door_depth: float = 1.0  # m; a deeper one is an opening (junction, hall), not a door
    min_door_width: float = 0.6  # m; a narrower recess (a pillar bay, a niche) is not a door
    max_door_width: float = 2.0  # m; a wider one (a widening, a bay) is not a door (an elevator: 1.6 m)
    max_corridor_width: float = 5.0  # m; widest corridor looked for while its width is unknown
    speed: float = 0.3  # m/s along the corridor
    approach_speed: float = 0.1  # m/s when centring on a door
    turn_rate: float = 1.0  # rad/s
    heading_gain: float = 1.5
    centring_gain: float = 1.0
    centre_tolerance: float = 0.02  # m: stopped in front of the door's centre
    capture_offsets_deg: tuple[float, ...] = (-3.0, 0.0, 3.0)  # three captures, slightly different headings
    settle_scans: int = 2  # scans to wait after a turn before capturing
    end_distance: float = 0.8  # m to the wall ahead: a corridor end, turn around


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
    last_door: tuple[float, float, float] | None = None  # odom centre and width of the recess last stopped at
    door_side: int = 0  # +1 left, -1 right of the travel direction
    searched: float = 0.0  # rad turned while looking for the corridor
    last_turn_around: float | None = None  # odometry metres at the last corridor end
    depth_cut: float = 0.0  # m behind the wall that counts as a recess, at the door being centred on
    no_recess_since: float | None = None  # odometry metres since side sums read a door with no recess seen


class MovingStrategy:
    def __init__(self, params: StrategyParams = StrategyParams(), rng: np.random.Generator | None = None):
        self.p = params
        self.gauge = CorridorGauge()
        self.rng = rng or np.random.default_rng(0)
        self.s = _State()
        self.odom: tuple[float, float, float] | None = None
        self.travelled = 0.0  # odometry path length [m]
        self.captures_done = 0
        self.doors_visited = 0
        self.doors: list[tuple[float, float, float, float]] = []  # (x, y, depth, width) measured at each visit
        self.gave_up: str | None = None  # why it cannot go on; it stands still from then on
        self._notes: list[str] = []
        self._width_contradicted = False

    @property
    def model(self) -> CorridorModel:
        """The corridor as known now: the given numbers, else what the laser has measured."""
        p = self.p
        width = p.corridor_width if p.corridor_width is not None else self.gauge.width
        recess = None if p.door_depth is not None else (p.min_door_depth, p.max_door_depth)
        return CorridorModel(width, p.door_depth, recess=recess, max_width=p.max_corridor_width)

    def take_notes(self) -> list[str]:
        """What the strategy found or could not do since the last call."""
        notes, self._notes = self._notes, []
        return notes

    def on_odometry(self, msg: Odometry) -> None:
        pose = msg.pose.pose.xyyaw()
        if self.odom is not None:
            self.travelled += math.hypot(pose[0] - self.odom[0], pose[1] - self.odom[1])
            if self.s.mode == "start":
                self.s.searched += abs(wrap_angle(pose[2] - self.odom[2]))
        self.odom = pose

    def on_scan(self, scan: LaserScan) -> Command:
        """One step of Algorithm 1: the command for this scan. A step may pass through
        several modes (a finished turn goes on to capture or cruise in the same scan)."""
        if self.gave_up is not None:
            return Command(0.0, 0.0, note="gave up")
        if self.odom is None:
            return Command(0.0, 0.0, note="waiting for odometry")
        x, y, yaw = self.odom
        reading = analyse(scan, self.model)
        if self.s.mode in ("start", "cruise", "centre"):
            self._measure(scan, reading)
        if self.s.mode == "start":
            if reading.axis is None:
                if self.s.searched > FULL_TURN:
                    return self._give_up(self._no_corridor(scan))
                return Command(0.0, self.p.turn_rate, note="looking for the corridor")
            self._choose_direction(reading, yaw)
        if self.s.mode in ("face", "back", "turn_around"):
            turning = self._turn_step(yaw)
            if turning is not None:
                return turning
        if self.s.mode == "capture":
            return self._capture_step(x, y)
        return self._cruise_step(scan, reading, x, y, yaw)

    def _measure(self, scan: LaserScan, reading: AreaReading) -> None:
        """Feed the width gauge; note once when a given width is not what the laser measures."""
        if reading.axis is not None and self.gauge.wants(self.travelled):
            self.gauge.add(self.travelled, wall_width(scan, reading.axis))
        given, measured = self.p.corridor_width, self.gauge.width
        if given is None or measured is None or self._width_contradicted or len(self.gauge.samples) < \
                self.gauge.samples.maxlen:
            return
        if abs(measured - given) > CorridorModel(given, self.p.door_depth).threshold:
            self._width_contradicted = True
            self._notes.append(f"corridor_width {given:g} m was given but the laser measures {measured:.2f} m "
                               f"over the last {self.gauge.samples.maxlen * self.gauge.spacing:g} m: doors will "
                               f"not be found (leave corridor_width unset to use the measured width)")

    def _no_corridor(self, scan: LaserScan) -> str:
        width = self.p.corridor_width
        within = f"as wide as eqs. 6 and 7 allow for corridor_width {width:g} m (leave it unset to measure " \
                 f"the width)" if width is not None else f"up to max_corridor_width {self.p.max_corridor_width:g} m wide"
        return (f"no corridor direction in a full turn: no pair of opposite no-return scan areas {within}; paper "
                f"001 finds the corridor from them, and a corridor shorter than the laser's range_max "
                f"{scan.range_max:g} m has none")

    def _give_up(self, why: str) -> Command:
        self.gave_up = why
        self._notes.append(f"gave up: {why}")
        return Command(0.0, 0.0, note="gave up")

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
            if s.last_turn_around is not None and self.travelled - s.last_turn_around < p.end_distance:
                return self._give_up(f"boxed in at odom ({x:.2f}, {y:.2f}): a wall within end_distance "
                                     f"{p.end_distance:g} m ahead both ways along the corridor")
            s.last_turn_around = self.travelled
            s.target_yaw, s.mode = wrap_angle(s.direction + math.pi), "turn_around"
            return Command(0.0, p.turn_rate, note="corridor end")
        heading_error = wrap_angle(s.direction - yaw)
        lateral = 0.0
        if reading.kind == "corridor" and reading.d_left is not None:
            left, right = (reading.d_left, reading.d_right) if _same_sense(reading.axis, s.direction - yaw) \
                else (reading.d_right, reading.d_left)
            lateral = (left - right) / 2  # > 0: the middle is to the left
        omega = p.heading_gain * heading_error + p.centring_gain * lateral
        door_here = reading.kind in ("door", "elevator")
        if door_here or s.mode == "centre":  # centring goes on through a scan that lost the corridor
            if door_here and s.mode != "centre":  # the cut holds while centring on one door
                s.depth_cut = self._depth_cut(reading)
            recesses = _recesses(scan, wrap_angle(s.direction - yaw), s.depth_cut / 2)
            if not recesses:
                self._no_recess_seen(reading, x, y)
            else:
                s.no_recess_since = None
                new = [r for r in recesses if r[1] > -r[3] / 2 and not self._visited(r, x, y)]  # not passed
                if new:
                    return self._door_step(min(new, key=lambda r: abs(r[1])), x, y, heading_error)
        else:
            s.no_recess_since = None
        s.mode = "cruise"
        return Command(p.speed, max(-p.turn_rate, min(p.turn_rate, omega)), note="cruise")

    def _depth_cut(self, reading: AreaReading) -> float:
        """How far behind the wall a beam must reach to be in a recess: d_door as given,
        else the recess the side sums read here (at least min_door_depth)."""
        model = self.model
        if model.door_depth is not None:
            return model.door_depth
        return max(self.p.min_door_depth, reading.side_sum - model.width)

    def _visited(self, recess: tuple[int, float, float, float], x: float, y: float) -> bool:
        """The recess is the one last stopped at: its centre within half that one's width."""
        last = self.s.last_door
        if last is None:
            return False
        cx, cy = x + recess[1] * math.cos(self.s.direction), y + recess[1] * math.sin(self.s.direction)
        return math.hypot(cx - last[0], cy - last[1]) < last[2] / 2

    def _door_step(self, recess: tuple[int, float, float, float], x: float, y: float,
                   heading_error: float) -> Command:
        """Beside a door or elevator: stop and face it once in front of its centre, else
        creep toward the centre."""
        s, p = self.s, self.p
        side, offset, depth, width = recess
        if abs(offset) <= p.centre_tolerance:
            where = f"odom ({x:.2f}, {y:.2f}) on the {'left' if side > 0 else 'right'}"
            s.last_door = (x + offset * math.cos(s.direction), y + offset * math.sin(s.direction), width)
            if not p.min_door_width <= width <= p.max_door_width:
                self._notes.append(f"recess at {where}: {depth:.2f} m deep, {width:.2f} m wide, outside "
                                   f"min_door_width {p.min_door_width:g} m .. max_door_width "
                                   f"{p.max_door_width:g} m: not a door, passed by")
                s.mode = "cruise"
                return Command(p.speed, p.heading_gain * heading_error, note="passing a recess")
            self.doors.append((x, y, depth, width))
            self._notes.append(f"door at {where}: {depth:.2f} m deep, {width:.2f} m wide"
                               f" (corridor {self.model.width:.2f} m)")
            s.door_side = side
            s.target_yaw = wrap_angle(s.direction + side * math.pi / 2 + math.radians(p.capture_offsets_deg[0]))
            s.captures_left = list(p.capture_offsets_deg)
            s.mode = "face"
            return Command(0.0, 0.0, note="at a door")
        s.mode = "centre"
        v = math.copysign(min(p.approach_speed, max(0.03, abs(offset))), offset)
        return Command(v, p.heading_gain * heading_error, note="centring on a door")

    def _no_recess_seen(self, reading: AreaReading, x: float, y: float) -> None:
        """Side sums read a door but no recess is seen beside the robot: a note once the
        robot has gone NO_RECESS_TRAVEL on like that (a missed door, or a wrong model)."""
        s = self.s
        if s.no_recess_since is None:
            s.no_recess_since = self.travelled
        elif self.travelled - s.no_recess_since >= NO_RECESS_TRAVEL:
            s.no_recess_since = math.inf  # noted: not again until the reading changes
            self._notes.append(f"no door found where the side sums read one, at odom ({x:.2f}, {y:.2f}): "
                               f"d_left + d_right = {reading.side_sum:.2f} m against a corridor of "
                               f"{self.model.width:.2f} m, but no recess beside the robot")



def _same_sense(axis: float, direction: float) -> bool:
    return abs(wrap_angle(axis - direction)) < math.pi / 2


def _range_at(scan: LaserScan, angle: float, half_width: float = math.radians(5)) -> float | None:
    index, _ = beams.near(scan, angle, half_width)
    r = np.asarray(scan.ranges, dtype=float)[index]
    sel = np.isfinite(r)
    return float(np.min(r[sel])) if sel.any() else None


def _recesses(scan: LaserScan, direction: float, depth_cut: float) -> list[tuple[int, float, float, float]]:
    """The recesses beside the robot, each as its side (+1 left, -1 right of the travel
    direction), how far its centre is ahead (+) or behind (-) along it, its depth behind
    the plain wall and its width [m]; beams that reach depth_cut behind the wall line
    (`_wall_line`). Each run of consecutive beams behind it is one recess."""
    along, across, ok = _beside(scan, direction)
    found = []
    for side in (+1, -1):
        lateral = side * across
        near = ok & (lateral > 0) & (np.abs(along) < ALONG_WINDOW + WALL_REACH)
        if near.sum() < MIN_RECESS_BEAMS:
            continue
        behind = lateral - _wall_line(along[near], lateral[near], along)
        deep = near & (np.abs(along) < ALONG_WINDOW) & (behind > depth_cut)
        for run in _beam_runs(deep):
            if len(run) < MIN_RECESS_BEAMS:
                continue
            lo, hi = float(along[run].min()), float(along[run].max())
            if hi - lo > 2 * ALONG_WINDOW - 0.1:
                continue  # fills the window: the wall steps back (a widening), no recess
            found.append((side, (lo + hi) / 2, beams.median(behind[run]), hi - lo))
    return found


def wall_width(scan: LaserScan, axis: float) -> float | None:
    """The corridor's width at the robot from one scan: the distances of the two wall lines
    perpendicular to `axis` (laser frame), so a door beside the robot does not widen it."""
    along, across, ok = _beside(scan, axis)
    total = 0.0
    for side in (+1, -1):
        lateral = side * across
        near = ok & (lateral > 0) & (np.abs(along) < ALONG_WINDOW + WALL_REACH)
        if near.sum() < MIN_RECESS_BEAMS:
            return None
        total += float(_wall_line(along[near], lateral[near], np.zeros(1))[0])
    return total


def _beside(scan: LaserScan, direction: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Each beam's end along and across `direction` (laser frame, across > 0 to the left),
    and which beams returned."""
    r = np.asarray(scan.ranges, dtype=float)
    a = scan.angle_min + scan.angle_increment * np.arange(len(r))
    ok = np.isfinite(r)
    rel = a - direction
    reach = np.where(ok, r, 0.0)
    return reach * np.cos(rel), reach * np.sin(rel), ok


def _wall_line(along: np.ndarray, lateral: np.ndarray, at: np.ndarray) -> np.ndarray:
    """The plain wall's lateral distance at `at`: a line through the nearest common lateral
    distance (recesses only lie behind the wall, so doors of any width, even doors that
    cover most of a wall, do not move it; a heading a degree off the wall tilts it by
    centimetres over the window, hence a line)."""
    level = _wall_level(along, lateral)
    on = np.abs(lateral - level) <= 2 * WALL_TOLERANCE
    if np.count_nonzero(on) < MIN_RECESS_BEAMS or np.ptp(along[on]) < 0.5:
        return np.full_like(at, level)
    for _ in range(2):
        slope, offset = _line_fit(along[on], lateral[on])
        on = np.abs(lateral - (offset + slope * along)) <= WALL_TOLERANCE
        if np.count_nonzero(on) < MIN_RECESS_BEAMS:
            break
    return offset + slope * at


def _line_fit(x: np.ndarray, y: np.ndarray) -> tuple[float, float]:
    """Least-squares (slope, offset) of y on x, in closed form (np.polyfit's line to rounding,
    without its SVD: this runs on every scan; tests/test_moving_strategy_speed.py)."""
    mx, my = x.sum() / len(x), y.sum() / len(y)
    dx = x - mx
    sxx = float(dx @ dx)
    if sxx == 0.0:  # one along position: polyfit's least-norm answer
        slope, offset = np.polyfit(x, y, 1)
        return float(slope), float(offset)
    slope = float(dx @ (y - my)) / sxx
    return slope, float(my - slope * mx)


def _wall_level(along: np.ndarray, lateral: np.ndarray) -> float:
    """The nearest lateral distance held by WALL_SHARE of the beams whose beams reach along
    the wall nearly as far as any level's do (WALL_EXTENT of the widest): the wall runs the length of the window, seen
    between doors and past objects, while a bench, a cart or a person beside it spans only
    its own length, and a door surface behind the wall line is farther away."""
    levels = np.unique(np.round(lateral / WALL_TOLERANCE)) * WALL_TOLERANCE
    # a level's members: the beams within 1.5 tolerances of it; along is finite (_beside), so
    # their extent is their spread along (compiled: tests/test_table3_speed.py has the numpy table)
    need = float(max(MIN_RECESS_BEAMS, WALL_SHARE * len(lateral)))
    return float(levels[wall_level_index(along, lateral, levels, 1.5 * WALL_TOLERANCE, need, WALL_EXTENT)])


def _beam_runs(mask: np.ndarray) -> list[np.ndarray]:
    """Index arrays of the runs of consecutive True beams, joined across the scan's wrap."""
    if not mask.any():
        return []
    shift = int(np.argmin(mask)) if not mask.all() else 0  # start the walk at a False beam
    labels, count = ndimage.label(np.roll(mask, -shift))
    return [(np.nonzero(labels == k)[0] + shift) % len(mask) for k in range(1, count + 1)]
