"""Scenario files: the examples load, the docs' examples load, and every kind of mistake
is refused with a ScenarioError naming the file, the line and the field."""

from __future__ import annotations

import math
import re
import textwrap
from pathlib import Path

import pytest

from twin.odometry import Calibration
from harness.scenario import (RUN_METRICS, SWEEP_METRICS, CameraOff, DriveStep, GotoStep, Kidnap, LidarDropout,
                           LidarNoiseBurst, OdometrySlip, RotateStep, Scenario, ScenarioError, StrategyStep,
                           Trigger, WaitStep, load_scenario)
from twin.world_spec import WorldSpec

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = sorted((ROOT / "scenarios").glob("*.yaml"))
DOCS = ROOT / "docs" / "scenarios.md"

# A valid scenario touching every section; the tests break one line at a time.
# Line numbers (1-based) are noted where tests point at them.
BASE = """\
name: base
description: a valid scenario to break
world:
  preset: paper001_corridor
  overrides: {floors: [5, 6]}
  floor: 5
robot:
  name: kobuki
  lidar: {range_max: 8.0}
  calibration: {wheel_radius_error: 0.01}
  camera: true
stack: {method: dead_reckoning, params: {variance_per_metre: 0.01}}
start:
  pose: {x: 1.0, y: 0.925, yaw_deg: 0}
  initial_pose_known: true
script:
  - drive: {distance: 10.0, speed: 0.5}
  - rotate: {angle_deg: 90, rate_deg_s: 45}
  - goto: {x: 20.0, y: 0.925, speed: 0.5}
  - wait: {duration: 2.0}
events:
  - kidnap: {after_distance: 5.0, x: 30.0, y: 0.925, yaw_deg: 0, floor: 6}
  - lidar_dropout: {at_time: 3.0, duration: 1.0}
  - lidar_noise_burst: {at_time: 3.0, duration: 1.0, scale: 10}
  - camera_off: {at_time: 0.0}
  - odometry_slip: {at_time: 2.0, duration: 1.0, factor: 1.2}
seeds: 3
success: {max_position_error: 0.05, max_heading_error_deg: 0.5}
expect:
  run:
    - {metric: final_position_error, "<=": 0.10, unit: m, source: "goal"}
  sweep:
    - {metric: success_rate, ">=": 0.962, source: "paper 001 Table 3"}
duration_limit: 300
"""
BASE_LINES = BASE.splitlines()


def line_no(prefix: str) -> int:
    """1-based line of BASE that starts (after indentation) with `prefix`."""
    hits = [i + 1 for i, text in enumerate(BASE_LINES) if text.strip().startswith(prefix)]
    assert len(hits) == 1, (prefix, hits)
    return hits[0]


def write(tmp_path: Path, text: str, name: str = "broken.yaml") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def replaced(old: str, new: str) -> str:
    assert BASE.count(old) == 1, old
    return BASE.replace(old, new)


def refused(tmp_path: Path, text: str) -> ScenarioError:
    path = write(tmp_path, text)
    with pytest.raises(ScenarioError) as err:
        load_scenario(path)
    assert str(path) in str(err.value), str(err.value)
    return err.value


def assert_located(err: ScenarioError, line: int, field: str, *fragments: str) -> None:
    text = str(err)
    assert f"broken.yaml:{line}: " in text, text
    assert f"field '{field}'" in text, text
    assert err.line == line and err.field == field, (err.line, err.field, text)
    for fragment in fragments:
        assert fragment in text, (fragment, text)


# ---------------------------------------------------------------------------- what loads
@pytest.mark.parametrize("path", EXAMPLES, ids=[p.stem for p in EXAMPLES])
def test_example_scenarios_load(path):
    scenario = load_scenario(path)
    assert isinstance(scenario, Scenario) and scenario.name == path.stem
    assert isinstance(scenario.world.build(), WorldSpec)
    profile, calibration = scenario.robot.build()
    assert profile.name == scenario.robot.name and isinstance(calibration, Calibration)
    for row in scenario.expand():  # each compared stack states what must hold, with its source
        assert row.script and (row.expect.run or row.expect.sweep)
        assert all(e.source for e in row.expect.run + row.expect.sweep)


