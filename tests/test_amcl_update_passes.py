"""AMCL's per-update steps as rewritten for speed (docs/amcl_speed.md, fourth pass) compute
what the code they replaced computed, bit for bit, and draw the same random numbers: the
replaced code is kept here verbatim as the oracle (`reference_*`), and each test runs both
from the same generator state on clouds like a replay's (tracking clouds of 500-2000
particles in a few bins, one bin, spread over many, with and without random particles)."""

from __future__ import annotations

import copy

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from stack.amcl import kld
from stack.amcl.recovery import AugmentedMcl, FreeSpaceSampler
from stack.amcl.resampling import AdaptiveResampler, low_variance_indices
from stack.maps import FREE, OCCUPIED, OccupancyGrid


def _grid() -> OccupancyGrid:
    data = np.full((80, 160), FREE, dtype=np.int8)
    data[[0, -1], :] = data[:, [0, -1]] = OCCUPIED
    return OccupancyGrid(data, 0.05)


GRID = _grid()
FREE_SPACE = FreeSpaceSampler(GRID)


def reference_resample(self: AdaptiveResampler, particles, weights, rng):
    """AdaptiveResampler.resample before the prefix search (commit 0d8072a)."""
    m = self.max_particles
    w_diff = self.recovery.w_diff()
    bins = kld.binned(particles)
    cumulative = np.cumsum(weights, dtype=np.float64)
    copies = rng.permutation(low_variance_indices(weights, m, rng, cumulative))
    labels = bins.label[copies]
    n_bins = len(bins.keys)
    randoms = np.zeros((0, 3))
    is_random = rng.random(m) < w_diff if w_diff > 0 else None
    if is_random is not None and is_random.any():
        randoms = self.free_space.sample(int(is_random.sum()), rng)
        extra = kld.binned(randoms)
        labels = labels.copy()
        labels[is_random] = n_bins + extra.label
        n_bins += len(extra.keys)
    n = kld.stop_count_labels(labels, n_bins, self.min_particles, self.max_particles, self.pf_err, self.pf_z)
    n_random = int(is_random[:n].sum()) if is_random is not None else 0
    index = low_variance_indices(weights, n - n_random, rng, cumulative)
    self.last_random = n_random
    if w_diff > 0:
        self.recovery.reset()
    if n_random:
        self.last_bins = None
        return np.vstack([particles[index], randoms[:n_random]])
    self.last_bins = bins.take(index)
    return particles[index]


def cloud(rng, n: int, spread: float, yaw_spread: float) -> np.ndarray:
    centre = rng.uniform([1.0, 1.0, -np.pi], [6.0, 3.0, np.pi])
    p = centre + rng.normal(0.0, [spread, spread, yaw_spread], (n, 3))
    p[:, 2] = (p[:, 2] + np.pi) % (2 * np.pi) - np.pi
    return p


def _resampler(w_diff: float) -> AdaptiveResampler:
    recovery = AugmentedMcl(0.001, 0.1)
    if w_diff > 0:  # w_fast below w_slow: w_diff = 1 - w_fast / w_slow
        recovery.w_slow, recovery.w_fast = 1.0, 1.0 - w_diff
    return AdaptiveResampler(500, 2000, 0.05, 0.99, recovery, FREE_SPACE)


@given(seed=st.integers(0, 2 ** 32 - 1), n=st.sampled_from([501, 737, 2000]),
       spread=st.sampled_from([0.0, 0.02, 0.1, 0.6, 3.0]), w_diff=st.sampled_from([0.0, 0.0, 0.05, 0.6]),
       updates=st.integers(1, 4))
