"""Update times as ratios against reference work timed at the same moments (harness/timing.py)."""

import math

import numpy as np

from harness.scenario.metrics import Sample, update_time_ratios
from harness.timing import REFERENCE_BUDGET, REFERENCE_RUNS_MIN, REFERENCE_WINDOW, InterleavedReference, ReferenceWork
from stack.maps import OccupancyGrid


def _grid() -> OccupancyGrid:
    occupied = np.zeros((60, 80), bool)
    occupied[0, :] = occupied[-1, :] = occupied[:, 0] = occupied[:, -1] = True
    return OccupancyGrid.from_occupied(occupied, ~occupied, 0.05, (0.0, 0.0, 0.0))


def _sample(update: float, reference: float) -> Sample:
    return Sample(time=0.0, travelled=0.0, true_pose=(0, 0, 0), true_floor=0, estimate=(0, 0, 0), position_std=0.0,
                  hypotheses=1, update_seconds=update, reference_seconds=reference)


def test_each_update_is_divided_by_the_reference_next_to_it():
    # a load doubling both sides halfway through leaves the ratio alone
    samples = [_sample(0.002, 0.001)] * 5 + [_sample(0.004, 0.002)] * 5 + [_sample(0.009, 0.001)]
    m = update_time_ratios(samples)
    assert m["median_update_time_ratio"] == 2.0
    assert math.isclose(m["mean_update_time_ratio"], (10 * 2.0 + 9.0) / 11)
    assert m["p90_update_time_ratio"] == 2.0


def test_no_reference_no_ratio():
    assert update_time_ratios([_sample(0.002, float("nan"))]) == {}


def test_the_reference_is_the_median_of_its_recent_timings():
    ref = InterleavedReference(_grid())
    assert math.isnan(ref.seconds())
    for _ in range(REFERENCE_WINDOW + 3):
        assert ref.tick(1.0) > 0  # updates of a second each: every tick within the budget
    assert len(ref.recent) == REFERENCE_WINDOW
    assert ref.seconds() == float(np.median(ref.recent))


def test_the_reference_costs_at_most_its_budget_of_the_updates():
    ref = InterleavedReference(_grid())
    update = 0.0001  # far cheaper than the reference: it ticks only when its share allows
    for _ in range(2000):
        ref.tick(update)
    # within the budget beyond the first updates' runs, give or take the one run that crossed it
    assert ref.reference_total <= REFERENCE_BUDGET * ref.update_total + REFERENCE_RUNS_MIN * max(ref.recent)
    assert REFERENCE_RUNS_MIN <= len(ref.recent)


def test_the_first_updates_always_have_a_reference_run_each():
    # an early update's ratio is over the median of the runs so far: with one or two, a single
    # slow run would be half of it, so the first few updates tick whatever the budget
    ref = InterleavedReference(_grid())
    medians = [ref.tick(1e-6) for _ in range(REFERENCE_RUNS_MIN)]
    assert len(ref.recent) == REFERENCE_RUNS_MIN and all(m > 0 for m in medians)
    ref.tick(1e-6)  # now far over the budget: no more
    assert len(ref.recent) == REFERENCE_RUNS_MIN


def test_the_reference_work_is_the_same_for_every_run_of_a_map():
    a, b = ReferenceWork(_grid()), ReferenceWork(_grid())
    assert np.array_equal(a.poses, b.poses)
