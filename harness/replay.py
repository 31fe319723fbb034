"""Replay a recorded trace through the stack: `twin replay TRACE.mcap [--map map.yaml]`.

The trace may come from the twin or from a real robot's ROS 2 bag (MCAP) with the same
message types: /scan (sensor_msgs/msg/LaserScan), /odom (nav_msgs/msg/Odometry) and,
when present, /camera/image_raw[/compressed] with /camera/camera_info, /tf_static,
/initialpose to start tracking from, /map, /ground_truth and /events (kidnaps). The
trace is read as the run's stream (`harness.trace.source`) and goes through the same pump
and scorer as a live run. A twin trace stores its run (seed, method, parameters, success
criterion, map floor): replay uses them unless told otherwise, so it reproduces the live
estimates and metrics.
"""

from __future__ import annotations


from dataclasses import dataclass, field
from pathlib import Path

from harness.pump import pump
from harness.scenario.metrics import RunRecord, run_metrics
from harness.scenario.model import SuccessCriterion
from harness.scorer import Scorer, reference_seconds
from harness.stream import ESTIMATE, GROUND_TRUTH, Delivery
from harness.trace.source import TraceSource, run_metadata
from stack.localizer import StackConfigError
from stack.registry import create_localizer
from stack.maps import OccupancyGrid
from twin.random_streams import stream

DEFAULT_METHOD = "dead_reckoning"


@dataclass
class ReplayResult:
    trace: Path
    method: str
    seed: int = 0
    estimates: list[tuple[float, tuple[float, float, float], int]] = field(default_factory=list)  # (t, pose, hyp)
    metrics: dict[str, float] = field(default_factory=dict)
    record: RunRecord = field(default_factory=RunRecord, repr=False)
    scored: bool = False
    truncated: bool = False
    messages: int = 0
    from_metadata: tuple[str, ...] = ()  # what was taken from the trace's run metadata


class _Estimates:
    def __init__(self) -> None:
        self.rows: list = []

    def on_message(self, d: Delivery) -> None:
        if d.topic == ESTIMATE:
            e = d.msg.estimate
            self.rows.append((e.stamp.to_seconds(), e.pose.pose.xyyaw(), e.hypotheses))


def replay(trace: Path, grid: OccupancyGrid | None = None, method: str | None = None, params: dict | None = None,
           seed: int | None = None, topics: dict[str, str] | None = None) -> ReplayResult:
    """Replay `trace`. What is not given comes from the trace's run metadata (a twin trace),
    else the defaults: the trace's /map, `dead_reckoning`, no parameters, seed 0, the
    scenario format's default success criterion. `topics` renames a bag's topics to the
    harness's, e.g. {"/base_scan": "/scan"}."""
    meta = run_metadata(trace)
    taken = tuple(k for k, given in (("method", method), ("params", params), ("seed", seed)) if given is None and k in meta)
    if method is None:
        method = meta.get("method", DEFAULT_METHOD)
        if params is None:
            params = meta.get("params")
    seed = int(meta.get("seed", 0)) if seed is None else seed
    source = TraceSource(trace, topics)
    if grid is None:
        grid = source.grid
        if grid is None:
            raise StackConfigError(f"{trace}: the trace has no /map; give the map (--map map.yaml)")
    localizer = create_localizer(method, grid, params, stream(seed, "stack"))
    scorer = Scorer(map_floor=meta.get("floor"), baseline_seconds=reference_seconds(grid))
    estimates = _Estimates()
    pump(source, localizer, [scorer, estimates])
    result = ReplayResult(trace=Path(trace), method=method, seed=seed, estimates=estimates.rows, record=scorer.record,
                          truncated=source.truncated, messages=source.messages, from_metadata=taken)
    if scorer.record.samples and source.has(GROUND_TRUTH):
        success = SuccessCriterion(**meta["success"]) if "success" in meta else SuccessCriterion()
        result.metrics = run_metrics(scorer.record, success.max_position_error, success.max_heading_error,
                                     door_spacing=meta.get("door_spacing"))
        result.scored = True
    else:
        result.metrics = {"iterations": float(len(result.estimates))}
    return result


