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
# The twin's steps: a smaller share than the updates' (a live run spends much of its time
# stepping the twin): a 5 ms reference runs about every 10 simulated s at 27 ms a simulated s
# (2 %: its CPU time barely moves, so few runs suffice; twin figures and the Table 3 sweep's
# cost measured at 10 % and 2 %: docs/timing.md)
TWIN_REFERENCE_BUDGET = 0.02
# ... but never fewer than TWIN_REFERENCE_RUNS_MIN reference runs, one every
# TWIN_REFERENCE_SPACING timed calls until there are: at 2 % a corridor drive timed 4-5
# runs, and one slow run among them raised the normalised factor from ~40 to 55-76, a
# false pass of the 50 x gate in 4 of 32 runs (docs/timing.md, "Few reference runs").
TWIN_REFERENCE_RUNS_MIN, TWIN_REFERENCE_SPACING = 12, 50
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


class InterleavedReference:
    """The reference work, timed between updates: `tick(update_seconds)` after each update
    (its CPU seconds; the reference run skipped while over REFERENCE_BUDGET), `seconds()` the
    median CPU time of the last REFERENCE_WINDOW reference runs (nan before the first)."""

    def __init__(self, grid: OccupancyGrid) -> None:
        self.work = ReferenceWork(grid)
        self.work.seconds()  # first call: caches warm, not timed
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

    Both sides are CPU time (process_time), not wall time, and each call is divided by the
    mean CPU time of the last REFERENCE_WINDOW reference runs. The twin's figure is a sum
    over every step and capture, and a competing load mostly preempts: a preemption lands
    in the sum in full but in a few of ~50 reference runs or none, so wall-time ratios
    swung from 36 to 76 with a neighbour burning a core (docs/timing.md, "Design"). CPU
    time leaves preemption out of both sides; what a load still does to the CPU (shared
    caches, a busy sibling core, the clock) the reference timed at the same moments shares.
    The reference runs while its CPU time is within TWIN_REFERENCE_BUDGET of the twin's, and
    every TWIN_REFERENCE_SPACING calls while fewer than TWIN_REFERENCE_RUNS_MIN have run;
    each call is divided by the median of the last REFERENCE_WINDOW runs (a median: one slow
    run must not move the figure), and `speed` gives no figure from fewer than
    TWIN_REFERENCE_RUNS_MIN runs."""

    def __init__(self) -> None:
        self.work = ReferenceWork(twin_reference_grid())
        self.work.seconds()  # first call: caches warm, not timed
        self.recent: collections.deque[float] = collections.deque(maxlen=REFERENCE_WINDOW)  # CPU s per run
        self.wall_seconds = self.cpu_seconds = 0.0  # of the twin's calls
        self.reference_cpu_seconds = 0.0  # of every reference run
        self.reference_units = 0.0  # the twin's CPU time in reference runs
        self.reference_runs = 0
        self._since = 0  # timed calls since the last reference run
        self._median = float("nan")

    def timed(self, fn, *args):
        c0, t0 = wallclock.process_time(), wallclock.perf_counter()
        out = fn(*args)
        self.wall_seconds += wallclock.perf_counter() - t0
        cpu = wallclock.process_time() - c0
        self.cpu_seconds += cpu
        self._since += 1
        if (not self.recent or self.reference_cpu_seconds <= TWIN_REFERENCE_BUDGET * self.cpu_seconds
                or (self.reference_runs < TWIN_REFERENCE_RUNS_MIN and self._since >= TWIN_REFERENCE_SPACING)):
            c0 = wallclock.process_time()
            self.work.seconds()
            spent = wallclock.process_time() - c0
            self.reference_cpu_seconds += spent
            self.reference_runs += 1
            self._since = 0
            self.recent.append(spent)
            self._median = float(np.median(self.recent))
        if self._median > 0:  # a reference run shorter than the CPU clock's tick (none measured) adds nothing
            self.reference_units += cpu / self._median
        return out

    def speed(self, sim_seconds: float) -> dict[str, float]:
        """twin_speed of what was timed; empty when fewer than TWIN_REFERENCE_RUNS_MIN
        reference runs were timed (a run too short for a figure that holds)."""
        if self.reference_runs < TWIN_REFERENCE_RUNS_MIN:
            return {}
        return twin_speed(sim_seconds, self.wall_seconds, self.reference_units)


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