def test_the_named_examples_exist_with_their_thresholds():
    names = {p.stem for p in EXAMPLES}
    assert {"corridor_dead_reckoning", "corridor_kidnap_dead_reckoning", "lab_kara_dead_reckoning"} <= names
    dr = load_scenario(ROOT / "scenarios" / "corridor_dead_reckoning.yaml")
    assert dr.robot.name == "kobuki" and dr.world.preset == "paper001_corridor"
    assert dr.stack.method == "dead_reckoning" and dr.start.initial_pose_known
    assert dr.robot.calibration == {"wheel_radius_error": 0.01}
    assert sum(s.distance for s in dr.script if isinstance(s, DriveStep)) == 20.0
    (e,) = dr.expect.run
    assert (e.metric, e.op, e.value, e.unit) == ("final_position_error", "<=", 0.25, "m")
    assert e.source == "goal: 1 % wheel-radius calibration error over 20 m is 0.20 m"

    kidnap = load_scenario(ROOT / "scenarios" / "corridor_kidnap_dead_reckoning.yaml")
    (k,) = kidnap.events
    assert isinstance(k, Kidnap) and k.trigger == Trigger(after_distance=5.0)
    (e,) = kidnap.expect.run
    assert (e.metric, e.op, e.value) == ("final_position_error", ">=", 10.0) and "phenomenon" in e.source

    lab = load_scenario(ROOT / "scenarios" / "lab_kara_dead_reckoning.yaml")
    assert lab.robot.name == "kara" and lab.world.preset == "paper000_lab"
    assert {type(s) for s in lab.script} >= {DriveStep, RotateStep, GotoStep}
    assert [(e.metric, e.op, e.value) for e in lab.expect.run] == [("final_position_error", "<=", 0.3)]


def test_every_field_is_converted(tmp_path):
    s = load_scenario(write(tmp_path, BASE, "base.yaml"))
    assert s.path == tmp_path / "base.yaml" and s.name == "base" and s.seeds == 3 and s.duration_limit == 300
    assert s.world.preset == "paper001_corridor" and s.world.overrides == {"floors": [5, 6]} and s.world.floor == 5
    assert s.world.build().floors == (5, 6)
    assert (s.robot.name, s.robot.lidar, s.robot.camera) == ("kobuki", {"range_max": 8.0}, True)
    profile, calibration = s.robot.build()
    assert profile.lidar.range_max == 8.0 and calibration.wheel_radius_error == 0.01
    assert s.stack.method == "dead_reckoning" and s.stack.params == {"variance_per_metre": 0.01}
    assert s.start.kind == "pose" and s.start.initial_pose_known
    (pose,) = s.start.poses
    assert (pose.name, pose.x, pose.y, pose.yaw, pose.floor) == ("start", 1.0, 0.925, 0.0, None)
    assert s.script == (DriveStep(10.0, 0.5), RotateStep(math.radians(90), math.radians(45)),
                        GotoStep(20.0, 0.925, 0.5, None), WaitStep(2.0))
    kidnap, dropout, burst, camera, slip = s.events
    assert kidnap == Kidnap(Trigger(after_distance=5.0), 30.0, 0.925, 0.0, 6)
    assert dropout == LidarDropout(Trigger(at_time=3.0), 1.0)
    assert burst == LidarNoiseBurst(Trigger(at_time=3.0), 1.0, 10.0)
    assert camera == CameraOff(Trigger(at_time=0.0), None)
    assert slip == OdometrySlip(Trigger(at_time=2.0), 1.0, 1.2)
    assert s.success.max_position_error == 0.05 and s.success.max_heading_error == pytest.approx(math.radians(0.5))
    (run,), (sweep,) = s.expect.run, s.expect.sweep
    assert (run.metric, run.op, run.value, run.unit, run.source) == ("final_position_error", "<=", 0.10, "m", "goal")
    assert run.line == line_no("- {metric: final_position_error")
    assert run.holds(0.05) and not run.holds(0.2) and not run.holds(None) and not run.holds(float("nan"))
    assert (sweep.metric, sweep.op, sweep.value, sweep.unit) == ("success_rate", ">=", 0.962, "")
    assert s.line_of("script[1].rotate.rate_deg_s") == line_no("- rotate:")
    assert s.error("events[0]", "x").line == line_no("- kidnap:")


