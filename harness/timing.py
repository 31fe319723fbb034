"""Update times as ratios against reference work done at the same moments.

A shared 2-core machine runs a localizer's update two or three times slower whenever a
neighbour is busy, so a wall time says little about the code. What survives the load is
the ratio of the update to a fixed piece of reference work timed right next to it: the
pump offers a tick of `ReferenceWork` after every update (`InterleavedReference.tick`),
and each update is divided by the median of the last REFERENCE_WINDOW reference timings,
so a load that comes and goes during the run slows both sides of the ratio alike. Both
sides are CPU time (process_time; one thread per numeric pool, harness/threads.py): a
preemption lands in a long update (a Markov one, about a second) far more often than in a
short one or in a reference run, so wall-time ratios of a fast and a slow method drifted
apart under a competing load; CPU time leaves preemption out (docs/timing.md).

The reference work is ray casting on the run's own map (the operation every method's
sensor model rests on): REFERENCE_POSES poses x REFERENCE_BEAMS beams to REFERENCE_RANGE,
seeded so every run of a map times the same work; it lasts about as long as an AMCL update
(a few ms), which matters: a much shorter reference (0.4 ms of array reads) is rarely
preempted by a neighbour while the update is, and its ratio moved 35 % under a burning
process where this one moved under 10 %. A tick is skipped while the reference's total time
is above REFERENCE_BUDGET of the updates' total (the first REFERENCE_RUNS_MIN updates always
tick), so timing costs the stack at most that fraction beyond those few runs.

The twin's speed is timed against the same kind of reference work (`TwinStepTimer`): each
physics step and camera capture in CPU time, divided by the reference's CPU time measured
between the steps, cast on one fixed map (`twin_reference_grid`) so that a single nominal
duration of the reference (NOMINAL_REFERENCE_SECONDS) turns the ratio into a real-time
factor on the nominal machine (`twin_speed`; docs/timing.md says why CPU time there).
"""

from __future__ import annotations

import collections
import math
import time as wallclock

import numpy as np

from stack.maps import FREE, OCCUPIED, OccupancyGrid, cast_rays

REFERENCE_POSES, REFERENCE_BEAMS, REFERENCE_RANGE = 10, 36, 8.0
REFERENCE_WINDOW = 9  # reference timings an update is divided by the median of (its neighbours in time)
REFERENCE_BUDGET = 0.10  # the reference's share of the updates' time, at most (CPU time barely moves: few suffice)
# ... except the first REFERENCE_RUNS_MIN updates, each followed by a reference run whatever
# the budget: the ratio of an early update is over the median of the runs so far, and one
# slow run must not be a third or half of it (a fast method's 10 % buys a run every ~30 updates)
REFERENCE_RUNS_MIN = 5
# The twin's steps: reference runs spread over the whole run, each stretch of stepping
# divided by the median of the reference runs within TWIN_REFERENCE_NEIGHBOURS of it (a
# median: one slow run must not move the figure). The stretch after the k-th run lasts
# min(k + 1, TWIN_REFERENCE_EVERY_MAX) x the reference's median CPU time: dense at first, so a
# run of 0.25 s of stepping has its TWIN_REFERENCE_RUNS_MIN, then sparser, so a long run pays
# at most 1 / (1 + TWIN_REFERENCE_EVERY_MAX) (the corridor gate ~13 %, a Table 3 Text-MCL run ~7 %).
# Before, 12 runs all in a drive's first 600 steps normalised the rest too, and a machine
# slowed later in the run (the twin 1.3-1.4 x: a busy sibling core) went unnormalised: 2 of 100
# corridor gate runs with a core burning read 46-48 against a median of 69 (docs/timing.md,
# "Spread reference runs").
TWIN_REFERENCE_EVERY_MAX = 27
TWIN_REFERENCE_NEIGHBOURS = 2
# ... and a run that timed fewer than TWIN_REFERENCE_RUNS_MIN reference runs gives no figure.
TWIN_REFERENCE_RUNS_MIN = 8
# The CPU time of one run of ReferenceWork on twin_reference_grid() on the nominal machine:
# the CI kind, a 2-core AMD EPYC VM (this project's machine), one thread per numeric
# library. Measured 2026-12-23 14:04 UTC at load average 2.6-3.3 with `python -m
# harness.timing`, three times: median CPU time 5.22 / 5.16 / 5.33 ms over 400 / 400 / 200
# runs (the minimum wall times 5.13 / 5.05 / 5.10 ms agree: an unloaded run; the median wall
# times, 9-13 ms, carry the load). Change it only with the reference work itself: normalised
# figures before and after a change of the work do not compare.
NOMINAL_REFERENCE_SECONDS = 5.2e-3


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


