"""twin/tape.py: a scripted drive simulated once and replayed under other seeds gives every
message the live run gives, bit for bit; runs whose drive could depend on the seed are never
taped; a replay asked for another step fails loudly; a sweep with tapes is the sweep without."""

import pickle
from pathlib import Path

import pytest

from harness.scenario.loader import load_scenario
from harness.scenario.metrics import TIMING_METRICS
from harness.scenario.runner import _Lane, _Run, run_scenario, run_shared
from twin.tape import DriveTapes, TapeDiverged

ROOT = Path(__file__).resolve().parents[1]

DRIVE = """
name: tape_drive
world: {preset: paper001_corridor, overrides: {floors: [5]}, floor: 5}
robot: {name: kobuki, lidar: {range_max: 8.0}}
stack: {method: dead_reckoning}
start:
  named:
    - {name: A, x: 1.0, y: 0.925, yaw_deg: 0}
    - {name: B, x: 6.0, y: 0.925, yaw_deg: 0}
  initial_pose_known: true
script:
  - drive: {distance: 2.0, speed: 0.5}
  - rotate: {angle_deg: 90, rate_deg_s: 60}
  - wait: {duration: 0.5}
  - rotate: {angle_deg: -90, rate_deg_s: 60}
  - goto: {x: 4.5, y: 0.925, speed: 0.4}
duration_limit: 60
"""


EXPECT = """expect:
  run:
    - {metric: distance_travelled, ">=": 2.0, unit: m, source: "test: the drive ran"}
"""


def _scenario(tmp_path, text=DRIVE, name="s.yaml"):
    path = tmp_path / name
    path.write_text(text if "\nexpect:" in text else text + EXPECT)
    return load_scenario(path)


def _stream(scenario, seed, start, tapes=None):
    """Every message the twin's source delivers, pickled, and the source."""
    run = _Run(scenario, seed, start)
    source = run.source(_Lane(run, scenario, seed, False).grid, None, False, tapes)
    return [pickle.dumps(tuple(d)) for d in source], source


@pytest.mark.parametrize("case", ["kobuki in the corridor", "two lidars in the warehouse"])
def test_a_replayed_drive_is_the_live_run_message_for_message(tmp_path, case):
    if case == "kobuki in the corridor":
        scenario, start, other = _scenario(tmp_path), "A", "B"
    else:  # a robot with two lidars (its first row)
        scenario = load_scenario(ROOT / "scenarios" / "warehouse_two_lidars_amcl.yaml").expand()[0]
        start = other = None
    tapes = DriveTapes()
    recorded, source = _stream(scenario, 0, start, tapes)
    assert source.tape_key() is not None and len(tapes._kept) == 1  # recorded on the first run
    tape = tapes._kept[0][1]
    assert tape.scans and tape.wheels and len(tape.commands) == len(tape.truths) == len(tape.contacts) > 300
    assert recorded == _stream(scenario, 0, start)[0]  # recording changes nothing
    for seed in (1, 7):
        live, _ = _stream(scenario, seed, start)
        replayed, replay_source = _stream(scenario, seed, start, tapes)
        assert replay_source.timer is None  # nothing stepped: no twin timing
        assert len(replayed) == len(live) > 1000
        assert replayed == live
        assert replayed != recorded  # another seed's noise
    assert len(tapes._kept) == 1  # replays record nothing
    if other is not None:
        _stream(scenario, 1, other, tapes)  # another start is another drive
        assert len(tapes._kept) == 2


def test_only_drives_that_cannot_depend_on_the_seed_are_taped(tmp_path):
    base = _scenario(tmp_path)
    run = _Run(base, 0, "A")
    assert run.source(None, None, False, DriveTapes()).tape_key() is not None
    for change, why in (
        ("events:\n  - kidnap: {after_distance: 1.0, x: 3.0, y: 0.925, yaw_deg: 0}\n", "an event"),
        ("people:\n  - {random: {count: 1, region: {x: [8.0, 20.0], y: [0.25, 0.45]}}, speed: 1.0}\n", "people"),
        ("expect:\n  run:\n    - {metric: twin_real_time_factor_normalised, '>=': 1, source: test}\n", "twin timing"),
    ):
        try:
            scenario = _scenario(tmp_path, DRIVE + change, f"{len(why)}.yaml")
        except Exception as err:  # the sketch of a field this test wrote wrongly: say so, not skip
            raise AssertionError(f"{why}: {err}") from err
        run = _Run(scenario, 0, "A")
        assert run.source(None, None, False, DriveTapes()).tape_key() is None, why
    behaviour = load_scenario(ROOT / "scenarios" / "paper001_table3_global_smoke.yaml").variant("Text-MCL 100")
    run = _Run(behaviour, 0, "L01")
    assert run.source(None, None, False, DriveTapes()).tape_key() is None  # a strategy answers the sensors


def test_stacks_sharing_a_drive_with_one_asserting_the_twins_timing_step_the_twin(tmp_path):
    """run_shared: when any of the stacks asserts a twin_* figure, every run steps the twin."""
    # a drive long enough to be sure of the 8 reference runs a twin figure needs (~0.25 s of
    # stepping), even with the suite's other worker busy: the module's drive is ~0.2 s
    text = DRIVE.replace("stack: {method: dead_reckoning}\n", "").replace(
        "drive: {distance: 2.0, speed: 0.5}", "drive: {distance: 12.0, speed: 0.5}") + """compare:
  - label: plain
    stack: {method: dead_reckoning}
  - label: timed
    stack: {method: dead_reckoning}
    expect:
      run:
        - {metric: twin_step_time_ratio, ">": 0, source: "test: the twin was timed"}
"""
    scenario = _scenario(tmp_path, text)
    tapes = DriveTapes()
    for seed in (0, 1):
        results = run_shared(scenario.expand(), seed=seed, start="A", tapes=tapes)
        assert all("twin_step_time_ratio" in r.metrics for r in results)
        assert results[1].checks and all(c.ok for c in results[1].checks)
    assert not tapes._kept


def test_a_replay_asked_for_another_step_fails_loudly(tmp_path):
    scenario = _scenario(tmp_path)
    tapes = DriveTapes()
    _stream(scenario, 0, "A", tapes)
    (key, tape), = tapes._kept
    tape.commands[50] = (0.123, 0.0)  # as if the script had commanded another step
    with pytest.raises(TapeDiverged, match="step 51"):
        _stream(scenario, 1, "A", tapes)


def test_runs_with_tapes_are_the_runs_without(tmp_path):
    """run_scenario under a worker's tapes: the same non-timing metrics as alone."""
    scenario = _scenario(tmp_path)
    tapes = DriveTapes()
    for seed in range(3):
        for start in ("A", "B"):
            alone = run_scenario(scenario, seed=seed, start=start)
            kept = len(tapes._kept)
            taped = run_scenario(scenario, seed=seed, start=start, tapes=tapes)
            strip = lambda m: {k: v for k, v in m.items() if k not in TIMING_METRICS}  # noqa: E731
            assert strip(taped.metrics) == strip(alone.metrics) and taped.failures == alone.failures
            # recorded at seed 0 (a stepped run: timed, though this drive is too short to be sure of
            # the 8 reference runs a twin figure needs), replayed after: no twin figure at all
            assert len(tapes._kept) == kept + (seed == 0)
            if seed > 0:
                assert not [k for k in taped.metrics if k.startswith("twin_")]
    assert len(tapes._kept) == 2