def test_defaults_and_other_start_kinds(tmp_path):
    minimal = """\
name: minimal
world: {preset: paper000_lab}
robot: {name: kara}
start:
  named:
    - {name: A, x: 1.0, y: 1.25}
    - {name: B, x: 5.0, y: 1.25, yaw_deg: 180, floor: 1}
script:
  - strategy: {name: explore, params: {radius: 2}}
expect:
  run: [{metric: iterations, ">=": 1, source: "goal"}]
"""
    s = load_scenario(write(tmp_path, minimal, "minimal.yaml"))
    assert s.stack.method == "dead_reckoning" and s.stack.params == {}
    assert s.seeds == 1 and s.duration_limit == 600 and s.events == () and s.tags == ()
    assert s.success.max_position_error == 0.05 and not s.start.initial_pose_known
    assert [p.name for p in s.start.poses] == ["A", "B"] and s.start.poses[1].yaw == pytest.approx(math.pi)
    assert s.script == (StrategyStep("explore", {"radius": 2}),)
    assert len(s.expect.run) == 1 and s.expect.sweep == () and s.expect.min_run_pass_rate is None
    assert s.robot.camera is False

    rnd = minimal.replace("""  named:
    - {name: A, x: 1.0, y: 1.25}
    - {name: B, x: 5.0, y: 1.25, yaw_deg: 180, floor: 1}
""", "  random: {x: [1, 10], y: [0.9, 1.5], yaw_deg: [-90, 90]}\n")
    region = load_scenario(write(tmp_path, rnd, "random.yaml")).start.region
    assert (region.x_min, region.x_max, region.y_min, region.y_max) == (1, 10, 0.9, 1.5)
    assert region.yaw == pytest.approx((-math.pi / 2, math.pi / 2)) and region.floor is None
    anyyaw = load_scenario(write(tmp_path, rnd.replace("[-90, 90]", "any"), "any.yaml")).start.region
    assert anyyaw.yaw is None


def test_trigger_needs_exactly_one_condition():
    with pytest.raises(ValueError):
        Trigger()
    with pytest.raises(ValueError):
        Trigger(at_time=1.0, after_distance=2.0)


def _doc_examples() -> list[Path]:
    """The worked examples' files, as docs/scenarios.md names them above their blocks
    (tests/test_doc_examples.py checks that each block is its file)."""
    return [ROOT / name for name in re.findall(r"^`(scenarios/examples/[^`\n]+)`:\n```yaml\n", DOCS.read_text(),
                                               re.MULTILINE)]


def test_docs_examples_load():
    examples = _doc_examples()
    assert len(examples) >= 4  # tracking, global sweep, kidnap, sensor faults
    kinds = set()
    for path in examples:
        s = load_scenario(path)  # in place: their stack.params paths are relative to the file
        s.world.build()
        kinds.add("named-sweep" if s.start.kind == "named" and s.expect.sweep else None)
        kinds.add("kidnap" if any(isinstance(e, Kidnap) for e in s.events) else None)
        kinds.add("faults" if any(isinstance(e, (LidarDropout, OdometrySlip)) for e in s.events) else None)
        kinds.add("tracking" if s.start.initial_pose_known and not s.events else None)
    assert {"named-sweep", "kidnap", "faults", "tracking"} <= kinds


def test_docs_metric_tables_match_the_model():
    docs = DOCS.read_text()
    for metric in list(RUN_METRICS.values()) + list(SWEEP_METRICS.values()):
        assert f"| `{metric.name}` | {metric.unit or '-'} | {metric.meaning} |" in docs, metric.name


