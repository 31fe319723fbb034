"""Paper 001's moving strategy in buildings that are not paper 001's: it measures the
corridor width from the laser, finds doors of any depth and width by their recess, says
what it found in /events, and fails the run with the reason when it cannot go on."""

import math
import re

import numpy as np
import pytest

from harness.scenario.loader import load_scenario
from harness.scenario.operator import ScriptError
from harness.scenario.runner import run_scenario
from stack.text.corridor_gauge import CorridorGauge, narrowest_cluster

PAPER_CORRIDOR = """
name: strategy_in_{width}_m
world: {{preset: paper001_corridor, overrides: {{floors: [5], corridor: {{width: {width}}}}}, floor: 5}}
robot: {{name: kobuki, lidar: {{range_max: 8.0}}}}
stack: {{method: dead_reckoning}}
start: {{pose: {{x: 10.0, y: {y}, yaw_deg: 10}}, initial_pose_known: true}}
script:
  - strategy: {{name: paper001_moving, params: {{doors: {doors}, max_time: {max_time} {extra}}}}}
duration_limit: 200
expect:
  run: [{{metric: iterations, ">=": 1, source: "the run is scored"}}]
"""

BUILDING = """
name: doors_of_many_sizes
world:
  spec:
    name: many_sizes
    floors: [1]
    corridor:
      length: {length}
      width: 2.4
      door_side: right
      doors:
{doors}
{clutter}robot: {{name: kobuki, lidar: {{range_max: 8.0}}}}
stack: {{method: dead_reckoning}}
start: {{pose: {{x: 2.0, y: 1.0, yaw_deg: 0}}, initial_pose_known: true}}
script:
  - strategy: {{name: paper001_moving, params: {{doors: {visits}, max_time: 250}}}}
duration_limit: 300
expect:
  run: [{{metric: iterations, ">=": 1, source: "the run is scored"}}]
"""

MIXED = [(4.0, 0.8, 0.10), (9.0, 1.2, 0.25), (14.0, 1.0, 0.40), (19.0, 0.9, 0.15)]  # position, width, depth


def _run(tmp_path, text, seed=0):
    path = tmp_path / "s.yaml"
    path.write_text(text)
    return run_scenario(load_scenario(path), seed=seed)


def _building(doors, visits, length=30.0, clutter=()):
    rows = "\n".join(f"        - {{position: {x}, width: {w}, depth: {d}}}" for x, w, d in doors)
    boxes = "".join(f"      - {{kind: box, centre: [{x}, {y}], size: [{sx}, {sy}], height: {h}}}\n"
                    for x, y, sx, sy, h in clutter)
    return BUILDING.format(length=length, doors=rows, visits=visits, clutter=f"    clutter:\n{boxes}" if boxes else "")


def _notes(result, pattern):
    return [m for e in result.record.events if e.kind == "behaviour" and (m := re.search(pattern, e.detail))]


def _facing_doors(result, positions):
    """Each visit's middle capture: in front of a door centre (5 cm) and facing the door wall."""
    for _, truth in result.captures[1::3]:
        assert min(abs(truth.x - x) for x in positions) < 0.05


@pytest.mark.parametrize("width", [1.6, 2.2])
def test_a_corridor_of_another_width_is_measured_and_its_doors_visited(tmp_path, width):
    """Before: with paper 001's 1.85 m as the default, the 2.2 m corridor stalled (0.75 m in
    150 s) and the 1.6 m one drove past every door."""
    result = _run(tmp_path, PAPER_CORRIDOR.format(width=width, y=width / 2, doors=2, max_time=150, extra=""))
    assert result.verdict, result.failures
    assert len(result.captures) == 6
    _facing_doors(result, [3.0 + 5.15 * k for k in range(10)])
    found = _notes(result, r"door at .* ([\d.]+) m deep, ([\d.]+) m wide \(corridor ([\d.]+) m\)")
    assert len(found) == 2
    for m in found:
        assert float(m[3]) == pytest.approx(width, abs=0.03)
        assert (float(m[1]), float(m[2])) == pytest.approx((0.15, 0.90), abs=0.03)


def test_doors_of_different_depths_and_widths_are_measured_at_each_visit(tmp_path):
    result = _run(tmp_path, _building(MIXED, visits=4))
    assert result.verdict, result.failures
    found = _notes(result, r"door at .* on the right: ([\d.]+) m deep, ([\d.]+) m wide")
    measured = [v for m in found for v in (float(m[1]), float(m[2]))]
    assert measured == pytest.approx([v for _, w, d in MIXED for v in (d, w)], abs=0.03)
    _facing_doors(result, [x for x, _, _ in MIXED])


def test_clutter_along_the_walls_neither_makes_doors_nor_hides_them(tmp_path):
    """A 1.5 m bench and a bin against the far wall, a cabinet on the door wall between doors."""
    clutter = [(6.5, 2.2, 1.5, 0.4, 0.45), (11.5, 2.2, 0.4, 0.4, 0.8), (16.0, 0.15, 0.6, 0.3, 0.7)]
    result = _run(tmp_path, _building(MIXED, visits=4, clutter=clutter))
    assert result.verdict, result.failures
    _facing_doors(result, [x for x, _, _ in MIXED])
    assert len(_notes(result, r"door at ")) == 4 and not _notes(result, "recess at|no door found")


