"""The twin's speed as a ratio against interleaved reference work (harness/timing.py,
docs/timing.md): the formula on fixed numbers, the metrics of a short live run, none in a
replay, and an expectation on a metric a run did not measure fails with the reason."""

from __future__ import annotations

import math

import numpy as np

import pytest

from harness.replay import replay
from harness.scenario import gates
from harness.scenario.loader import load_scenario
from harness.scenario.metrics import TIMING_METRICS
from harness.scenario.model import BETTER, RUN_METRICS
from harness.scenario.runner import evaluate, run_scenario, unmeasured
import harness.timing
from harness.timing import (NOMINAL_REFERENCE_SECONDS, TWIN_REFERENCE_EVERY_MAX, TWIN_REFERENCE_RUNS_MIN,
                            TwinStepTimer, twin_reference_grid, twin_speed)

TWIN = ("twin_real_time_factor", "twin_step_time_ratio", "twin_real_time_factor_normalised")

SHORT = """
name: twin_speed_short
world: {preset: paper001_corridor, overrides: {floors: [5]}, floor: 5}
robot: {name: kobuki, lidar: {range_max: 8.0}}
stack: {method: dead_reckoning}
start: {pose: {x: 1.0, y: 0.925, yaw_deg: 0}, initial_pose_known: true}
script:
  - drive: {distance: 14.0, speed: 0.5}  # ~0.4 s of stepping: the twin's figure needs 8 reference runs (~0.25 s)
expect:
  run:
    - {metric: twin_real_time_factor_normalised, ">=": 0.001, source: "test: measured at all"}
"""


def test_the_formula_on_fixed_numbers():
    # 10 s simulated in 0.2 s of stepping, each step 40 reference works of 5 ms in all
    m = twin_speed(10.0, 0.2, 40.0, nominal_reference_seconds=0.005)
    assert m["twin_real_time_factor"] == pytest.approx(50.0)
    assert m["twin_step_time_ratio"] == pytest.approx(4.0)  # reference works per simulated second
    assert m["twin_real_time_factor_normalised"] == pytest.approx(50.0)  # 10 / (40 x 0.005)
    # a load that doubles both sides: the raw figure halves, the ratio and the normalised do not
    loaded = twin_speed(10.0, 0.4, 40.0, nominal_reference_seconds=0.005)
    assert loaded["twin_real_time_factor"] == pytest.approx(25.0)
    assert loaded["twin_step_time_ratio"] == m["twin_step_time_ratio"]
    assert loaded["twin_real_time_factor_normalised"] == m["twin_real_time_factor_normalised"]
    # the brief's form: sim / (wall x nominal / measured reference), reference constant at 8 ms
    assert twin_speed(10.0, 0.2, 0.2 / 0.008, 0.005)["twin_real_time_factor_normalised"] == \
        pytest.approx(10.0 / (0.2 * 0.005 / 0.008))
    # a machine twice as fast as the nominal one: half the wall time, half the reference
    assert twin_speed(10.0, 0.1, 0.1 / 0.0025)["twin_real_time_factor_normalised"] == \
        pytest.approx(twin_speed(10.0, 0.2, 0.2 / 0.005)["twin_real_time_factor_normalised"])


@pytest.mark.parametrize("args", [(0.0, 0.2, 40.0), (10.0, 0.0, 40.0), (10.0, 0.2, 0.0), (math.nan, 0.2, 40.0)])
def test_nothing_stepped_is_no_figure(args):
    assert twin_speed(*args) == {}


