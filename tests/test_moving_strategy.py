"""Paper 001's Algorithm 1 driving the twin: it stops in front of door centres, faces the
doors, takes three captures each, and the captures read back as the right room numbers."""

import math

import pytest

from stack.text.doorplate_reader import DoorplateReader, vote
from twin.geometry import floor_geometry
from twin.presets import preset
from harness.scenario.loader import load_scenario
from harness.scenario.runner import run_scenario

SCENARIO = """
name: strategy_two_doors
world: {preset: paper001_corridor}
robot: {name: kobuki, lidar: {range_max: 8.0}}
stack: {method: dead_reckoning}
start: {pose: {x: 10.0, y: 0.8, yaw_deg: 10}, initial_pose_known: true}
script:
  - strategy: {name: paper001_moving, params: {doors: 2}}
duration_limit: 150
expect:
  run: [{metric: iterations, ">=": 1, source: "the run is scored"}]
"""


@pytest.fixture(scope="module")
def result(tmp_path_factory):
    path = tmp_path_factory.mktemp("strategy") / "s.yaml"
    path.write_text(SCENARIO)
    return run_scenario(load_scenario(path), seed=1)


def test_three_captures_at_each_of_two_doors(result):
    assert len(result.captures) == 6


def test_captures_are_taken_facing_the_door_centre(result):
    plates = {t.text: t for t in floor_geometry(preset("paper001_corridor"), 5).texts}
    for (_, _), truth in result.captures:
        nearest = min(plates.values(), key=lambda t: abs(t.centre[0] - truth.x))
        assert abs(truth.x - nearest.centre[0]) < 0.05  # in front of the door's centre
        facing = math.atan2(math.sin(truth.yaw - math.pi / 2), math.cos(truth.yaw - math.pi / 2))
        assert abs(facing) < math.radians(5)  # turned toward the doors' wall (+y)


def test_the_captures_read_as_the_doors_passed(result):
    reader = DoorplateReader()
    texts = [reader.read(image).text for (image, _), _ in result.captures]
    reader.close()
    answers = [vote(texts[i:i + 3]) for i in (0, 3)]
    plates = {t.text: t for t in floor_geometry(preset("paper001_corridor"), 5).texts}
    expected = [min(plates.values(), key=lambda t: abs(t.centre[0] - truth.x)).text
                for _, truth in (result.captures[0], result.captures[3])]
    assert answers == expected


def test_unknown_strategy_is_refused(tmp_path):
    from harness.scenario.operator import ScriptError
    path = tmp_path / "bad.yaml"
    path.write_text(SCENARIO.replace("paper001_moving", "wander"))
    with pytest.raises(ScriptError, match="strategy.name 'wander': unknown behaviour"):
        run_scenario(load_scenario(path), seed=0)
