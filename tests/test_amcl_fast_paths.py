"""The per-update shortcuts of AMCL (docs/amcl_speed.md) compute what the numpy calls they
replace compute, bit for bit: np.unique's first indices and inverse, the components'
labels ranked by root, np.unwrap for the deskew's headings, the KLD limits."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from stack.amcl.clusters import bin_components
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