def test_the_timer_divides_each_step_by_the_reference_next_to_it(monkeypatch):
    clock = _Clock()
    monkeypatch.setattr(harness.timing, "wallclock", clock)
    timer = TwinStepTimer()
    timer.work = _Work(clock, set())
    assert timer.speed(1.0) == {}

    def step():  # 0.2 ms of wall time, 0.1 ms of it CPU time
        clock.now += 1e-4
        clock.wall_extra += 0.0002 - 1e-4

    # a reference run (5 ms) at the first call; after the k-th, (k + 1) x 5 ms of stepping (50 (k + 1)
    # calls) before the next
    calls = 1 + sum(50 * (k + 1) for k in range(1, TWIN_REFERENCE_RUNS_MIN)) + 10
    for i in range(calls):
        timer.timed(step)
        if i == calls - 20:
            assert timer.speed(1.0) == {}  # too few reference runs for a figure yet
    assert timer.reference_runs == TWIN_REFERENCE_RUNS_MIN
    assert timer.wall_seconds == pytest.approx(calls * 0.0002)
    assert timer.cpu_seconds == pytest.approx(calls * 1e-4)
    assert timer.reference_cpu_seconds == pytest.approx(timer.reference_runs * 0.005)
    assert sum(timer.stretches) == pytest.approx(timer.cpu_seconds)
    assert timer.reference_units == pytest.approx(timer.cpu_seconds / 0.005)
    m = timer.speed(2.0)
    assert m["twin_step_time_ratio"] == pytest.approx(timer.reference_units / 2.0)
    assert m["twin_real_time_factor"] == pytest.approx(2.0 / timer.wall_seconds)
    assert math.isclose(m["twin_real_time_factor_normalised"],
                        1.0 / (m["twin_step_time_ratio"] * NOMINAL_REFERENCE_SECONDS))


def test_the_reference_runs_are_spread_over_the_run_and_cost_little_in_a_long_one(monkeypatch):
    clock = _Clock()
    monkeypatch.setattr(harness.timing, "wallclock", clock)
    timer = TwinStepTimer()
    timer.work = _Work(clock, set())
    for _ in range(40_000):  # 12 s of 0.3 ms steps
        timer.timed(lambda: setattr(clock, "now", clock.now + 0.0003))
    k = np.arange(1, timer.reference_runs)
    expected = np.minimum(k + 1, TWIN_REFERENCE_EVERY_MAX) * 0.005  # each stretch as long as the rule says
    assert np.allclose(timer.stretches[:-1], expected, atol=0.0003 + 1e-12)
    assert timer.stretches[-1] <= expected[-1] + 0.0003
    # a long run: the reference's share falls towards 1 / (1 + EVERY_MAX)
    assert timer.reference_cpu_seconds / timer.cpu_seconds < 1.5 / (1 + TWIN_REFERENCE_EVERY_MAX)


def test_a_machine_slowed_late_in_the_run_is_normalised_where_it_was_slow(monkeypatch):
    # the twin and the reference both 2 x slower for the second half of the run: the figure
    # is the unslowed one (the old timer, whose runs were all in the first 600 steps, read
    # the second half at the first half's reference and gave 0.67 x the figure)
    clock = _Clock()
    monkeypatch.setattr(harness.timing, "wallclock", clock)
    figures = []
    for slowdown in (1.0, 2.0):
        timer = TwinStepTimer()
        work = timer.work = _Work(clock, set())
        for i in range(4000):
            factor = slowdown if i >= 2000 else 1.0
            work.factor = factor
            timer.timed(lambda f=factor: setattr(clock, "now", clock.now + 0.0003 * f))  # noqa: B023
        figures.append(timer.speed(40.0)["twin_real_time_factor_normalised"])
    assert figures[1] == pytest.approx(figures[0], rel=0.05)  # the stretches at the change mix both


class _Clock:
    """timing.wallclock's two clocks, advanced by the test: `now` CPU time, `wall` wall time
    (the CPU's seconds pass on both)."""

    def __init__(self) -> None:
        self.now = self.wall_extra = 0.0

    def process_time(self) -> float:
        return self.now

    def perf_counter(self) -> float:
        return self.now + self.wall_extra


class _Work:
    """Reference work of a set CPU cost on `clock` (x `factor`): the runs numbered in `slow` cost
    three times."""

    def __init__(self, clock: _Clock, slow: set[int]) -> None:
        self.clock, self.runs, self.slow, self.factor = clock, 0, slow, 1.0

    def seconds(self) -> float:
        self.clock.now += (0.015 if self.runs in self.slow else 0.005) * self.factor
        self.runs += 1
        return 0.0


