"""Metrics of one run and of a sweep, counted as paper 001 counts them.

- An iteration is one filter update: one scan the localizer consumed and answered with
  an estimate.
- A run is converged from the first iteration after which the localizer reports a single
  hypothesis (one particle cluster, one mode) at every iteration to the end; the
  convergence iteration and distance are that iteration's index (1-based) and the distance
  the robot had travelled then.
- A run is a success when it converged and its final estimate is within the success
  criterion of the truth (paper 001: 0.05 m and 0.5 degree), on the right floor.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, field

import numpy as np


@dataclass(frozen=True)
class Sample:
    """One iteration: the estimate and the truth at the scan's time."""

    time: float
    travelled: float  # true path length so far [m] (kidnaps do not count)
    true_pose: tuple[float, float, float]
    true_floor: int
    estimate: tuple[float, float, float]
    position_std: float  # sqrt of the largest eigenvalue of the xy covariance
    hypotheses: int
    update_seconds: float
    reference_seconds: float = float("nan")  # the reference work at that moment (harness/timing.py)
    estimated_floor: int | None = None  # None: the method does not estimate floors
    best_probability: float | None = None  # grid methods: probability of the best state

    @property
    def position_error(self) -> float:
        return math.hypot(self.estimate[0] - self.true_pose[0], self.estimate[1] - self.true_pose[1])

    @property
    def heading_error(self) -> float:
        d = self.estimate[2] - self.true_pose[2]
        return abs(math.atan2(math.sin(d), math.cos(d)))


@dataclass(frozen=True)
class RunEvent:
    time: float
    travelled: float
    kind: str
    detail: str


@dataclass
class RunRecord:
    samples: list[Sample] = field(default_factory=list)
    events: list[RunEvent] = field(default_factory=list)
    truth_path: list[tuple[float, float, float]] = field(default_factory=list)  # (t, x, y) each odometry tick
    distance_travelled: float = 0.0


def within(sample: Sample, max_position: float, max_heading: float) -> bool:
    if sample.estimated_floor is not None and sample.estimated_floor != sample.true_floor:
        return False
    return sample.position_error <= max_position and sample.heading_error <= max_heading


def convergence_index(samples: list[Sample]) -> int | None:
    """Index of the first sample from which every sample has a single hypothesis."""
    index = None
    for i in range(len(samples) - 1, -1, -1):
        if samples[i].hypotheses != 1:
            break
        index = i
    return index


FIRST_METRE = 1.0  # m of true path: the start-up transient that tracking metrics leave out
# A wrong jump (docs/scenarios.md, "Definitions"): the estimate moves more than WRONG_JUMP m
# in one iteration to a pose more than WRONG_JUMP m from the truth, from a pose within
# TRACKING_ERROR of it. 1 m: a door width (paper 001: 0.90 m), five times less than the door
# spacing, so a plate read at the wrong door always counts and tracking noise never does.
WRONG_JUMP = 1.0  # m
TRACKING_ERROR = 0.5  # m
WRONG_DOOR_TOLERANCE = 0.25  # of a door spacing


def run_metrics(record: RunRecord, max_position: float, max_heading: float,
                door_spacing: float | None = None) -> dict[str, float]:
    """`door_spacing`: the spacing of a corridor's evenly spaced doors, for `wrong_door`."""
    samples = record.samples
    m: dict[str, float] = {"iterations": float(len(samples)), "distance_travelled": record.distance_travelled,
                           "collisions": float(sum(e.kind == "contact" and e.detail != "end" for e in record.events))}
    if not samples:
        m.update(converged=0.0, success=0.0)
        return m
    last = samples[-1]
    m["final_position_error"] = last.position_error
    m["final_heading_error"] = math.degrees(last.heading_error)
    if last.estimated_floor is not None:
        m["wrong_floor"] = float(last.estimated_floor != last.true_floor)
    i = convergence_index(samples)
    converged = i is not None
    m["converged"] = float(converged)
    if converged:
        m["convergence_iterations"] = float(i + 1)
        m["convergence_distance"] = samples[i].travelled
        after = samples[i:]
        m["max_error_after_convergence"] = max(s.position_error for s in after)
        m["mean_x_error_after_convergence"] = float(np.mean([abs(s.estimate[0] - s.true_pose[0]) for s in after]))
        m["mean_y_error_after_convergence"] = float(np.mean([abs(s.estimate[1] - s.true_pose[1]) for s in after]))
        m["mean_heading_error_after_convergence"] = math.degrees(float(np.mean([s.heading_error for s in after])))
        m["max_heading_error_after_convergence"] = math.degrees(max(s.heading_error for s in after))
    if last.best_probability is not None:
        m["final_best_probability"] = float(last.best_probability)
    m["success"] = float(converged and within(last, max_position, max_heading))
    later = [s for s in samples if s.travelled >= FIRST_METRE]
    if later:
        m["max_position_error_after_first_metre"] = max(s.position_error for s in later)
        m["max_heading_error_after_first_metre"] = math.degrees(max(s.heading_error for s in later))
    if door_spacing:
        doors = round(last.position_error / door_spacing)
        off = abs(last.position_error - doors * door_spacing)
        m["wrong_door"] = float(converged and doors >= 1 and off <= WRONG_DOOR_TOLERANCE * door_spacing)
    m["wrong_jumps"] = float(wrong_jumps(samples))
    kidnaps = [e for e in record.events if e.kind == "kidnap"]
    if kidnaps:
        m["recovered_after_kidnap_distance"] = _recovery_distance(samples, kidnaps[-1], max_position, max_heading)
    updates = np.array([s.update_seconds for s in samples])
    m["mean_update_seconds"] = float(updates.mean())
    m.update(update_time_ratios(samples))
    return m