# ---------------------------------------------------------------------------- what is refused
def test_wrong_type(tmp_path):
    err = refused(tmp_path, replaced("- drive: {distance: 10.0, speed: 0.5}",
                                     "- drive: {distance: 10.0, speed: fast}"))
    assert_located(err, line_no("- drive:"), "script[0].drive.speed", "must be a positive number", "'fast'")
    err = refused(tmp_path, replaced("initial_pose_known: true", "initial_pose_known: 3"))
    assert_located(err, line_no("initial_pose_known"), "start.initial_pose_known", "true or false")
    err = refused(tmp_path, replaced("seeds: 3", "seeds: 2.5"))
    assert_located(err, line_no("seeds:"), "seeds", "positive integer")
    err = refused(tmp_path, replaced("params: {variance_per_metre: 0.01}", "params: [0.01]"))
    assert_located(err, line_no("stack:"), "stack.params", "must be a mapping, got a list")


def test_non_positive_values(tmp_path):
    err = refused(tmp_path, replaced("- goto: {x: 20.0, y: 0.925, speed: 0.5}",
                                     "- goto: {x: 20.0, y: 0.925, speed: -0.5}"))
    assert str(err).endswith("must be a positive number, got -0.5")
    assert_located(err, line_no("- goto:"), "script[2].goto.speed")
    err = refused(tmp_path, replaced("- wait: {duration: 2.0}", "- wait: {duration: 0}"))
    assert_located(err, line_no("- wait:"), "script[3].wait.duration", "positive")
    err = refused(tmp_path, replaced("seeds: 3", "seeds: 0"))
    assert_located(err, line_no("seeds:"), "seeds", "positive integer, got 0")
    err = refused(tmp_path, replaced("lidar_dropout: {at_time: 3.0, duration: 1.0}",
                                     "lidar_dropout: {at_time: 3.0, duration: -1.0}"))
    assert_located(err, line_no("- lidar_dropout:"), "events[1].lidar_dropout.duration", "positive")
    err = refused(tmp_path, replaced("duration_limit: 300", "duration_limit: 0"))
    assert_located(err, line_no("duration_limit:"), "duration_limit", "positive")


def test_speed_above_the_robots_limit(tmp_path):
    err = refused(tmp_path, replaced("- drive: {distance: 10.0, speed: 0.5}",
                                     "- drive: {distance: 10.0, speed: 0.9}"))
    assert_located(err, line_no("- drive:"), "script[0].drive.speed", "kobuki's top speed 0.7 m/s")
    err = refused(tmp_path, replaced("rate_deg_s: 45", "rate_deg_s: 400"))
    assert_located(err, line_no("- rotate:"), "script[1].rotate.rate_deg_s", "turning limit 180 deg/s")


def test_unknown_key(tmp_path):
    err = refused(tmp_path, replaced("pose: {x: 1.0, y: 0.925, yaw_deg: 0}", "pose: {x: 1.0, y: 0.925, yw_deg: 0}"))
    assert_located(err, line_no("pose:"), "start.pose.yw_deg", "unknown key; allowed: x, y, yaw_deg, floor")
    err = refused(tmp_path, replaced("duration_limit: 300", "duration_limit: 300\nseed: 4"))
    assert_located(err, len(BASE_LINES) + 1, "seed", "unknown key; allowed: name, description")
    err = refused(tmp_path, replaced("lidar: {range_max: 8.0}", "lidar: {range_maximum: 8.0}"))
    assert_located(err, line_no("lidar:"), "robot.lidar.range_maximum",
                   "allowed: range_max, rate_hz, noise_scale, dropout_prob")
    err = refused(tmp_path, replaced("- wait: {duration: 2.0}", "- jump: {height: 2.0}"))
    assert_located(err, line_no("- wait:"), "script[3].jump", "allowed: drive, rotate, goto, wait, strategy")
    err = refused(tmp_path, replaced("duration: 1.0, factor: 1.2}", "duration: 1.0, factor: 1.2, side: left}"))
    assert_located(err, line_no("- odometry_slip:"), "events[4].odometry_slip.side", "unknown key")


