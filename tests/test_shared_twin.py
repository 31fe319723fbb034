"""Stacks that see the same twin share one simulation per start and seed (issue 14 part 5,
harness/scenario/runner.py may_share / run_shared, harness/scenario/sweep.py share_groups):
every per-run figure but the timing ones is the one the stacks' separate runs give, in
process and in the local pool's workers (the Ray engine: tests/test_sweep_ray.py), and the
rule keeps out what could make the twin's stream depend on the stack."""

from dataclasses import replace
from types import SimpleNamespace

import pytest

import harness.scenario.runner as runner
from harness.scenario.loader import load_scenario
from harness.scenario.metrics import TIMING_METRICS
from harness.scenario.runner import may_share, run_scenario, run_shared
from harness.scenario.sweep import comparison_json, run_comparison, share_groups
from stack import dead_reckoning
from stack.registry import LOCALIZERS

# Three stacks on one tracking drive with a kidnap and a lidar dropout: AMCL twice (its
# particles, deskew and seed stream differ in use) and dead reckoning. Short: ~0.3 s a run.
SHARED = """
name: shared_twin
world: {preset: paper001_corridor, overrides: {floors: [5]}, floor: 5}
robot: {name: kobuki, lidar: {range_max: 8.0}}
compare:
  - label: AMCL 300
    stack:
      method: amcl
      params: {min_particles: 200, max_particles: 300, likelihood_field_subdivision: 5, scan_deskew: true}
  - label: AMCL 800
    stack:
      method: amcl
      params: {max_particles: 800, likelihood_field_subdivision: 5}
  - label: odometry
    stack: {method: dead_reckoning}
start:
  named:
    - {name: A, x: 2.0, y: 0.925, yaw_deg: 0}
    - {name: B, x: 30.0, y: 0.925, yaw_deg: 180}
  initial_pose_known: true
  initial_covariance: [0.05, 0.05, 2.0]
script:
  - drive: {distance: 2.0, speed: 0.5}
events:
  - kidnap: {after_distance: 1.0, x: 12.0, y: 0.925, yaw_deg: 0}
  - lidar_dropout: {at_time: 2.5, duration: 0.5}
seeds: 1
duration_limit: 30
allow_contact: true
expect:
  run:
    - {metric: distance_travelled, ">=": 1.9, unit: m, source: "test: the drive completes"}
    - {metric: final_position_error, "<=": 12.0, unit: m, source: "test: the runs from B fail it (the kidnap is 18 m from there)"}
"""


@pytest.fixture(scope="module")
def shared(tmp_path_factory):
    path = tmp_path_factory.mktemp("shared") / "shared_twin.yaml"  # references no file: the Ray engine takes it
    path.write_text(SHARED)
    return load_scenario(path)


def without_timing(results) -> list:
    """Each row's JSON (docs/sweeps.md) without the figures of the clock."""
    rows = comparison_json(results)["rows"]
    for row in rows:
        row["metrics"] = {k: v for k, v in row["metrics"].items() if k not in TIMING_METRICS}
        for run in row["runs"]:
            run["metrics"] = {k: v for k, v in run["metrics"].items() if k not in TIMING_METRICS}
    return rows


def test_a_shared_sweep_gives_every_runs_metrics_of_the_separate_runs(shared):
    assert share_groups(shared.expand()) == [("AMCL 300", "AMCL 800", "odometry")]
    apart = run_comparison(shared, jobs=1, share=False)
    progress = []
    together = run_comparison(shared, jobs=1, on_done=lambda run, done, total: progress.append((done, total)))
    assert progress == [(i, 6) for i in range(1, 7)]  # progress counts runs, not simulations
    rows = without_timing(together)
    assert rows == without_timing(apart)
    assert all(run["error"] is None for row in rows for run in row["runs"])
    errors = [[run["metrics"]["final_position_error"] for run in row["runs"]] for row in rows]
    assert len(set(errors[0])) == 2 and errors[0] != errors[1] != errors[2]  # runs and stacks differ
    assert {run["verdict"] for row in rows for run in row["runs"]} == {"pass", "fail"}
    for row in together:  # each stack's update times are its own
        assert all("mean_update_time_ratio" in run.metrics for run in row.runs)
    in_workers = run_comparison(shared, jobs=2)
    assert without_timing(in_workers) == rows