def reference_work(grid: OccupancyGrid) -> ReferenceWork:
    """The ReferenceWork of `grid`'s content, made (and run once untimed: its first call warms
    what a first call does) once per process for the last REFERENCE_WORKS_KEPT maps: a sweep
    worker's runs of one map share it rather than paying a run of it per run and stack."""
    key = grid.digest()
    work = _WORKS.get(key)
    if work is None:
        work = _WORKS[key] = ReferenceWork(grid)
        work.seconds()
        while len(_WORKS) > REFERENCE_WORKS_KEPT:
            _WORKS.popitem(last=False)
    _WORKS.move_to_end(key)
    return work


REFERENCE_WORKS_KEPT = 8
_WORKS: collections.OrderedDict[str, ReferenceWork] = collections.OrderedDict()


class InterleavedReference:
    """The reference work, timed between updates: `tick(update_seconds)` after each update
    (its CPU seconds; the reference run skipped while over REFERENCE_BUDGET), `seconds()` the
    median CPU time of the last REFERENCE_WINDOW reference runs (nan before the first)."""

    def __init__(self, grid: OccupancyGrid) -> None:
        self.work = reference_work(grid)
        self.recent: collections.deque[float] = collections.deque(maxlen=REFERENCE_WINDOW)
        self.reference_total = self.update_total = 0.0
        self._median = float("nan")  # of `recent`, kept rather than recomputed at every tick

    def tick(self, update_seconds: float) -> float:
        self.update_total += update_seconds
        if len(self.recent) < REFERENCE_RUNS_MIN or self.reference_total <= REFERENCE_BUDGET * self.update_total:
            c0 = wallclock.process_time()
            self.work.seconds()
            spent = wallclock.process_time() - c0
            self.reference_total += spent
            self.recent.append(spent)
            self._median = float(np.median(self.recent))
        return self._median

    def seconds(self) -> float:
        return self._median


def twin_reference_grid() -> OccupancyGrid:
    """The fixed map the twin's reference work casts on: a 12 x 6 m room at 0.05 m with a
    1 x 1 m pillar off its centre (the same work in every run, whatever the scenario's map)."""
    data = np.full((120, 240), FREE, dtype=np.int8)
    data[[0, -1], :] = data[:, [0, -1]] = OCCUPIED
    data[50:70, 150:170] = OCCUPIED
    return OccupancyGrid(data, 0.05)


def twin_speed(sim_seconds: float, wall_seconds: float, reference_units: float,
               nominal_reference_seconds: float = NOMINAL_REFERENCE_SECONDS) -> dict[str, float]:
    """The twin's speed over a run that simulated `sim_seconds` in `wall_seconds` of stepping,
    which is `reference_units` reference works (each step's CPU time over the reference's
    timed next to it, summed):

    - twin_real_time_factor: sim / wall, the raw figure (the machine's load is in it);
    - twin_step_time_ratio: reference_units / sim, the stepping per simulated second in
      reference works (what a competing load does not change);
    - twin_real_time_factor_normalised: sim / (reference_units x nominal), the real-time
      factor on the nominal machine, where the reference lasts `nominal_reference_seconds`.

    Empty when nothing was stepped (no simulated or no timed time)."""
    if not (sim_seconds > 0 and wall_seconds > 0 and reference_units > 0):
        return {}
    return {"twin_real_time_factor": sim_seconds / wall_seconds,
            "twin_step_time_ratio": reference_units / sim_seconds,
            "twin_real_time_factor_normalised": sim_seconds / (reference_units * nominal_reference_seconds)}


