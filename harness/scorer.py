"""The scorer: one subscriber of the stream that turns truth, estimates and events into a
`RunRecord`, from which `harness.scenario.metrics.run_metrics` computes every metric.

Live runs and replays score through this one class, so a trace scores as its run did,
distance travelled included.
"""

from __future__ import annotations

import bisect
import collections
import math

import numpy as np

from harness.scenario.metrics import RunEvent, RunRecord, Sample
from harness.stream import ESTIMATE, EVENT, GROUND_TRUTH, Delivery, Estimate, Event, TruePose

TRUTH_HISTORY = 200  # true poses kept to score an estimate at its own stamp (2 s of 100 Hz steps)


class PathLength:
    """The true path length: the sum of the moves between consecutive true poses on one
    floor. A kidnap's jump (`jump()` before the next pose) and a change of floor are not
    driven and do not count."""

    def __init__(self) -> None:
        self.metres = 0.0
        self._last: TruePose | None = None
        self._jumped = False

    def add(self, pose: TruePose) -> None:
        last = self._last
        if last is not None and last.floor == pose.floor and not self._jumped:
            self.metres += math.hypot(pose.x - last.x, pose.y - last.y)
        self._jumped = False
        self._last = pose

    def jump(self) -> None:
        self._jumped = True


class Scorer:
    """Builds the run's record from the stream. `map_floor` is the floor of the map the
    stack was given: a method without a floor estimate localizes on it."""

    def __init__(self, map_floor: int | None = None) -> None:
        self.map_floor = map_floor
        self.path = PathLength()
        self.record = RunRecord()
        self._recent: collections.deque = collections.deque(maxlen=TRUTH_HISTORY)
        self._stamps: collections.deque = collections.deque(maxlen=TRUTH_HISTORY)  # of _recent
        self._disorder = 0  # appends until the last stamp out of order (or not finite) has left _recent

    def on_message(self, d: Delivery) -> None:
        if d.topic == GROUND_TRUTH:
            self._truth(d.msg)
        elif d.topic == EVENT:
            self._event(d.time, d.msg)
        elif d.topic == ESTIMATE:
            self._sample(d.msg)

    def _truth(self, pose: TruePose) -> None:
        self.path.add(pose)
        self.record.distance_travelled = self.path.metres
        stamp = pose.stamp
        if not math.isfinite(stamp) or (self._stamps and not stamp >= self._stamps[-1]):
            self._disorder = TRUTH_HISTORY
        elif self._disorder:
            self._disorder -= 1
        self._recent.append(pose)
        self._stamps.append(stamp)
        self.record.truth_path.append((pose.stamp, pose.x, pose.y))

    def _event(self, time: float, event: Event) -> None:
        if event.kind == "kidnap":
            self.path.jump()
        self.record.events.append(RunEvent(time, self.path.metres, event.kind, event.detail))

    def truth_at(self, t: float) -> TruePose | None:
        """The first true pose at or after t (never interpolated across a kidnap); the
        latest one when none is that late."""
        if not self._disorder:  # stamps in order (as a run publishes them): the same pose, by bisection
            i = bisect.bisect_left(self._stamps, t - 1e-9)
            return self._recent[i] if i < len(self._recent) else (self._recent[-1] if self._recent else None)
        for pose in self._recent:
            if pose.stamp >= t - 1e-9:
                return pose
        return self._recent[-1] if self._recent else None

    def _sample(self, out: Estimate) -> None:
        est = out.estimate
        t = est.stamp.to_seconds()
        truth = self.truth_at(t)
        if truth is None:  # a trace without ground truth: estimates, no score
            return
        cov = np.asarray(est.pose.covariance).reshape(6, 6)
        std = float(math.sqrt(max(np.linalg.eigvalsh(cov[:2, :2]).max(), 0.0)))
        known_floor = truth.floor is not None
        estimated_floor = est.floor if est.floor is not None else (self.map_floor if known_floor else None)
        self.record.samples.append(Sample(
            time=t, travelled=self.path.metres, true_pose=(truth.x, truth.y, truth.yaw),
            true_floor=truth.floor if known_floor else 0, estimate=est.pose.pose.xyyaw(),
            position_std=std, hypotheses=est.hypotheses, update_seconds=out.update_seconds,
            reference_seconds=out.reference_seconds,
            estimated_floor=estimated_floor, best_probability=est.best_probability))
