"""Fixtures shared by the test modules: a short drive's scenario text and its recorded trace."""

from __future__ import annotations

from pathlib import Path
from typing import NamedTuple

import pytest

from harness.scenario.runner import RunResult


def drive_text(name: str = "replay_drive", distance: float = 3.0, wheel_radius_error: float = 0.01,
               tolerance: float = 0.1, source: str = "goal") -> str:
    """A dead-reckoning drive down paper 001's corridor from (2.0, 0.925) heading east."""
    calibration = f", calibration: {{wheel_radius_error: {wheel_radius_error}}}" if wheel_radius_error else ""
    return f"""
name: {name}
world: {{preset: paper001_corridor}}
robot: {{name: kobuki{calibration}}}
stack: {{method: dead_reckoning}}
start: {{pose: {{x: 2.0, y: 0.925, yaw_deg: 0}}, initial_pose_known: true}}
script:
  - drive: {{distance: {distance}, speed: 0.5}}
expect:
  run:
    - {{metric: final_position_error, "<=": {tolerance}, unit: m, source: "{source}"}}
"""


@pytest.fixture(scope="session")
def drive_scenario():
    """`drive_scenario(name, distance, wheel_radius_error, tolerance, source)`: the text of a
    scenario file driving straight down paper 001's corridor with dead reckoning."""
    return drive_text


class RecordedDrive(NamedTuple):
    trace: Path  # run.mcap; tests may write their own files next to it (distinct names)
    result: RunResult


@pytest.fixture(scope="session")
def recorded_drive(tmp_path_factory) -> RecordedDrive:
    """One run of a 3 m drive (1 % wheel-radius error, seed 0) recorded as an MCAP trace, shared
    by the replay tests (test_replay_options.py, test_replay_honest.py)."""
    from harness.scenario.loader import load_scenario
    from harness.scenario.runner import run_scenario

    out = tmp_path_factory.mktemp("recorded_drive")
    (out / "s.yaml").write_text(drive_text())
    result = run_scenario(load_scenario(out / "s.yaml"), seed=0, record=out / "run.mcap")
    assert result.metrics["success"] == 1.0, result.failures
    return RecordedDrive(out / "run.mcap", result)