@settings(max_examples=150, deadline=None)
def test_resample_is_the_old_resample(seed, n, spread, w_diff, updates):
    rng = np.random.default_rng(seed)
    particles = cloud(rng, n, spread, spread / 3)
    new, old = _resampler(w_diff), _resampler(w_diff)
    rng_new, rng_old = np.random.default_rng(seed + 1), np.random.default_rng(seed + 1)
    p_new = p_old = particles
    for _ in range(updates):  # successive resamples: the prefix follows the last set's size
        weights = rng.random(len(p_new)) ** 4
        weights /= weights.sum()
        p_new = new.resample(p_new, weights, rng_new)
        p_old = reference_resample(old, p_old, weights, rng_old)
        assert np.array_equal(p_new, p_old)
        assert new.last_random == old.last_random
        assert (new.last_bins is None) == (old.last_bins is None)
        if new.last_bins is not None:
            assert np.array_equal(new.last_bins.keys, old.last_bins.keys)
            assert np.array_equal(new.last_bins.label, old.last_bins.label)
        assert rng_new.bit_generator.state == rng_old.bit_generator.state
        assert (new.recovery.w_slow, new.recovery.w_fast) == (old.recovery.w_slow, old.recovery.w_fast)


def test_resample_of_a_one_bin_cloud_takes_the_cap():
    """k <= 1: nav2 draws to max_particles; the prefix search finds no stop and reads all."""
    rng = np.random.default_rng(3)
    particles = np.column_stack([np.full(800, 1.2), np.full(800, 1.3), np.full(800, 0.05)])
    r = _resampler(0.0)
    r._last_n = 501
    out = r.resample(particles, np.full(800, 1 / 800), rng)
    assert len(out) == 2000


def test_permuting_indices_draws_as_permuting_the_copies():
    """The identity the rewrite rests on: rng.permutation(a) == a[rng.permutation(len(a))]."""
    a = np.random.default_rng(0).integers(0, 500, 2000)
    r1, r2 = np.random.default_rng(9), np.random.default_rng(9)
    assert np.array_equal(r1.permutation(a), a[r2.permutation(len(a))])
    assert r1.bit_generator.state == r2.bit_generator.state


def reference_moments(particles, weights, label, c):
    """clusters._moments before the one-label reduction (commit 0d8072a)."""
    w = weights.astype(np.float64)
    weight = np.bincount(label, weights=w, minlength=c)
    safe = np.where(weight > 0, weight, 1.0)
    x, y, yaw = particles[:, 0], particles[:, 1], particles[:, 2]
    mx = np.bincount(label, w * x, c) / safe
    my = np.bincount(label, w * y, c) / safe
    mc = np.bincount(label, w * np.cos(yaw), c) / safe
    ms = np.bincount(label, w * np.sin(yaw), c) / safe
    cov = np.zeros((c, 3, 3))
    dx, dy = (x - mx[0], y - my[0]) if c == 1 else (x - mx[label], y - my[label])
    wdx = w * dx
    cov[:, 0, 0] = np.bincount(label, wdx * dx, c) / safe
    cov[:, 1, 1] = np.bincount(label, w * dy * dy, c) / safe
    cov[:, 0, 1] = cov[:, 1, 0] = np.bincount(label, wdx * dy, c) / safe
    r = np.clip(np.hypot(mc, ms), 1e-300, 1.0)
    cov[:, 2, 2] = -2.0 * np.log(r)
    mean = np.column_stack([mx, my, np.arctan2(ms, mc)])
    return weight, mean, cov


def _bits_equal(a, b) -> bool:
    a, b = np.asarray(a), np.asarray(b)
    return a.dtype == b.dtype and a.shape == b.shape and a.tobytes() == b.tobytes()  # -0.0 and NaN bits too


@given(seed=st.integers(0, 2 ** 32 - 1), n=st.sampled_from([1, 2, 3, 501, 2000]),
       spread=st.sampled_from([0.0, 0.01, 0.5, 4.0]), zeros=st.booleans())
@settings(max_examples=200, deadline=None)
def test_one_cluster_moments_are_the_bincount_sums(seed, n, spread, zeros):
    from stack.amcl.clusters import _moments

    rng = np.random.default_rng(seed)
    particles = cloud(rng, n, spread, spread)
    if zeros:  # zero weights and coordinates: the sums' signed zeros as bincount leaves them
        particles[rng.random(n) < 0.5, :2] = -0.0
    weights = rng.random(n) * (rng.random(n) < 0.8 if zeros else 1.0)
    if weights.sum() > 0:
        weights /= weights.sum()
    label = np.zeros(n, dtype=np.int64)
    for got, want in zip(_moments(particles, weights, label, 1), reference_moments(particles, weights, label, 1)):
        assert _bits_equal(got, want)


