"""The corridor's width, measured from the laser as the robot travels along it.

Paper 001 gives w_corridor as a known number of its building (1.85 m). A robot in a
building nobody measured reads it off its own scans: every `spacing` metres of travel one
scan's width (the two wall lines' distances, `moving_strategy.wall_width`, which a door
beside the robot does not widen) is a sample, and the width is the narrowest cluster of
the samples over the last `window` metres that holds at least `min_share` of them, so a
scan that misread a wall (a person walking by, a wall hidden behind a trolley) does not
move it.
"""

from __future__ import annotations

from collections import deque

import numpy as np

from stack.text import beams


class CorridorGauge:
    def __init__(self, spacing: float = 0.05, window: float = 8.0, min_travel: float = 0.0,
                 min_share: float = 0.2, tolerance: float = 0.03) -> None:
        self.spacing, self.min_share, self.tolerance = spacing, min_share, tolerance
        self.min_samples = max(1, round(min_travel / spacing))
        self.samples: deque[float] = deque(maxlen=max(self.min_samples, round(window / spacing)))
        self._last_at: float | None = None
        self.width: float | None = None  # None until min_travel of samples

    def wants(self, travelled: float) -> bool:
        """A reading at `travelled` metres of odometry would be kept (it is `spacing` past the last):
        the caller measures the width only then."""
        return self._last_at is None or abs(travelled - self._last_at) >= self.spacing - 1e-9

    def add(self, travelled: float, side_sum: float | None) -> None:
        """One reading at `travelled` metres of odometry; kept when it is `spacing` past the last."""
        if side_sum is None or not np.isfinite(side_sum) or not self.wants(travelled):
            return
        self._last_at = travelled
        self.samples.append(side_sum)
        if len(self.samples) >= self.min_samples:
            self.width = narrowest_cluster(np.fromiter(self.samples, float), self.min_share, self.tolerance)


def narrowest_cluster(values: np.ndarray, min_share: float, tolerance: float) -> float:
    """The centre of the narrowest cluster: start at the smallest value whose neighbourhood
    (+-tolerance) holds at least min_share of all values (else the densest one), then move
    to the median of the neighbourhood until it settles."""
    v = np.sort(values)
    counts = np.searchsorted(v, v + tolerance, side="right") - np.searchsorted(v, v - tolerance, side="left")
    enough = counts >= min_share * len(v)
    centre = float(v[int(np.argmax(enough))] if enough.any() else v[int(np.argmax(counts))])
    for _ in range(5):
        centre = beams.median(v[np.abs(v - centre) <= tolerance])
    return centre