def test_duplicate_key(tmp_path):
    err = refused(tmp_path, replaced("seeds: 3", "seeds: 3\nseeds: 4"))
    assert_located(err, line_no("seeds:") + 1, "seeds", "duplicate key")


def test_bad_enum(tmp_path):
    err = refused(tmp_path, replaced("  name: kobuki", "  name: turtlebot"))
    assert str(err).endswith("field 'robot.name': must be one of kara, kobuki, got 'turtlebot'")
    assert_located(err, line_no("name: kobuki"), "robot.name")
    err = refused(tmp_path, replaced("preset: paper001_corridor", "preset: paper002_hall"))
    assert_located(err, line_no("preset:"), "world.preset", "paper000_corridor, paper000_lab, paper001_corridor")


def test_missing_required_field(tmp_path):
    err = refused(tmp_path, replaced("pose: {x: 1.0, y: 0.925, yaw_deg: 0}", "pose: {y: 0.925, yaw_deg: 0}"))
    assert str(err).endswith("field 'start.pose.x': required")
    assert_located(err, line_no("pose:"), "start.pose.x")
    err = refused(tmp_path, replaced("- drive: {distance: 10.0, speed: 0.5}", "- drive: {distance: 10.0}"))
    assert_located(err, line_no("- drive:"), "script[0].drive.speed", "required")
    err = refused(tmp_path, replaced("robot:\n  name: kobuki\n", "robot:\n"))
    assert_located(err, line_no("robot:"), "robot.name", "required")
    err = refused(tmp_path, BASE.replace("name: base\n", "", 1))
    assert_located(err, 1, "name", "required")


def test_bad_trigger(tmp_path):
    both = refused(tmp_path, replaced("- lidar_dropout: {at_time: 3.0, duration: 1.0}",
                                      "- lidar_dropout: {at_time: 3.0, after_distance: 2.0, duration: 1.0}"))
    assert_located(both, line_no("- lidar_dropout:"), "events[1].lidar_dropout",
                   "exactly one trigger", "got at_time and after_distance")
    neither = refused(tmp_path, replaced("- kidnap: {after_distance: 5.0, x: 30.0,", "- kidnap: {x: 30.0,"))
    assert_located(neither, line_no("- kidnap:"), "events[0].kidnap", "exactly one trigger", "got neither")
    late = refused(tmp_path, replaced("- lidar_noise_burst: {at_time: 3.0,", "- lidar_noise_burst: {at_time: 400,"))
    assert_located(late, line_no("- lidar_noise_burst:"), "events[2].lidar_noise_burst.at_time", "duration_limit")
    negative = refused(tmp_path, replaced("- odometry_slip: {at_time: 2.0,", "- odometry_slip: {at_time: -2.0,"))
    assert_located(negative, line_no("- odometry_slip:"), "events[4].odometry_slip.at_time", ">= 0")


def test_camera_event_needs_a_camera(tmp_path):
    err = refused(tmp_path, replaced("  camera: true\n", ""))  # one line less above the events
    assert_located(err, line_no("- camera_off:") - 1, "events[3].camera_off", "robot.camera: true")


