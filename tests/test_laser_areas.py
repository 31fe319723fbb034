"""Laser area analysis (paper 001 sec. 3.1) on the twin's RPLIDAR scans in the corridor."""

import math

import pytest

from stack.text.laser_areas import CorridorModel, analyse, invalid_areas, width_bounds
from twin.presets import preset
from twin.robots import robot_profile, with_lidar
from twin.sim import Simulation

MODEL = CorridorModel(width=1.85, door_depth=0.15)  # paper 001; epsilon = d_door / 4


def scan_at(x, y=0.925, yaw=0.0, seed=0):
    profile = with_lidar(robot_profile("kobuki"), range_max=8.0)  # paper 001 measured 8 m
    with Simulation(preset("paper001_corridor"), profile, (x, y, yaw), seed=seed) as sim:
        scans = []
        while len(scans) < 2:
            scans += sim.step(0.0, 0.0).scans
    return scans[-1]


def test_bounds_of_eqs_6_and_7():
    lo, hi = width_bounds(MODEL, 8.0)
    assert math.degrees(lo) == pytest.approx(6.64, abs=0.01)
    assert math.degrees(hi) == pytest.approx(13.37, abs=0.01)


@pytest.mark.parametrize("x, kind", [(5.575, "corridor"), (3.0, "door"), (28.75, "door"), (51.6, "elevator"),
                                     (31.3, "corridor")])
def test_door_and_elevator_areas(x, kind):
    reading = analyse(scan_at(x), MODEL)
    assert reading.kind == kind
    # both corridor ends beyond D_max = 8 m: two opposite invalid areas (Algorithm 1, step 11)
    assert reading.along_corridor == (8.0 < x < 53.2 - 8.0)


@pytest.mark.parametrize("yaw_deg", [0.0, 37.0, 90.0, -150.0])
def test_corridor_direction_in_the_laser_frame(yaw_deg):
    reading = analyse(scan_at(20.0, yaw=math.radians(yaw_deg)), MODEL)
    expected = -math.radians(yaw_deg)  # the corridor runs along world x
    diff = math.atan2(math.sin(reading.axis - expected), math.cos(reading.axis - expected))
    assert min(abs(diff), math.pi - abs(diff)) < math.radians(2)
    assert reading.side_sum == pytest.approx(1.85, abs=0.02)


def test_off_centre_robot_still_reads_the_corridor_width():
    reading = analyse(scan_at(20.0, y=0.4), MODEL)
    assert reading.kind == "corridor"
    assert sorted([reading.d_left, reading.d_right]) == pytest.approx([0.4, 1.45], abs=0.02)


def test_near_an_end_wall_one_invalid_area_is_left():
    areas = invalid_areas(scan_at(2.0))  # the west end wall is 2 m away: no invalid area that way
    assert len(areas) == 1


def _invalid_areas_walked(scan):
    """The former invalid_areas, the oracle: the mask rolled to start at a returning beam, edges walked."""
    import numpy as np

    from stack.text.laser_areas import MIN_AREA_BEAMS, InvalidArea
    r = np.asarray(scan.ranges, dtype=float)
    none = np.isposinf(r)
    n = len(r)
    if n == 0 or not none.any():
        return []
    full_circle = abs(n * scan.angle_increment - 2 * math.pi) < 1.5 * scan.angle_increment
    if none.all():
        return [InvalidArea(scan.angle_min, n * scan.angle_increment)]
    shift = int(np.argmin(none)) if full_circle and none[0] and none[-1] else 0
    edges = np.diff(np.concatenate([[0], np.roll(none, -shift).astype(int), [0]]))
    starts, ends = np.nonzero(edges == 1)[0], np.nonzero(edges == -1)[0]
    return [InvalidArea(scan.angle_min + ((s + shift) % n) * scan.angle_increment, (e - s) * scan.angle_increment)
            for s, e in zip(starts, ends, strict=True) if e - s >= MIN_AREA_BEAMS]


def test_invalid_areas_are_the_walked_runs_bit_for_bit():
    """Random no-return masks over full-circle and partial scans, runs at either end and across
    the wrap included: the same areas, values and types, in the same order, as the oracle."""
    from dataclasses import replace

    import numpy as np
    from hypothesis import given, settings
    from hypothesis import strategies as st

    base = scan_at(12.0)

    @settings(max_examples=300, deadline=None)
    @given(st.lists(st.booleans(), min_size=1, max_size=60), st.integers(1, 20), st.booleans(),
           st.floats(-math.pi, math.pi))
    def check(pattern, stretch, full, angle_min):
        mask = np.repeat(np.array(pattern), stretch)
        n = len(mask)
        inc = 2 * math.pi / n if full else math.radians(0.45)
        ranges = np.where(mask, np.inf, 3.0).astype(np.float32)
        scan = replace(base, ranges=ranges, angle_min=angle_min, angle_increment=inc)
        got, want = invalid_areas(scan), _invalid_areas_walked(scan)
        assert got == want
        assert [(type(a.start), type(a.width)) for a in got] == [(type(a.start), type(a.width)) for a in want]

    check()
    assert invalid_areas(base) == _invalid_areas_walked(base) and invalid_areas(base)
