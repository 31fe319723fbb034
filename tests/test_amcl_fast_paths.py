"""The per-update shortcuts of AMCL (docs/amcl_speed.md) compute what the numpy calls they
replace compute, bit for bit: np.unique's first indices and inverse, the components'
labels ranked by root, np.unwrap for the deskew's headings, the KLD limits."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from stack.amcl.clusters import _one_box, bin_components, cluster
from stack.amcl.kld import _limits_up_to, first_and_inverse, kld_limit, stop_count, stop_count_labels
from stack.core.odometry_buffer import _unwrap

ids = arrays(np.int64, st.integers(1, 300), elements=st.integers(-5, 40))


@given(ids)
@settings(max_examples=200, deadline=None)
def test_first_and_inverse_is_np_unique(a):
    _, first, inverse = np.unique(a, return_index=True, return_inverse=True)
    f, inv = first_and_inverse(a)
    assert np.array_equal(f, first) and np.array_equal(inv, inverse.ravel())


@given(arrays(np.int64, st.tuples(st.integers(1, 60), st.just(3)), elements=st.integers(-3, 3)))
@settings(max_examples=200, deadline=None)
def test_components_are_labelled_by_root_order(keys):
    keys = np.unique(keys, axis=0)
    keys[:, 2] %= 36
    keys = np.unique(keys, axis=0)
    labels = bin_components(keys)
    assert labels.dtype == np.intp and labels.min() == 0
    # the label of a component is its rank by smallest member bin, as np.unique(roots) gave
    firsts = [np.flatnonzero(labels == c)[0] for c in range(labels.max() + 1)]
    assert firsts == sorted(firsts)


@given(arrays(np.int64, st.tuples(st.integers(1, 12), st.just(3)), elements=st.integers(-2, 2)),
       st.integers(0, 35))
@settings(max_examples=300, deadline=None)
def test_one_box_means_one_component_across_the_heading_wrap(keys, yaw0):
    keys[:, 2] = (keys[:, 2] + yaw0) % 36  # clouds around every heading, the wrap (bins 0 and 35) among them
    keys = np.unique(keys, axis=0)
    if _one_box(keys):
        assert bin_components(keys).max() == 0


def test_a_cloud_heading_west_is_one_cluster_without_the_search():
    rng = np.random.default_rng(2)
    particles = np.column_stack([rng.normal(3.1, 0.05, 500), rng.normal(1.2, 0.05, 500), rng.normal(np.pi, 0.05, 500)])
    particles[:, 2] = (particles[:, 2] + np.pi) % (2 * np.pi) - np.pi  # yaw bins 0 and 35
    weights = rng.random(500)
    weights /= weights.sum()
    from stack.amcl.kld import binned

    keys = binned(particles).keys
    assert set(keys[:, 2]) == {0, 35} and _one_box(keys)
    c = cluster(particles, weights)
    assert c.count == 1 and (c.labels == 0).all()


angles = st.floats(-10, 10, allow_nan=False) | st.sampled_from([np.pi, -np.pi, 2 * np.pi, 0.0])


@given(st.lists(angles, min_size=1, max_size=120))
@settings(max_examples=300, deadline=None)
def test_unwrap_is_np_unwrap(values):
    a = np.array(values, dtype=np.float64)
    assert np.array_equal(_unwrap(a), np.unwrap(a))


def test_cached_limits_are_kld_limit_and_the_stop_count_unchanged():
    rng = np.random.default_rng(0)
    for k_max in (0, 1, 5, 80):
        assert np.array_equal(_limits_up_to(k_max, 500, 2000, 0.05, 0.99),
                              kld_limit(np.arange(k_max + 1), 500, 2000, 0.05, 0.99))
    for _ in range(20):
        labels = rng.integers(0, rng.integers(1, 200), 2000)
        assert stop_count_labels(labels, int(labels.max()) + 1, 500, 2000, 0.05, 0.99) == \
            stop_count(labels, 500, 2000, 0.05, 0.99)


@given(st.floats(allow_nan=True, allow_infinity=True) | st.sampled_from([np.pi, -np.pi, 3 * np.pi, -0.0, 1e-300]))
@settings(max_examples=500, deadline=None)
def test_scalar_wrap_angle_mod_is_numpys(a):
    from stack.core.se2 import wrap_angle_mod

    with np.errstate(invalid="ignore"):
        expected = float((np.float64(a) + np.pi) % (2.0 * np.pi) - np.pi)
    got = wrap_angle_mod(a)
    assert type(got) is float
    assert np.array_equal(np.float64(got), np.float64(expected), equal_nan=True)
    assert np.signbit(got) == np.signbit(expected)
