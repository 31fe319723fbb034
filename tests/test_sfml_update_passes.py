"""The SFML measurement update (stack/grid/angle_histogram.py `SfmlLocalizer._update`:
a feature-major table, a few heading slices at a time, and either only the states above
the likelihood floor raised or every compared state multiplied) gives the posterior of
the whole-array update over the cell-major table it replaced (kept here as the oracle,
verbatim but for the table it is given), to float32 rounding, from a uniform and from a
peaked belief, by both paths, and over repeated updates that rescale the raised slices."""

from __future__ import annotations

import math

import numpy as np
import pytest

from benchmarks.grid_setup import render_scan
from benchmarks.test_sfml_benchmark import synthetic_building
import stack.grid.angle_histogram as angle_histogram
from stack.grid.belief import RESCALE_ABOVE, GridBelief
from stack.grid.histogram import fold_heading, part_lengths, scan_pieces
from stack.registry import create_localizer
from twin.robots import robot_profile


EPS32 = float(np.finfo(np.float32).eps)


def cell_major(loc) -> np.ndarray:
    """The table as the old update held it: (n_theta, cells, 6)."""
    return np.ascontiguousarray(loc._aug.transpose(0, 2, 1))


def reference_update(loc, aug, pieces, fold) -> float:
    """The update before the two-pass version: every step over all compared slices at once.
    Returns the largest magnitude summed into a compared state's log-likelihood (its
    float32 rounding bounds the difference a different summation order can make)."""
    heading = loc._histogram_heading(fold)
    n, cells = loc.sg.n_theta, loc.sg.nx * loc.sg.ny
    parts = part_lengths(pieces.raw_vectors, fold.direction, loc._part_halfwidth)
    ranges = loc.window_slices(heading)
    total = sum(b - a for _, a, b in ranges)
    ll = np.empty((total, cells), np.float32)
    slices = np.empty(total, np.intp)
    row, largest = 0, 0.0
    for i, a, b in ranges:
        obs = np.append(np.roll(parts, i), pieces.min_range).astype(np.float32)
        weights = np.append(obs * loc._inv_var, np.float32(1.0))
        np.matmul(aug[a:b].reshape(-1, loc.features_per_state + 1), weights, out=ll[row:row + b - a].reshape(-1))
        slices[row:row + b - a] = np.arange(a, b)
        magnitude = np.abs(aug[a:b]) @ np.abs(weights)
        largest = max(largest, float(magnitude[np.isfinite(magnitude)].max()))
        row += b - a
    with np.errstate(invalid="ignore"):
        row_max = ll.max(axis=1).astype(np.float64)
    row_max[~np.isfinite(row_max)] = -np.inf
    heading_term = loc.heading_log_weight(slices, heading).astype(np.float64)
    top = float(np.max(row_max + heading_term))
    floor = math.log(loc.params["likelihood_floor"])
    shift = np.maximum(np.where(np.isfinite(row_max), row_max + heading_term - top, floor), floor)
    dead = shift <= floor
    ll -= np.where(dead, 0.0, row_max).astype(np.float32)[:, None]
    np.maximum(ll, (floor - shift).astype(np.float32)[:, None], out=ll)
    ll[dead] = 0.0
    np.exp(ll, out=ll)
    row = 0
    for _, a, b in ranges:
        loc.belief.multiply_range(a, b, ll[row:row + b - a], shift[row:row + b - a])
        row += b - a
    kept = np.zeros(n, dtype=bool)
    kept[slices] = True
    loc.belief.scale_slices(~kept, floor)
    loc.belief.normalise()
    return largest


@pytest.fixture(scope="module")
def building():
    grid = synthetic_building(8.0, 7.0, 0.05)  # a corner of the office floor: rooms, a door, desks
    lidar = robot_profile("kara").lidar
    scans = [render_scan(grid, pose, lidar, np.random.default_rng(s))
             for s, pose in enumerate([(2.23, 2.47, math.radians(-37.0)), (2.38, 2.51, math.radians(-33.0))])]
    loc = create_localizer("sfml", grid, {"cell_size": 0.1}, np.random.default_rng(0))
    loc.prepare(scans[0].counter_clockwise())
    return loc, scans