class TwinStepTimer:
    """Times the twin's work (`timed(fn, *args)` around each step and capture) against the
    same kind of reference work, on twin_reference_grid(); `speed(sim_seconds)` is
    twin_speed of what it timed.

    Both sides are CPU time (process_time), not wall time. The twin's figure is a sum over
    every step and capture, and a competing load mostly preempts: a preemption lands in the
    sum in full but in a few reference runs or none, so wall-time ratios swung from 36 to 76
    with a neighbour burning a core (docs/timing.md, "Design"). CPU time leaves preemption
    out of both sides; what a load still does to the CPU (shared caches, a busy sibling core,
    the clock) the reference shares when it is timed at the same moments: the k-th reference
    run is followed by min(k + 1, TWIN_REFERENCE_EVERY_MAX) x the reference's median CPU time
    of stepping before the next, and each stretch of stepping between two runs is divided by
    the median of the runs within TWIN_REFERENCE_NEIGHBOURS of it. `speed` gives no figure
    from fewer than TWIN_REFERENCE_RUNS_MIN runs."""

    def __init__(self) -> None:
        self.work = reference_work(twin_reference_grid())
        self.runs: list[float] = []  # CPU s of each reference run, in order
        self.stretches: list[float] = []  # the twin's CPU s after each reference run (until the next)
        self.wall_seconds = self.cpu_seconds = 0.0  # of the twin's calls
        self.reference_cpu_seconds = 0.0  # of every reference run
        self._recent = float("nan")  # median of the last few runs: when the next one falls due

    @property
    def reference_runs(self) -> int:
        return len(self.runs)

    @property
    def reference_units(self) -> float:
        """The twin's CPU time in reference runs: each stretch over its neighbours' median."""
        runs = np.asarray(self.runs)
        k = TWIN_REFERENCE_NEIGHBOURS
        units = 0.0
        for i, spent in enumerate(self.stretches):
            median = float(np.median(runs[max(0, i - k):i + k + 1]))
            if median > 0:  # a reference run shorter than the CPU clock's tick (none measured) adds nothing
                units += spent / median
        return units

    def timed(self, fn, *args):
        c0, t0 = wallclock.process_time(), wallclock.perf_counter()
        out = fn(*args)
        self.wall_seconds += wallclock.perf_counter() - t0
        cpu = wallclock.process_time() - c0
        self.cpu_seconds += cpu
        if not self.runs or self.stretches[-1] + cpu >= self._stretch():
            if self.runs:
                self.stretches[-1] += cpu
            c0 = wallclock.process_time()
            self.work.seconds()
            spent = wallclock.process_time() - c0
            self.reference_cpu_seconds += spent
            self.runs.append(spent)
            self.stretches.append(0.0 if len(self.runs) > 1 else cpu)
            self._recent = float(np.median(self.runs[-2 * TWIN_REFERENCE_NEIGHBOURS - 1:]))
        else:
            self.stretches[-1] += cpu
        return out

    def speed(self, sim_seconds: float) -> dict[str, float]:
        """twin_speed of what was timed; empty when fewer than TWIN_REFERENCE_RUNS_MIN
        reference runs were timed (a run too short for a figure that holds)."""
        if self.reference_runs < TWIN_REFERENCE_RUNS_MIN:
            return {}
        return twin_speed(sim_seconds, self.wall_seconds, self.reference_units)

    def _stretch(self) -> float:
        """CPU s of stepping after the latest reference run before the next falls due."""
        return min(len(self.runs) + 1, TWIN_REFERENCE_EVERY_MAX) * self._recent


def measure_nominal(runs: int = 400) -> dict[str, float]:
    """The reference work on twin_reference_grid(): the median CPU time over `runs` runs (what
    NOMINAL_REFERENCE_SECONDS holds) and, to check it, the minimum and median wall times."""
    work = ReferenceWork(twin_reference_grid())
    work.seconds()
    walls, cpus = [], []
    for _ in range(runs):
        c0 = wallclock.process_time()
        walls.append(work.seconds())
        cpus.append(wallclock.process_time() - c0)
    return {"min_wall_seconds": min(walls), "median_wall_seconds": float(np.median(walls)),
            "median_cpu_seconds": float(np.median(cpus)), "runs": float(runs)}


if __name__ == "__main__":
    import os
    from harness.threads import limit_threads
    limit_threads()
    print(measure_nominal(), "load average", os.getloadavg())
