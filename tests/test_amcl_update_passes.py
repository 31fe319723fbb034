"""AMCL's per-update steps as trimmed for speed (docs/amcl_speed.md, fourth pass) compute what
the code they replaced computed, bit for bit: the mean weight the recovery averages are fed,
and the selected ranges of a scan (the replaced expressions kept here as the oracle)."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from stack.amcl.scan import beam_indices, scan_beams
from stack.msgs import Header, LaserScan, Time


def _bits_equal(a, b) -> bool:
    a, b = np.asarray(a), np.asarray(b)
    return a.dtype == b.dtype and a.shape == b.shape and a.tobytes() == b.tobytes()


@given(seed=st.integers(0, 2 ** 32 - 1), n=st.integers(1, 3000))
@settings(max_examples=200, deadline=None)
def test_the_mean_weight_is_the_total_over_the_count(seed, n):
    """Amcl._sensor_update feeds the recovery averages total / n for weights.mean()."""
    rng = np.random.default_rng(seed)
    weights = rng.random(n) ** rng.uniform(1, 30) * 10.0 ** rng.uniform(-300, 0)
    total = weights.sum()
    assert float(total / len(weights)) == float(weights.mean())


@given(arrays(np.float32, st.integers(1, 900), elements=st.floats(-1, 20, width=32) | st.just(np.inf) | st.just(np.nan)),
       st.integers(1, 120), st.booleans())
@settings(max_examples=150, deadline=None)
def test_scan_beams_takes_the_ranges_it_took(ranges, max_beams, as_list):
    """scan_beams converts the selected ranges to float64, not all of them first."""
    scan = LaserScan(header=Header(stamp=Time(sec=1, nanosec=0), frame_id="laser"), angle_min=-3.1,
                     angle_max=3.1, angle_increment=6.2 / len(ranges), time_increment=0.0, scan_time=0.1,
                     range_min=0.15, range_max=12.0, ranges=list(map(float, ranges)) if as_list else ranges)
    indices = beam_indices(len(ranges), max_beams, "likelihood_field_prob")
    beams = scan_beams(scan, indices, (0.1, 0.0, 0.0), 12.0, 0.15)
    raw = np.asarray(scan.ranges, dtype=np.float64)[indices]  # the expression it replaced
    assert _bits_equal(beams.ranges, np.where(raw <= 0.15, 12.0, raw))