def _posteriors(loc, scans, start) -> tuple[list, list, list[float]]:
    """The belief after each scan, updated by the localizer's own update and by the oracle,
    and the oracle's largest magnitudes."""
    out, magnitudes, aug = [], [], cell_major(loc)
    for update in (loc._update, lambda pieces, fold: magnitudes.append(reference_update(loc, aug, pieces, fold))):
        start(loc)
        beliefs = []
        for scan in scans:
            scan = scan.counter_clockwise()
            p = loc.params
            pieces = scan_pieces(scan, jump_distance=p["jump_distance"], half_window=p["lowpass_half_window"],
                                 laser_pose=loc.laser.pose)
            update(pieces, fold_heading(pieces.directions, pieces.lengths, loc._fold_bins))
            beliefs.append(loc.belief.probability())
        out.append(beliefs)
    return out[0], out[1], magnitudes


@pytest.fixture
def calls(monkeypatch):
    """How often the update took each path, and how often a slice was rescaled inside
    multiply_states (a raised slice above RESCALE_ABOVE)."""
    seen = {"sparse": 0, "dense": 0, "rescaled": 0, "inside": False}
    states, dense, renormalise = GridBelief.multiply_states, GridBelief.multiply_range, GridBelief._renormalise_slices

    def multiply_states(self, *args):
        seen["sparse"] += 1
        seen["inside"] = True
        try:
            return states(self, *args)
        finally:
            seen["inside"] = False

    def multiply_range(self, *args):
        seen["dense"] += 1
        return dense(self, *args)

    def renormalise_slices(self, a, b):
        seen["rescaled"] += seen["inside"]
        return renormalise(self, a, b)

    monkeypatch.setattr(GridBelief, "multiply_states", multiply_states)
    monkeypatch.setattr(GridBelief, "multiply_range", multiply_range)
    monkeypatch.setattr(GridBelief, "_renormalise_slices", renormalise_slices)
    return seen


def _begin(start):
    if start == "uniform":
        return lambda loc: loc.initialize(None)
    # a prior peaked near the first pose: most states far below the best
    return lambda loc: loc.belief.set_gaussian(2.2, 2.5, math.radians(-35.0), 0.3, 0.3, 0.2)


def _assert_same(news, olds, magnitudes) -> None:
    tolerance = 0.0
    for new, old, magnitude in zip(news, olds, magnitudes, strict=True):
        assert new.shape == old.shape
        assert abs(new.sum() - 1.0) < 1e-9
        assert np.array_equal(new > 0, old > 0)
        # each log-likelihood is a float32 sum of 6 terms: a different order of summation
        # changes it by about an ulp of its largest term, the state's and its row's best
        # (measured: 2.4e-4 where the bound is 1.6e-3); the errors of successive updates add
        # up. The paths' own roundings (a float32 exp of the row-relative likelihood, or a
        # float64 exp of the floor-relative one) are a few ulps of numbers below 10.
        step = 2 * EPS32 * magnitude
        assert 0 < step < 5e-3, step  # a real bound: a wrong likelihood is off by O(1)
        tolerance += step
        both = new > 0
        gap = np.abs(np.log(new[both]) - np.log(old[both]))
        assert gap.max() <= tolerance, (gap.max(), tolerance)


@pytest.mark.parametrize("path", ["sparse", "dense"])
@pytest.mark.parametrize("start", ["uniform", "peaked"])
def test_the_update_gives_the_old_posterior(building, start, path, calls, monkeypatch):
    loc, scans = building
    if path == "dense":
        monkeypatch.setattr(angle_histogram, "SPARSE_MAX_FRACTION", 0.0)
    news, olds, magnitudes = _posteriors(loc, scans, _begin(start))
    _assert_same(news, olds, magnitudes)
    # the path under test took every update (the oracle multiplies every compared slice)
    assert calls["sparse"] > 0 if path == "sparse" else calls["sparse"] == 0