def test_what_may_share_a_simulation():
    table3 = load_scenario("scenarios/paper001_table3_global_smoke.yaml")
    amcl, amcl_5000, text = table3.expand()
    assert share_groups(table3.expand()) == [("AMCL 500", "AMCL 5000"), ("Text-MCL 100",)]
    assert may_share(amcl, amcl_5000) and may_share(amcl, amcl)
    assert not may_share(text, text)  # a behaviour (the moving strategy) drives: never shared
    assert not may_share(amcl, replace(amcl_5000, stack=replace(amcl_5000.stack, scan_topic="/scan_rear")))
    assert not may_share(amcl, replace(amcl_5000, stack=replace(amcl_5000.stack, camera_topic="/front")))
    assert not may_share(amcl, replace(amcl_5000, duration_limit=amcl.duration_limit + 1))
    assert not may_share(amcl, replace(amcl_5000, robot=replace(amcl.robot, camera_band=None)))
    assert not may_share(amcl, replace(amcl_5000, script=amcl.script[:1] * 2))
    unknown = SimpleNamespace(kind="watch_estimate")  # a kind not known to read nothing of the stack
    assert not may_share(replace(amcl, events=(unknown,)), replace(amcl_5000, events=(unknown,)))
    plugin = replace(amcl_5000, stack=replace(amcl_5000.stack, method="test_shared_twin_plugin"))
    LOCALIZERS.register("test_shared_twin_plugin", lambda grid, params, rng: dead_reckoning.create(grid, {}, rng))
    assert not may_share(amcl, plugin)  # not this project's stack: it could reach the twin
    assert not may_share(amcl, replace(amcl_5000, stack=replace(amcl_5000.stack, method="no.such:module")))


class Crashes(Exception):
    pass


def test_a_stack_that_crashes_leaves_the_others_running(shared, monkeypatch):
    def crashing(grid, params, rng):
        localizer = dead_reckoning.create(grid, {}, rng)

        def on_scan(scan):
            if scan.header.stamp.to_seconds() > 1.0:
                raise Crashes("at its scan after 1 s")
            return None
        localizer.on_scan = on_scan
        return localizer
    LOCALIZERS.register("test_shared_twin_crashes", crashing)
    monkeypatch.setattr(runner, "may_share", lambda a, b: True)  # a plugin: would not share otherwise
    amcl, _, odometry = shared.expand()
    crash = replace(odometry, stack=replace(odometry.stack, method="test_shared_twin_crashes"), label="crash")
    rows = [amcl, crash, odometry]
    got = run_shared(rows, seed=1, start="B")
    assert isinstance(got[1], Crashes)
    with pytest.raises(Crashes):
        run_scenario(crash, seed=1, start="B")
    for row, result in zip(rows[::2], got[::2], strict=True):
        alone = run_scenario(row, seed=1, start="B")
        strip = lambda m: {k: v for k, v in m.items() if k not in TIMING_METRICS}  # noqa: E731
        assert strip(result.metrics) == strip(alone.metrics) and result.failures == alone.failures


def test_run_shared_refuses_stacks_that_may_not_share():
    table3 = load_scenario("scenarios/paper001_table3_global_smoke.yaml")
    amcl, _, text = table3.expand()
    with pytest.raises(ValueError, match="cannot share the simulation of 'AMCL 500'"):
        run_shared([amcl, text], seed=0, start="L01")


@pytest.mark.slow
def test_table3_amcl_rows_on_one_simulation_are_their_separate_runs():
    """Table 3's AMCL 500 and AMCL 5000 (global localization, 20 m, the sweep's setting) at a few
    starts and seeds: shared, each run's non-timing metrics, verdict and failures are its
    separate run's. Slow (~30 s): python -m pytest -m slow tests/test_shared_twin.py"""
    from twin.sim import WorldCache
    table3 = load_scenario("scenarios/paper001_table3_global.yaml")
    rows = [table3.variant("AMCL 500"), table3.variant("AMCL 5000")]
    strip = lambda m: {k: v for k, v in m.items() if k not in TIMING_METRICS}  # noqa: E731
    with WorldCache() as worlds:
        for start, seed in (("L01", 0), ("L12", 4), ("L20", 9)):
            together = run_shared(rows, seed=seed, start=start, worlds=worlds)
            for row, shared in zip(rows, together, strict=True):
                alone = run_scenario(row, seed=seed, start=start, worlds=worlds)
                assert strip(shared.metrics) == strip(alone.metrics), (row.label, start, seed)
                assert (shared.failures, shared.verdict) == (alone.failures, alone.verdict)
