"""The moving strategy's per-scan loops, compiled (numba, cached on disk after the first run).

The strategy reads every scan (10 a second) with a few dozen small numpy operations; two of
them were most of its time: the runs of no-return beams (`laser_areas.invalid_areas`) and the
wall's level (`moving_strategy._wall_level`, a levels x beams membership table). These loops
compute the same values from the same float operations, compared and counted only, never
summed in another order, so the results are the numpy code's bit for bit
(tests/test_laser_areas.py and tests/test_table3_speed.py keep the numpy code as oracles).
"""

from __future__ import annotations

import numba
import numpy as np


@numba.njit(cache=True, nogil=True)
def no_return_runs(ranges: np.ndarray, join_wrap: bool) -> tuple[np.ndarray, np.ndarray, int]:
    """(first beam, length) of each run of +inf ranges in beam order, and how many beams are
    +inf. `join_wrap`: a run ending at the last beam goes on into a run at the first (a
    full-circle scan): joined, listed last, at the later run's first beam."""
    n = ranges.shape[0]
    starts = np.empty(n // 2 + 1, np.int64)
    lengths = np.empty(n // 2 + 1, np.int64)
    k = 0
    count = 0
    i = 0
    while i < n:
        if ranges[i] == np.inf:
            j = i
            while j < n and ranges[j] == np.inf:
                j += 1
            starts[k] = i
            lengths[k] = j - i
            count += j - i
            k += 1
            i = j
        else:
            i += 1
    if join_wrap and k >= 2 and ranges[0] == np.inf and ranges[n - 1] == np.inf:
        lengths[k - 1] += lengths[0]
        for m in range(k - 1):
            starts[m] = starts[m + 1]
            lengths[m] = lengths[m + 1]
        k -= 1
    return starts[:k], lengths[:k], count


@numba.njit(cache=True, nogil=True)
def wall_level_index(along: np.ndarray, lateral: np.ndarray, levels: np.ndarray, near: float, need: float,
                     share_of_widest: float) -> int:
    """The index of the first of `levels` whose members (the beams within `near` of it) are at
    least `need` and span along at least `share_of_widest` of the widest such span."""
    extent = np.zeros(levels.shape[0])
    for i in range(levels.shape[0]):
        level = levels[i]
        count = 0
        lo = np.inf
        hi = -np.inf
        for j in range(lateral.shape[0]):
            if abs(lateral[j] - level) <= near:
                count += 1
                a = along[j]
                if a < lo:
                    lo = a
                if a > hi:
                    hi = a
        if count >= need:
            extent[i] = hi - lo
    cut = share_of_widest * extent.max()
    for i in range(levels.shape[0]):
        if extent[i] >= cut:
            return i
    return 0