def test_repeated_updates_rescale_the_raised_slices(building, calls, monkeypatch):
    """5 updates on the same scan from a uniform belief, likelihood_floor 1e-10: the best
    slices are raised by up to 1e10 each time, so they pass RESCALE_ABOVE = 1e30 and are
    rescaled; the posterior stays the oracle's."""
    loc, scans = building
    monkeypatch.setitem(loc.params, "likelihood_floor", 1e-10)
    tops = []
    monkeypatch.setattr(loc.belief, "normalise", lambda: (tops.append(loc.belief.top.max()),
                                                          GridBelief.normalise(loc.belief)))
    news, olds, magnitudes = _posteriors(loc, scans[:1] * 5, _begin("uniform"))
    _assert_same(news, olds, magnitudes)
    assert calls["rescaled"] >= 1, calls
    assert max(tops) <= RESCALE_ABOVE


def test_a_floor_below_one_over_max_gain_takes_the_dense_path(building, calls, monkeypatch):
    loc, scans = building
    monkeypatch.setitem(loc.params, "likelihood_floor", 1e-25)  # raising by 1e25 is above MAX_GAIN
    news, olds, magnitudes = _posteriors(loc, scans, _begin("uniform"))
    _assert_same(news, olds, magnitudes)
    assert calls["sparse"] == 0 and calls["dense"] > 0


def _brute_force(ll, h, floor):
    """(row, cell, factor) of every state above the floor, factor its likelihood over the floor's."""
    top = float(np.max(ll.astype(np.float64) + h[:, None]))
    excess = ll.astype(np.float64) + h[:, None] - top - floor
    rows, cells = np.nonzero(excess > 0)
    return rows, cells, np.exp(excess[rows, cells])


@pytest.mark.parametrize("limit", [np.inf, 1005])
def test_candidates_chunk_by_chunk_are_the_states_above_the_final_floor(limit):
    """The first chunk's best is 0, so all its 1000 states are within its floor; the
    second chunk's spikes (15 to 20) raise the floor above them. With a limit of 1005 the
    second chunk's states overflow it until the first chunk's are dropped; either way the
    result is the states above the final floor, with their factors."""
    rng = np.random.default_rng(0)
    n_rows, cells, floor = 8, 500, math.log(1e-3)
    ll = np.zeros((n_rows, cells), np.float32)
    ll[2, rng.choice(cells, 6, replace=False)] = rng.uniform(15.0, 20.0, 6)
    ll[3, rng.choice(cells, 4, replace=False)] = rng.uniform(15.0, 20.0, 4)
    ll[5, :7] = -np.inf  # states the robot cannot be in
    h = rng.uniform(-1.0, 0.0, n_rows)
    rows, cols, factors = _brute_force(ll, h, floor)
    assert rows.size == 10 and set(rows) == {2, 3}
    found = angle_histogram._Candidates(h, floor, limit)
    mask = np.empty((2, cells), bool)
    counts = []
    for r in range(0, n_rows, 2):  # chunks of 2 rows; slice numbers 10 + row
        block = ll[r:r + 2]
        assert found.add(10 + r, r, block, block.max(axis=1).astype(np.float64), mask)
        counts.append(found.count)
    assert counts[0] == 2 * cells and counts[-1] == (10 if limit < np.inf else 2 * cells + 10)
    top = float(np.max(ll.max(axis=1) + h))
    got = [(first - 10 + flat // cells, flat % cells, f) for first, flat, f in found.raised(top, cells)]
    got_rows, got_cols, got_factors = (np.concatenate(x) for x in zip(*got, strict=True))
    order = np.lexsort((got_cols, got_rows))
    assert np.array_equal(got_rows[order], rows) and np.array_equal(got_cols[order], cols)
    np.testing.assert_allclose(got_factors[order], factors, rtol=1e-12)
    assert factors.min() > 1.0


def test_candidates_say_when_too_many_beat_the_floor():
    ll = np.zeros((2, 100), np.float32)  # every state as good as the best
    found = angle_histogram._Candidates(np.zeros(2), math.log(1e-3), 150)
    mask = np.empty((1, 100), bool)
    assert found.add(0, 0, ll[:1], np.zeros(1), mask)
    assert not found.add(1, 1, ll[1:], np.zeros(1), mask)
