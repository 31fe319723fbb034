"""Update times as ratios against reference work done at the same moments.

A shared 2-core machine runs a localizer's update two or three times slower whenever a
neighbour is busy, so a wall time says little about the code. What survives the load is
the ratio of the update to a fixed piece of reference work timed right next to it: the
pump offers a tick of `ReferenceWork` after every update (`InterleavedReference.tick`),
and each update is divided by the median of the last REFERENCE_WINDOW reference timings,
so a load that comes and goes during the run slows both sides of the ratio alike.

The reference work is ray casting on the run's own map (the operation every method's
sensor model rests on): REFERENCE_POSES poses x REFERENCE_BEAMS beams to REFERENCE_RANGE,
seeded so every run of a map times the same work; it lasts about as long as an AMCL update
(a few ms), which matters: a much shorter reference (0.4 ms of array reads) is rarely
preempted by a neighbour while the update is, and its ratio moved 35 % under a burning
process where this one moved under 10 %. A tick is skipped while the reference's total time
is above REFERENCE_BUDGET of the updates' total (the first update always ticks), so timing
costs the stack at most that fraction.
"""

from __future__ import annotations

import collections
import math
import time as wallclock

import numpy as np

from stack.maps import OccupancyGrid, cast_rays

REFERENCE_POSES, REFERENCE_BEAMS, REFERENCE_RANGE = 10, 36, 8.0
REFERENCE_WINDOW = 9  # reference timings an update is divided by the median of (its neighbours in time)
REFERENCE_BUDGET = 0.25  # the reference's share of the updates' time, at most


class ReferenceWork:
    """A fixed ray-casting workload on `grid`: poses drawn (seed 0) from its free cells."""

    def __init__(self, grid: OccupancyGrid) -> None:
        rng = np.random.default_rng(0)
        free = np.argwhere(grid.free_mask)
        cells = free[rng.integers(0, len(free), REFERENCE_POSES)] if len(free) else np.zeros((REFERENCE_POSES, 2), int)
        xy = grid.cell_to_world(cells[:, ::-1])
        self.grid = grid
        self.poses = np.column_stack([xy, rng.uniform(-math.pi, math.pi, REFERENCE_POSES)])
        self.angles = np.linspace(-math.pi, math.pi, REFERENCE_BEAMS, endpoint=False)

    def seconds(self) -> float:
        """Wall time of one run of the work."""
        t0 = wallclock.perf_counter()
        cast_rays(self.grid, self.poses, self.angles, REFERENCE_RANGE)
        return wallclock.perf_counter() - t0


class InterleavedReference:
    """The reference work, timed between updates: `tick(update_seconds)` after each update
    (skipped while over REFERENCE_BUDGET), `seconds()` the median of the last
    REFERENCE_WINDOW timings (nan before the first)."""

    def __init__(self, grid: OccupancyGrid) -> None:
        self.work = ReferenceWork(grid)
        self.work.seconds()  # first call: caches warm, not timed
        self.recent: collections.deque[float] = collections.deque(maxlen=REFERENCE_WINDOW)
        self.reference_total = self.update_total = 0.0
        self._median = float("nan")  # of `recent`, kept as it changes: tick runs after every scan

    def tick(self, update_seconds: float) -> float:
        self.update_total += update_seconds
        if not self.recent or self.reference_total <= REFERENCE_BUDGET * self.update_total:
            spent = self.work.seconds()
            self.reference_total += spent
            self.recent.append(spent)
            self._median = float(np.median(self.recent))
        return self._median

    def seconds(self) -> float:
        return self._median
