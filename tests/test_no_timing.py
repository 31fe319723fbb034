"""`--no-timing` (issue 14 part 9): a run or replay that times no reference work beside the
updates. Its estimates are the timed run's; the update time ratios are not measured, and a
scenario that expects one fails, saying so (a verdict never passes on an unmeasured metric)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from harness.cli import main
from harness.replay import ReplayOptions, replay
from harness.scenario.loader import load_scenario
from harness.scenario.metrics import TIMING_METRICS
from harness.scenario.runner import run_scenario

RATIOS = ("mean_update_time_ratio", "median_update_time_ratio", "p90_update_time_ratio")

DRIVE = """
name: no_timing_drive
world: {preset: paper001_corridor}
robot: {name: kobuki}
stack: {method: dead_reckoning}
start: {pose: {x: 2.0, y: 0.925, yaw_deg: 0}, initial_pose_known: true}
script:
  - drive: {distance: 1.0, speed: 0.5}
expect:
  run:
    - {metric: final_position_error, "<=": 0.1, unit: m, source: "goal"}
    - {metric: median_update_time_ratio, "<=": 1000, source: "goal"}
"""


@pytest.fixture(scope="module")
def scenario_file(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("no_timing") / "s.yaml"
    path.write_text(DRIVE)
    return path


@pytest.fixture(scope="module")
def timed(scenario_file):
    return run_scenario(load_scenario(scenario_file), seed=0, record=scenario_file.with_name("run.mcap"))


def test_a_timed_run_measures_the_ratios_and_passes(timed):
    assert timed.verdict, timed.failures
    assert all(name in timed.metrics for name in RATIOS)


def test_an_expected_ratio_with_timing_off_fails_naming_the_reason(scenario_file, timed, capsys):
    untimed = run_scenario(load_scenario(scenario_file), seed=0, timing=False)
    assert not untimed.verdict
    assert not any(name in untimed.metrics for name in RATIOS)
    assert [c.ok for c in untimed.checks] == [True, False]  # the accuracy check holds, the ratio's is unmeasured
    assert any("median_update_time_ratio" in f and "--no-timing" in f for f in untimed.failures), untimed.failures
    assert not any(name.startswith("twin_") for name in untimed.metrics)  # nor the twin's speed
    same = {k: v for k, v in untimed.metrics.items() if k not in TIMING_METRICS}
    assert same == {k: v for k, v in timed.metrics.items() if k not in TIMING_METRICS}
    assert main(["run", str(scenario_file), "--no-timing"]) == 1
    out = capsys.readouterr().out
    assert "timing is off" in out


def test_a_replay_without_timing_gives_the_same_estimates_and_no_ratio(scenario_file, timed):
    bag = scenario_file.with_name("run.mcap")
    a = replay(bag)
    b = replay(bag, options=ReplayOptions(timing=False))
    assert a.estimates == b.estimates and a.estimates
    assert all(name in a.metrics for name in RATIOS)
    assert not any(name in b.metrics for name in RATIOS)


def test_replay_no_timing_on_the_command_line(scenario_file, timed, capsys):
    assert main(["replay", str(scenario_file.with_name("run.mcap")), "--no-timing", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert not any(name in json.dumps(doc) for name in RATIOS)