def test_doors_covering_most_of_a_wall_are_visited_one_after_the_other(tmp_path):
    """Twelve 1.2 m doors 1.5 m apart: 80 % of the wall is door, 0.3 m of wall between."""
    doors = [(4.0 + 1.5 * k, 1.2, 0.15) for k in range(12)]
    result = _run(tmp_path, _building(doors, visits=4))
    assert result.verdict, result.failures
    xs = [truth.x for _, truth in result.captures[1::3]]
    assert xs == pytest.approx([4.0, 5.5, 7.0, 8.5], abs=0.05)


def test_a_corridor_shorter_than_the_laser_range_gives_up_with_the_reason(tmp_path):
    result = _run(tmp_path, _building(MIXED[:1], visits=1, length=6.0))
    assert not result.verdict
    assert any("gave up: no corridor direction in a full turn" in f and "range_max 8 m" in f
               for f in result.failures)
    assert _notes(result, "gave up: no corridor direction")


def test_a_given_width_the_laser_contradicts_fails_the_run_and_says_so(tmp_path):
    result = _run(tmp_path, PAPER_CORRIDOR.format(width=2.2, y=1.1, doors=2, max_time=150,
                                                  extra=", corridor_width: 1.85, door_depth: 0.15"))
    assert not result.verdict
    assert any("as wide as eqs. 6 and 7 allow for corridor_width 1.85 m" in f for f in result.failures)


def test_a_step_limit_before_the_goal_fails_the_run(tmp_path):
    result = _run(tmp_path, PAPER_CORRIDOR.format(width=1.85, y=0.925, doors=3, max_time=20, extra=""))
    assert not result.verdict
    assert any(re.search(r"script\[0\] \(strategy paper001_moving\) reached max_time 20 before its goal: "
                         r"visit 3 door\(s\) \([0-2] visited\)", f) for f in result.failures)


def test_a_behaviour_that_makes_no_progress_fails_with_a_stall_event(tmp_path, monkeypatch):
    """A behaviour (the team's own, through a module path) that stands still: after 30 s a
    stall event, and the run fails with it."""
    monkeypatch.syspath_prepend(str(__import__("pathlib").Path(__file__).parent / "plugin_package"))
    text = PAPER_CORRIDOR.format(width=1.85, y=0.925, doors=1, max_time=60, extra="").replace(
        "{name: paper001_moving, params: {doors: 1, max_time: 60 }}",
        "{name: 'team_localizer.behaviours:DriveScans', params: {scans: 100000, speed: 0.0, max_time: 60}}")
    result = _run(tmp_path, text)
    assert not result.verdict and result.metrics["distance_travelled"] < 0.1
    stalls = [e for e in result.record.events if e.kind == "stall"]
    assert len(stalls) == 1 and "made no progress" in stalls[0].detail
    assert any(f.startswith("stalled at t=") for f in result.failures)


@pytest.mark.parametrize("params, message", [
    ("corridor_width: -1", "params.corridor_width: must be a number above 0 and at most 1000 or null"),
    ("speed: .nan", "params.speed: must be a number above 0"),
    ("settle_scans: 2.5", "params.settle_scans: must be an int"),
    ("capture_offsets_deg: []", "params.capture_offsets_deg: must be a non-empty list"),
])
def test_bad_strategy_parameters_are_refused_naming_the_field(tmp_path, params, message):
    text = PAPER_CORRIDOR.format(width=1.85, y=0.925, doors=1, max_time=60, extra=", " + params)
    with pytest.raises(ScriptError, match=re.escape(f"script[0].strategy.{message}")):
        _run(tmp_path, text)


def test_the_width_is_the_narrowest_common_side_sum():
    rng = np.random.default_rng(0)
    wall, door, person = rng.normal(2.0, 0.01, 25), rng.normal(2.15, 0.01, 75), rng.normal(1.2, 0.01, 15)
    assert narrowest_cluster(np.r_[wall, door], 0.2, 0.03) == pytest.approx(2.0, abs=0.01)  # doors on 75 %
    assert narrowest_cluster(np.r_[wall, door, person], 0.2, 0.03) == pytest.approx(2.0, abs=0.01)


def test_the_gauge_samples_by_travel_not_by_time():
    gauge = CorridorGauge(spacing=0.05, min_travel=1.0)  # a width only after 1 m of samples
    for _ in range(500):
        gauge.add(0.0, 2.3)  # standing in front of a door: one sample
    assert len(gauge.samples) == 1 and gauge.width is None
    for k in range(1, 40):
        gauge.add(k * 0.05, 2.0)
    assert gauge.width == pytest.approx(2.0)
    gauge.add(3.0, math.nan)
    assert len(gauge.samples) == 40