def test_one_slow_reference_run_does_not_move_the_figure(monkeypatch):
    # 4 of 32 corridor runs read 55-76 x against ~40 when one of their 4-5 reference runs was
    # slow and the figure divided by a mean: the median of a stretch's neighbours is not moved
    # by one slow run among them
    clock = _Clock()
    monkeypatch.setattr(harness.timing, "wallclock", clock)
    figures = []
    for slow in (set(), {3}, {3, 20}):
        timer = TwinStepTimer()
        timer.work = _Work(clock, slow)
        step = lambda: setattr(clock, "now", clock.now + 0.0003)  # noqa: E731  (a 0.3 ms step)
        for _ in range(4000):
            timer.timed(step)
        assert timer.reference_runs >= TWIN_REFERENCE_RUNS_MIN
        figures.append(timer.speed(40.0)["twin_real_time_factor_normalised"])
    assert figures[1] == pytest.approx(figures[0], rel=1e-9) and figures[2] == pytest.approx(figures[0], rel=1e-9)
    assert figures[0] == pytest.approx(  # 1.2 s of steps over 5 ms runs: 40 / (240 x 5.2 ms)
        40.0 / (4000 * 0.0003 / 0.005 * NOMINAL_REFERENCE_SECONDS))


def test_the_reference_map_is_fixed():
    a, b = twin_reference_grid(), twin_reference_grid()
    assert (a.data == b.data).all() and a.resolution == b.resolution == 0.05


def test_the_metrics_are_declared_as_timing_and_gated_as_ratios():
    assert set(TWIN) <= TIMING_METRICS  # left out where runs are compared for identity
    assert "twin_real_time_factor" not in RUN_METRICS  # the raw figure is shown, never asserted
    assert {"twin_step_time_ratio", "twin_real_time_factor_normalised"} <= set(RUN_METRICS)
    assert BETTER["twin_step_time_ratio"] == "lower" and BETTER["twin_real_time_factor_normalised"] == "higher"
    assert {"twin_step_time_ratio", "twin_real_time_factor_normalised"} <= gates.TIMING
    assert not gates.TIMING & gates.RANKED  # the spread rule, not the rank test
    assert f"{NOMINAL_REFERENCE_SECONDS * 1e3:g} ms" in RUN_METRICS["twin_real_time_factor_normalised"].meaning


@pytest.fixture(scope="module")
def short_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("twin_speed")
    (out / "s.yaml").write_text(SHORT)
    scenario = load_scenario(out / "s.yaml")
    return scenario, run_scenario(scenario, seed=0, record=out / "run.mcap"), out / "run.mcap"


def test_a_live_run_measures_the_twin(short_run):
    _, result, _ = short_run
    for name in TWIN:
        assert math.isfinite(result.metrics[name]) and result.metrics[name] > 0, name
    m = result.metrics
    assert m["twin_real_time_factor_normalised"] == pytest.approx(
        1.0 / (m["twin_step_time_ratio"] * NOMINAL_REFERENCE_SECONDS))
    assert result.checks[0].ok and result.verdict


def test_a_replay_has_no_twin_figures_and_an_expectation_on_them_fails(short_run):
    scenario, _, trace = short_run
    replayed = replay(trace)
    assert not set(TWIN) & set(replayed.metrics)  # the replay stepped no twin: absent, not 0 or NaN
    checks = evaluate(scenario.expect.run, replayed.metrics)
    assert [c.ok for c in checks] == [False] and checks[0].measured is None


def test_an_expectation_on_an_unmeasured_metric_fails_with_the_reason(short_run):
    scenario, result, _ = short_run
    metrics = {k: v for k, v in result.metrics.items() if k not in TWIN}  # as a run that stepped no twin
    checks = evaluate(scenario.expect.run, metrics)
    assert not checks[0].ok
    (reason,) = unmeasured(checks)
    assert "twin_real_time_factor_normalised was not measured in this run" in reason and ">= 0.001" in reason
    assert unmeasured(result.checks) == []  # a measured value, passing or not, needs no such reason


def test_the_flake_counts_are_counted_per_gate_and_load():
    from benchmarks.timing_gate_flakes import summarise
    records = [{"gate": "markov", "load": load, "passed": ok, "figure": fig, "extra": {}, "load_average": la}
               for load, ok, fig, la in (("ambient", True, 0.03, 5.0), ("ambient", False, 0.06, 6.0),
                                         ("burner", True, 0.02, 7.0))]
    rows = {r["load"]: r for r in summarise(records)}
    assert (rows["ambient"]["runs"], rows["ambient"]["failures"], rows["ambient"]["max"]) == (2, 1, 0.06)
    assert rows["ambient"]["load_average"] == (5.0, 6.0)
    assert (rows["burner"]["runs"], rows["burner"]["failures"]) == (1, 0)