@given(seed=st.integers(0, 2 ** 32 - 1), spread=st.sampled_from([0.05, 0.3, 1.0, 3.0]))
@settings(max_examples=100, deadline=None)
def test_clusters_are_the_old_clusters(seed, spread):
    """cluster() over one or several clusters (two clouds apart, or one): the moments of each."""
    from stack.amcl.clusters import cluster

    rng = np.random.default_rng(seed)
    particles = np.vstack([cloud(rng, 300, spread, spread / 4), cloud(rng, 200, spread / 2, 0.05)])
    weights = rng.random(500)
    weights /= weights.sum()
    got = cluster(particles, weights)
    bins = kld.binned(particles)
    assert all(_bits_equal(g, w) for g, w in zip(
        (got.weight, got.mean, got.cov), _reference_cluster(particles, weights, bins)))


def _reference_cluster(particles, weights, bins):
    from stack.amcl.clusters import _one_box, bin_components

    if len(bins.keys) and _one_box(bins.keys):
        label = np.zeros(len(bins.label), dtype=np.int64)
    else:
        occupied = np.bincount(bins.label, minlength=len(bins.keys)) > 0
        if occupied.all():
            label = bin_components(bins.keys)[bins.label]
        else:
            compact = np.cumsum(occupied) - 1
            label = bin_components(bins.keys[occupied])[compact[bins.label]]
    c = int(label.max()) + 1
    weight, mean, cov = reference_moments(particles, weights, label, c)
    order = np.argsort(-weight, kind="stable")
    return weight[order], mean[order], cov[order]


def test_a_large_field_and_its_tables_come_back_from_disk_bit_for_bit(tmp_path, monkeypatch):
    """The disk cache of stack/amcl/likelihood_field.py: a large field (DISK_CACHE_MIN_CELLS)
    and its log-pz table are written once, read back equal to what is built, rebuilt with a
    warning when the file is damaged, and never written with the cache off."""
    import warnings

    import stack.amcl.likelihood_field as lf
    from stack.maps.disk_cache import CACHE_ENV, CacheWarning

    monkeypatch.setenv(CACHE_ENV, str(tmp_path))
    data = np.full((120, 500), FREE, dtype=np.int8)
    data[[0, -1], :] = data[:, [0, -1]] = OCCUPIED
    data[40:60, 100:130] = OCCUPIED
    grid = OccupancyGrid(data, 0.05, (-1.0, 2.0, 0.0))
    assert grid.width * grid.height * 9 >= lf.DISK_CACHE_MIN_CELLS
    model = lambda f: lf.LikelihoodFieldProbModel(f, 0.5, 0.5, 0.1)  # noqa: E731
    key = ("log_pz", 0.5, 0.5, 0.1, 8.0)
    fn = lambda d: np.log(model(None).pz(np.asarray(d, dtype=np.float64), 8.0))  # noqa: E731
    built = lf.edge_distance_field(grid, 2.0, 3)
    lf._FIELDS.clear()
    first = lf.LikelihoodField(grid, 2.0, 3)
    table = first.table(key, fn, dtype=np.float64)[0]
    files = sorted(tmp_path.glob("likelihood_field_*.npz"))
    assert len(files) == 2 and _bits_equal(first.distance, built) and _bits_equal(table, fn(built))
    lf._FIELDS.clear()
    again = lf.LikelihoodField(grid, 2.0, 3)  # from disk
    assert _bits_equal(again.distance, built) and _bits_equal(again.table(key, fn, dtype=np.float64)[0], table)
    for f in files:
        f.write_bytes(f.read_bytes()[:100])
    lf._FIELDS.clear()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        third = lf.LikelihoodField(grid, 2.0, 3)
        assert _bits_equal(third.distance, built) and _bits_equal(third.table(key, fn, dtype=np.float64)[0], table)
    assert sum(issubclass(w.category, CacheWarning) for w in caught) == 2
    monkeypatch.setenv(CACHE_ENV, "off")
    for f in tmp_path.glob("*.npz"):
        f.unlink()
    lf._FIELDS.clear()
    lf.LikelihoodField(grid, 2.0, 3).table(key, fn, dtype=np.float64)
    assert not list(tmp_path.glob("*.npz"))
    lf._FIELDS.clear()
