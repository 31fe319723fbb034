"""Laser area analysis of paper 001, sec. 3.1: where along a corridor the robot is.

From one 360-degree scan:
- invalid scan areas: runs of beams with no return (REP 117 +inf). In a long corridor two
  of them lie opposite each other along the corridor, each as wide as the corridor seen
  from D_max away: between theta_min = arcsin(w / (2 D_max)) (eq. 6) and
  theta_max = arcsin(w / D_max) (eq. 7), read here as the bounds of an area's full width
  (on the centre line it is 2 arcsin(w / 2 D_max), against a wall arcsin(w / D_max));
- the corridor direction: the axis through the invalid areas' centres;
- the door test (eqs. 3 to 5): d_left + d_right against w, w + d_door, w + 2 d_door, with
  epsilon = d_door / 4 (paper: 0.05 m), so the robot knows when it passes a door or the
  elevator.

The paper gives w and d_door as known numbers of its building. A `CorridorModel` may
leave them unknown (None) while they are being measured (`corridor_gauge.py`): the axis is
then found from any two opposite invalid areas up to `max_width` wide, and with `recess`
set any side-sum excess in that range reads as a door (doors of other depths than the
first, a building whose depths nobody wrote down).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from stack.core.se2 import wrap_angle
from stack.msgs import LaserScan
from stack.text import beams
from stack.text.scan_kernels import no_return_runs

SIDE_WINDOW = math.radians(3.0)  # beams within this of +-90 deg from the axis measure a side
AREA_TOLERANCE_BEAMS = 2  # an invalid area's width is known to about a beam at each edge
MIN_AREA_BEAMS = 2


@dataclass(frozen=True)
class CorridorModel:
    width: float | None  # w_corridor [m]; None: not known yet
    door_depth: float | None  # d_door [m]; None: not known yet
    epsilon: float | None = None  # default d_door / 4, as the paper sets it
    recess: tuple[float, float] | None = None  # side-sum excess [m] that reads as a door whatever d_door is
    max_width: float = 5.0  # widest corridor looked for while w is unknown [m]

    @property
    def threshold(self) -> float:
        if self.epsilon is not None:
            return self.epsilon
        if self.door_depth is not None:
            return self.door_depth / 4
        return self.recess[0] / 2 if self.recess else 0.0


@dataclass(frozen=True)
class InvalidArea:
    start: float  # angle of its first beam in the laser frame [rad]
    width: float  # angular width [rad]

    @property
    def centre(self) -> float:
        return wrap_angle(self.start + self.width / 2)


@dataclass(frozen=True)
class AreaReading:
    kind: str  # corridor | door | elevator | unknown
    axis: float | None  # corridor direction in the laser frame [rad], one of its two senses
    d_left: float | None
    d_right: float | None
    invalid_areas: tuple[InvalidArea, ...]
    along_corridor: bool  # two opposite invalid areas within the eq. 6 / 7 bounds

    @property
    def side_sum(self) -> float | None:
        return None if self.d_left is None or self.d_right is None else self.d_left + self.d_right


def invalid_areas(scan: LaserScan) -> list[InvalidArea]:
    """Runs of no-return beams (+inf), joined across the wrap of a 360-degree scan."""
    r = np.asarray(scan.ranges, dtype=float)
    n = len(r)
    if n == 0:
        return []
    full_circle = abs(n * scan.angle_increment - 2 * math.pi) < 1.5 * scan.angle_increment
    # each run's first beam and its length, in beam order, compiled (this runs on every scan;
    # tests/test_laser_areas.py keeps the walk from the first returning beam as the oracle)
    starts, lengths, count = no_return_runs(r, full_circle)
    if count == 0:
        return []
    if count == n:
        return [InvalidArea(scan.angle_min, n * scan.angle_increment)]
    keep = lengths >= MIN_AREA_BEAMS
    return [InvalidArea(scan.angle_min + first * scan.angle_increment, length * scan.angle_increment)
            for first, length in zip(starts[keep], lengths[keep], strict=True)]


def width_bounds(model: CorridorModel, max_range: float, recesses: bool = False) -> tuple[float, float]:
    """theta_min and theta_max of eqs. 6 and 7 (while w is unknown: any width up to max_width);
    `recesses`: theta_max for walls D_max away that are recessed by up to recess[1]."""
    if model.width is None:
        return 0.0, math.asin(min(1.0, model.max_width / max_range))
    widest = model.width + (model.recess[1] if recesses and model.recess is not None else 0.0)
    return math.asin(min(1.0, model.width / (2 * max_range))), math.asin(min(1.0, widest / max_range))


def analyse(scan: LaserScan, model: CorridorModel) -> AreaReading:
    areas = invalid_areas(scan)
    fitting = _fitting(areas, model, scan, recesses=False)
    if not fitting and model.recess is not None:  # doors at D_max widen the areas past eq. 7's bound
        fitting = _fitting(areas, model, scan, recesses=True)
    axis = None
    along = False
    if len(fitting) >= 2:
        a, b = sorted(fitting, key=lambda x: -x.width)[:2]
        gap = abs(wrap_angle(a.centre - b.centre))
        if abs(gap - math.pi) < math.radians(10):
            along = True
            axis = math.atan2(math.sin(a.centre) - math.sin(b.centre), math.cos(a.centre) - math.cos(b.centre))
    elif len(fitting) == 1:
        axis = fitting[0].centre
    if axis is None:
        return AreaReading("unknown", None, None, None, tuple(areas), False)
    d_left = _side_distance(scan, axis + math.pi / 2)
    d_right = _side_distance(scan, axis - math.pi / 2)
    return AreaReading(classify(d_left, d_right, model), axis, d_left, d_right, tuple(areas), along)


def _fitting(areas: list[InvalidArea], model: CorridorModel, scan: LaserScan, recesses: bool) -> list[InvalidArea]:
    """The invalid areas within eqs. 6 and 7's bounds, give or take a beam at each edge."""
    lo, hi = width_bounds(model, scan.range_max, recesses)
    slack = AREA_TOLERANCE_BEAMS * scan.angle_increment
    return [a for a in areas if lo - slack <= a.width <= hi + slack]


def classify(d_left: float | None, d_right: float | None, model: CorridorModel) -> str:
    """Eqs. 3 to 5; then, with `model.recess`, any excess in its range is a door."""
    if d_left is None or d_right is None or model.width is None:
        return "unknown"
    total, eps = d_left + d_right, model.threshold
    expected = [("corridor", model.width)]
    if model.door_depth is not None:
        expected += [("door", model.width + model.door_depth), ("elevator", model.width + 2 * model.door_depth)]
    for kind, value in expected:
        if abs(total - value) <= eps:
            return kind
    if model.recess is not None and model.recess[0] <= total - model.width <= model.recess[1]:
        return "door"
    return "unknown"


def _side_distance(scan: LaserScan, direction: float) -> float | None:
    """Perpendicular distance to the wall in `direction`: the median over the beams within
    SIDE_WINDOW of it, each projected onto it."""
    index, off = beams.near(scan, direction, SIDE_WINDOW)
    r = np.asarray(scan.ranges, dtype=float)[index]
    sel = np.isfinite(r)
    if not sel.any():
        return None
    return beams.median(r[sel] * np.cos(off[sel]))