TIMING_METRICS = frozenset({"mean_update_seconds", "mean_update_time_ratio", "median_update_time_ratio",
                            "p90_update_time_ratio", "update_time_ratio", "twin_real_time_factor",
                            "twin_step_time_ratio", "twin_real_time_factor_normalised"})
# wall-clock figures (run and sweep; the twin's from harness.timing.twin_speed, live runs only):
# the rest of a run's metrics are its seed's


def update_time_ratios(samples: list[Sample]) -> dict[str, float]:
    """Each update's wall time over the reference work timed next to it (harness/timing.py):
    mean, median and 90th percentile (the spread a timing gate must allow for). Empty when
    no reference was timed."""
    ratios = np.array([s.update_seconds / s.reference_seconds for s in samples
                       if math.isfinite(s.reference_seconds) and s.reference_seconds > 0])
    if not ratios.size:
        return {}
    return {"mean_update_time_ratio": float(ratios.mean()), "median_update_time_ratio": float(np.median(ratios)),
            "p90_update_time_ratio": float(np.percentile(ratios, 90))}


def wrong_jumps(samples: list[Sample]) -> int:
    """Iterations at which a tracking estimate jumped away from the truth (a kidnap moves the
    truth, not the estimate, and a recovery jumps towards it: neither counts). Iterations
    without a hypothesis (Text-MCL before its first plate) are skipped; a change of
    estimated floor counts as a jump, a wrong floor as away."""
    tracked = [s for s in samples if s.hypotheses >= 1]
    count = 0
    for before, now in itertools.pairwise(tracked):
        was_tracking = before.position_error <= TRACKING_ERROR and before.estimated_floor in (None, before.true_floor)
        moved = math.hypot(now.estimate[0] - before.estimate[0], now.estimate[1] - before.estimate[1]) > WRONG_JUMP \
            or now.estimated_floor != before.estimated_floor
        away = now.position_error > WRONG_JUMP or now.estimated_floor not in (None, now.true_floor)
        count += was_tracking and moved and away
    return count


def _recovery_distance(samples: list[Sample], kidnap: RunEvent, max_position: float, max_heading: float) -> float:
    """Distance driven after the kidnap until the estimate is within the criterion and
    stays there to the end; inf when it never does."""
    after = [s for s in samples if s.time >= kidnap.time]
    first_good = None
    for i in range(len(after) - 1, -1, -1):
        if not within(after[i], max_position, max_heading):
            break
        first_good = i
    if first_good is None:
        return math.inf
    return after[first_good].travelled - kidnap.travelled


def sweep_metrics(runs: list[dict]) -> dict[str, float]:
    """Aggregate per-run metrics (crashed runs carry 'crashed': 1) as paper 001's Table 3."""
    done = [r for r in runs if not r.get("crashed")]
    m: dict[str, float] = {"runs": float(len(runs)), "crashed_runs": float(len(runs) - len(done))}
    m["success_rate"] = (sum(r.get("success", 0.0) for r in done) / len(runs)) if runs else 0.0
    converged = [r for r in done if r.get("converged")]
    m["converged_runs"] = float(len(converged))
    if converged:
        its = [r["convergence_iterations"] for r in converged]
        m.update(min_iterations=min(its), max_iterations=max(its), mean_iterations=float(np.mean(its)),
                 mean_convergence_distance=float(np.mean([r["convergence_distance"] for r in converged])))
        doors = [r["wrong_door"] for r in converged if "wrong_door" in r]
        if doors:
            m["wrong_door_rate"] = float(np.mean(doors))
    jumps = [r["wrong_jumps"] for r in done if "wrong_jumps" in r]
    if jumps:
        m["total_wrong_jumps"] = float(sum(jumps))
        m["wrong_jump_rate"] = (sum(j > 0 for j in jumps) + len(runs) - len(done)) / len(runs)
    if any("recovered_after_kidnap_distance" in r for r in done):
        recovered = [r["recovered_after_kidnap_distance"] for r in done
                     if math.isfinite(r.get("recovered_after_kidnap_distance", math.inf))]
        m["recovery_rate"] = len(recovered) / len(runs)
        if recovered:
            m["mean_recovery_distance"] = float(np.mean(recovered))
    ratios = [r["median_update_time_ratio"] for r in done if math.isfinite(r.get("median_update_time_ratio", math.nan))]
    if ratios:
        m["update_time_ratio"] = float(np.median(ratios))
    return m
