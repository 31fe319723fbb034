"""The beams of a scan near a direction, and the median of a few values, without the cost of
the whole scan: the laser areas, the moving strategy and the front wall ask for the beams
within a few degrees of a direction on every scan (800 beams: wrapping every beam's angle
was most of their time). The answers are the whole-scan computation's, bit for bit: the
same angles and wrapped offsets (elementwise), of the same beams, in the same order
(tests/test_table3_speed.py)."""

from __future__ import annotations

import functools
import math

import numpy as np

from stack.core.se2 import wrap_angle
from stack.msgs import LaserScan

MARGIN_BEAMS = 2  # beams either side of a window's ends checked too: the index bounds are rounded


def near(scan: LaserScan, direction: float, half_width: float) -> tuple[np.ndarray, np.ndarray]:
    """(indices, offsets): the beams whose angle lies within half_width of `direction`
    (|wrap_angle(angle - direction)| <= half_width), ascending, and those offsets (rad).
    Read-only: a scan geometry's window is computed once (Text-MCL asks for the one straight
    ahead on every scan)."""
    return _window(len(scan.ranges), scan.angle_increment, scan.angle_min, direction, half_width)


@functools.lru_cache(maxsize=64)
def _window(n: int, inc: float, first: float, direction: float, half_width: float) -> tuple[np.ndarray, np.ndarray]:
    if n == 0 or not (inc > 0 and math.isfinite(inc) and math.isfinite(first) and math.isfinite(direction)) \
            or half_width * 2 >= math.pi:
        index = np.arange(n)
    else:
        last = first + inc * (n - 1)
        turns = range(math.floor((first - direction - half_width) / (2 * math.pi)) - 1,
                      math.ceil((last - direction + half_width) / (2 * math.pi)) + 2)
        spans = []
        for k in turns:
            centre = direction + 2 * math.pi * k
            lo = max(0, math.floor((centre - half_width - first) / inc) - MARGIN_BEAMS)
            hi = min(n - 1, math.ceil((centre + half_width - first) / inc) + MARGIN_BEAMS)
            if lo <= hi:
                spans.append(np.arange(lo, hi + 1))
        index = spans[0] if len(spans) == 1 else np.unique(np.concatenate(spans)) if spans else np.arange(0)
    offsets = wrap_angle(first + inc * index - direction) if len(index) else np.zeros(0)
    keep = np.abs(offsets) <= half_width
    index, offsets = index[keep], offsets[keep]
    index.flags.writeable = offsets.flags.writeable = False
    return index, offsets


def median(values: np.ndarray) -> float:
    """np.median of a 1-d array of finite values, bit for bit (the middle value, or the mean
    (a + b) / 2 of the middle two, as numpy takes it), without its overhead."""
    v = np.sort(values)
    k = len(v) // 2
    if len(v) % 2:
        return float(v[k])
    return float((v[k - 1] + v[k]) / 2)