def test_bad_expectation(tmp_path):
    run_line = line_no("- {metric: final_position_error")
    none = refused(tmp_path, replaced('"<=": 0.10, unit: m', "unit: m"))
    assert_located(none, run_line, "expect.run[0]", "exactly one comparison", "got none")
    two = refused(tmp_path, replaced('"<=": 0.10,', '"<=": 0.10, ">=": 0.01,'))
    assert_located(two, run_line, "expect.run[0]", "exactly one comparison", "'<=' and '>='")
    unknown = refused(tmp_path, replaced("metric: final_position_error", "metric: final_error"))
    assert_located(unknown, run_line, "expect.run[0].metric", "unknown run metric 'final_error'",
                   "allowed: " + ", ".join(RUN_METRICS))
    misplaced = refused(tmp_path, replaced("metric: final_position_error", "metric: success_rate"))
    assert_located(misplaced, run_line, "expect.run[0].metric", "sweep metric", "expect.sweep")
    unit = refused(tmp_path, replaced("unit: m,", "unit: cm,"))
    assert_located(unit, run_line, "expect.run[0].unit", "measured in m", "'cm'")
    percent = refused(tmp_path, replaced('">=": 0.962', '">=": 96.2'))
    assert_located(percent, line_no("- {metric: success_rate"), "expect.sweep[0].>=", "0.962, not 96.2")
    nosource = refused(tmp_path, replaced('unit: m, source: "goal"}', "unit: m}"))
    assert_located(nosource, run_line, "expect.run[0].source", "required")


def test_start_needs_exactly_one_kind(tmp_path):
    err = refused(tmp_path, replaced("  initial_pose_known: true\n",
                                     "  random: {x: [1, 2], y: [0.5, 1.0]}\n  initial_pose_known: true\n"))
    assert_located(err, line_no("start:"), "start", "exactly one of pose", "got pose and random")
    err = refused(tmp_path, replaced("  initial_pose_known: true\n",
                                     "  initial_pose_known: false\n  initial_covariance: [0.1, 0.1, 2]\n"))
    assert_located(err, line_no("initial_pose_known") + 1, "start.initial_covariance", "initial_pose_known: true")


def test_bad_world_override_is_refused_by_build(tmp_path):
    text = replaced("overrides: {floors: [5, 6]}", "overrides:\n    floors: [5, 6]\n    corridor: {width: -1.0}")
    with pytest.raises(ScenarioError) as err:  # the loader builds the world to check the poses on it
        load_scenario(write(tmp_path, text, "broken.yaml"))
    assert str(tmp_path / "broken.yaml") in str(err.value)
    assert_located(err.value, line_no("overrides:") + 2, "world.overrides.corridor.width",
                   "must be a positive number, got -1.0")

    unknown = replaced("overrides: {floors: [5, 6]}", "overrides: {floors: [5, 6], corridor: {widht: 2}}")
    with pytest.raises(ScenarioError) as err:
        load_scenario(write(tmp_path, unknown, "broken.yaml")).world.build()
    assert_located(err.value, line_no("overrides:"), "world.overrides.corridor.widht", "unknown")

    floor = replaced("  floor: 5\n", "  floor: 7\n")
    with pytest.raises(ScenarioError) as err:
        load_scenario(write(tmp_path, floor, "broken.yaml")).world.build()
    assert_located(err.value, line_no("floor: 5"), "world.floor", "floors are [5, 6]")


def test_bad_inline_world_spec(tmp_path):
    text = replaced("  preset: paper001_corridor\n  overrides: {floors: [5, 6]}\n  floor: 5\n",
                    "  spec:\n    name: mine\n    outline: [10.0, -4.0]\n")
    with pytest.raises(ScenarioError) as err:
        load_scenario(write(tmp_path, text, "broken.yaml")).world.build()
    assert_located(err.value, line_no("world:") + 3, "world.spec.outline[1]", "positive")
    both = replaced("  floor: 5\n", "  floor: 5\n  spec: {name: mine}\n")
    err = refused(tmp_path, both)
    assert_located(err, line_no("world:"), "world", "exactly one of preset")


def test_bad_lidar_override_is_refused_at_load(tmp_path):
    err = refused(tmp_path, replaced("lidar: {range_max: 8.0}", "lidar: {range_max: 0.1}"))
    assert_located(err, line_no("lidar:"), "robot.lidar.range_max", "above range_min")


@pytest.mark.parametrize("text, fragment", [
    ("", "empty file"),
    ("# only a comment\n", "empty file"),
    ("name: [unclosed\nworld: x\n", "not valid YAML"),
    ("- just\n- a list\n", "a scenario is a mapping"),
])
def test_not_a_scenario(tmp_path, text, fragment):
    err = refused(tmp_path, text)
    assert fragment in str(err)


def test_yaml_syntax_error_has_its_line(tmp_path):
    err = refused(tmp_path, BASE.replace("seeds: 3", "seeds: [3"))
    assert "not valid YAML" in str(err) and err.line is not None and err.line >= line_no("seeds:")


def test_unreadable_file(tmp_path):
    missing = tmp_path / "nope.yaml"
    with pytest.raises(ScenarioError, match="nope.yaml: cannot read"):
        load_scenario(missing)
    with pytest.raises(ScenarioError, match="cannot read"):
        load_scenario(tmp_path)  # a directory
    binary = tmp_path / "binary.yaml"
    binary.write_bytes(b"\xff\xfe\x00garbage")
    with pytest.raises(ScenarioError, match="binary.yaml: not a text file"):
        load_scenario(binary)


def test_scenario_error_is_a_value_error():
    assert issubclass(ScenarioError, ValueError)


def test_indentation_of_base_is_what_the_tests_assume():
    # guards the line arithmetic above
    assert textwrap.dedent(BASE) == BASE and BASE_LINES[line_no("overrides:") - 1].startswith("  overrides")


# ---------------------------------------------------------------------------- compare
COMPARE = """
compare:
  - label: dead reckoning
    stack: {method: dead_reckoning}
  - label: amcl
    stack: {method: amcl, params: {params_file: params/x.yaml, amcl: {params_file: params/y.yaml}}}
    script:
      - wait: {duration: 1.0}
    expect:
      sweep:
        - {metric: success_rate, "<=": 0.5, source: "paper 001 Table 3"}
"""


def test_compare_expands_to_one_scenario_per_stack_sharing_the_rest(tmp_path):
    path = write(tmp_path, BASE.replace("stack: {method: dead_reckoning, params: {variance_per_metre: 0.01}}\n", "")
                 + COMPARE, name="cmp.yaml")
    scenario = load_scenario(path)
    first, second = scenario.expand()
    assert (first.label, first.stack.method, second.label, second.stack.method) == \
        ("dead reckoning", "dead_reckoning", "amcl", "amcl")
    assert first.script == scenario.script and first.expect == scenario.expect  # inherited
    assert len(second.script) == 1 and second.expect.sweep[0].value == 0.5 and not second.expect.run
    assert first.start == second.start and first.events == second.events and first.seeds == second.seeds
    # file parameters at any depth are relative to the scenario file
    assert second.stack.params["params_file"] == str(tmp_path / "params" / "x.yaml")
    assert second.stack.params["amcl"]["params_file"] == str(tmp_path / "params" / "y.yaml")
    assert scenario.variant("amcl") == second
    with pytest.raises(ScenarioError, match="no compared stack labelled 'amlc'; labels: dead reckoning, amcl"):
        scenario.variant("amlc")


@pytest.mark.parametrize("edit, field, fragment", [
    (lambda t: t + COMPARE, "stack", "remove the top-level stack"),
    (lambda t: t.replace("stack: {method: dead_reckoning, params: {variance_per_metre: 0.01}}\n", "")
     + COMPARE.replace("label: amcl", "label: dead reckoning"), "compare[1].label", "duplicate label"),
    (lambda t: t.replace("stack: {method: dead_reckoning, params: {variance_per_metre: 0.01}}\n", "")
     + "compare:\n  - {label: a, stack: {method: amcl}}\n", "compare", "at least two entries"),
    (lambda t: t.replace("stack: {method: dead_reckoning, params: {variance_per_metre: 0.01}}\n", "")
     + COMPARE.replace("    stack: {method: dead_reckoning}", "    stack: {method: dead_reckoning}\n    seeds: 3"),
     "compare[0].seeds", "unknown key"),
])
def test_compare_mistakes_name_the_field(tmp_path, edit, field, fragment):
    err = refused(tmp_path, edit(BASE))
    assert err.field == field and fragment in str(err), str(err)
