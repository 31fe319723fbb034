"""Replay a recorded trace through the stack: `twin replay TRACE.mcap [--map map.yaml]`.

The trace may come from the twin or from a real robot's ROS 2 bag (MCAP) with the same
message types: /scan (sensor_msgs/msg/LaserScan), /odom (nav_msgs/msg/Odometry) and,
when present, /camera/image_raw[/compressed] with /camera/camera_info, /tf_static,
/initialpose to start tracking from, /map, /ground_truth and /events (kidnaps). The
trace is read as the run's stream (`harness.trace.source`) and goes through the same pump
and scorer as a live run. A twin trace stores its run (seed, method, parameters, success
criterion, map floor): replay uses them unless told otherwise, so it reproduces the live
estimates and metrics.

A trace that cannot be replayed (not MCAP, no messages, no /scan or no /odom after the
topic renames) raises `harness.trace.TraceError` with the reason. A replay whose estimates
are off the map (outside its extent, or in occupied or unknown cells) for most of the run
(more than OFF_MAP_LIMIT of them: a map that is not this trace's) is never a success:
`estimates_off_map` says how many were, `failures` why, and the `success` metric is 0.

Beside paper 001's metrics, a replay with ground truth gets the trajectory metrics of
`harness.trajectory_metrics` (APE, RPE, fraction within bounds, time to converge), and
`ReplayOptions` chooses the start (the bag's /initialpose, the first true pose, global),
the pace (as fast as possible or a real-time factor), a progress line and a trace of the
replay. A replay stopped by SIGINT / SIGTERM ends after the message in hand and keeps
what it had: `interrupted` names the signal and the result holds the estimates, metrics
and trace up to there.
"""

from __future__ import annotations


import dataclasses
import contextlib
import json
import sys
import tempfile
import time as wallclock
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from harness import gc_pause
from harness.pump import pump
from harness.signals import SIGNALS, StopOnSignal
from harness.scenario.metrics import RunRecord, run_metrics
from harness.scenario.model import DEFAULT_INITIAL_STD, SuccessCriterion
from harness.scorer import Scorer
from harness.stream import ESTIMATE, GROUND_TRUTH, IMAGE, IMAGE_RAW, INITIAL_POSE, MAP, ODOM, SCAN, Delivery
from harness.timing import InterleavedReference
from harness.trace import TraceError
from harness.trace.inputs import BagInputs
from harness.trace.source import TraceSource, run_metadata
from harness.trajectory_metrics import NoMatch, Trajectory, TrajectoryOptions, evaluate
from stack.localizer import StackConfigError
from stack.registry import create_localizer
from stack.maps import OccupancyGrid
from twin.random_streams import stream

DEFAULT_METHOD = "dead_reckoning"
OFF_MAP_LIMIT = 0.5  # fraction of estimates off the map beyond which a replay fails ("most of the run")
STARTS = ("initialpose", "truth", "global")
SENSORS = (ODOM, SCAN, IMAGE)
FIRST_CAMERA = IMAGE[:-len(IMAGE_RAW)]  # /camera: the namespace of the images a bag is read for by default
PROGRESS_EVERY = 0.5  # s of wall time between progress lines, as a live run's (harness.scenario.runner)


@dataclass(frozen=True)
class ReplayOptions:
    """How to replay (docs/replay.md, "Replay options"). `start`: None takes the bag's
    /initialpose when it has one, else a global start. `rate`: None replays as fast as
    possible, else sleeps to the bag's clock at that real-time factor. `record`: a trace
    of the replay (the stream's messages plus the estimates). `timing`: False times no
    reference work beside the updates (its cost, up to a quarter of the updates' time, is
    saved), so the update time ratios are not measured."""

    start: str | None = None
    rate: float | None = None
    progress: bool = False
    record: Path | None = None
    trajectory: TrajectoryOptions = TrajectoryOptions()
    timing: bool = True  # False: no reference work timed, no update time ratios (harness/timing.py)


@dataclass
class ReplayResult:
    trace: Path
    method: str
    seed: int = 0
    estimates: list[tuple[float, tuple[float, float, float], int]] = field(default_factory=list)  # (t, pose, hyp)
    metrics: dict[str, float] = field(default_factory=dict)  # paper 001's, as the live run scores them
    trajectory: dict[str, float] = field(default_factory=dict)  # harness.trajectory_metrics (APE, RPE, ...)
    record: RunRecord = field(default_factory=RunRecord, repr=False)
    scored: bool = False
    truncated: bool = False
    messages: int = 0
    from_metadata: tuple[str, ...] = ()  # what was taken from the trace's run metadata
    file_copies: tuple[str, ...] = ()  # the parameter files read from the trace's copies, and why
    estimates_off_map: float = 0.0  # fraction of the estimates outside the map or in occupied/unknown cells
    failures: list[str] = field(default_factory=list)  # why the replay is not a success, beyond the metrics
    unscored: str = ""  # why the estimates were not scored, when they were not
    start: str = "global"  # how the localizer was started (STARTS)
    skipped_scans: int = 0  # scans before the start pose (--start truth / initialpose), not replayed
    scans: int = 0  # scans delivered to the localizer
    scans_total: int = 0  # scans the replay would deliver
    bag_seconds: float = 0.0  # the bag's time from its first scan to its last
    wall_seconds: float = 0.0
    interrupted: str = ""  # the signal that cut the replay short ("SIGINT", "SIGTERM"), else ""
    estimate_trajectory: Trajectory = field(default_factory=lambda: Trajectory.planar([], []), repr=False)
    truth_trajectory: Trajectory = field(default_factory=lambda: Trajectory.planar([], []), repr=False)
    trajectory_unscored: str = ""  # why there are no trajectory metrics, when there are none
    grid: OccupancyGrid | None = field(default=None, repr=False)

    @property
    def scans_per_second(self) -> float:
        return self.scans / self.wall_seconds if self.wall_seconds > 0 else float("nan")

    @property
    def bag_scans_per_second(self) -> float:
        return (self.scans_total - 1) / self.bag_seconds if self.bag_seconds > 0 else float("nan")
    inputs: dict[str, str] = field(default_factory=dict)  # what fed the replay: topics, TF odometry, mounts


class _Estimates:
    """Estimates and true poses as they come: the replay's rows and its two trajectories."""

    def __init__(self) -> None:
        self.rows: list = []
        self.poses: list = []  # (stamp, Pose) of each estimate
        self.truth: list = []  # (stamp, Pose) of each true pose
        self.scans = 0

    def on_message(self, d: Delivery) -> None:
        if d.topic == ESTIMATE:
            e = d.msg.estimate
            self.rows.append((e.stamp.to_seconds(), e.pose.pose.xyyaw(), e.hypotheses))
            self.poses.append((e.stamp.to_seconds(), e.pose.pose))
        elif d.topic == GROUND_TRUTH:
            self.truth.append((d.msg.stamp, d.msg.pose))
        elif d.topic == SCAN:
            self.scans += 1


class ScanProgress:
    """Scans done / total and scans per second on `out`, every PROGRESS_EVERY s of wall time."""

    def __init__(self, name: str, total: int, out=None) -> None:
        self.name, self.total, self.out = name, total, out or sys.stderr
        self.done = 0
        self.wall0 = wallclock.perf_counter()
        self.next = self.wall0 + PROGRESS_EVERY
        self.shown = False

    def on_message(self, d: Delivery) -> None:
        if d.topic != SCAN:
            return
        self.done += 1
        now = wallclock.perf_counter()
        if now >= self.next or self.done == self.total:
            self.next = now + PROGRESS_EVERY
            self.show(now)

    def show(self, now: float) -> None:
        rate = self.done / (now - self.wall0) if now > self.wall0 else 0.0
        print(f"\r{self.name}: {self.done}/{self.total} scans, {rate:.1f} scans/s", end="", file=self.out, flush=True)
        self.shown = True

    def close(self) -> None:
        if self.shown:
            print(file=self.out, flush=True)


def paced(deliveries, rate: float, stopped=lambda: False):
    """The deliveries at `rate` x the bag's clock: each waits until its receive time, scaled,
    has passed on the wall clock since the first (in slices, so a stop is not kept waiting)."""
    wall0, t0 = wallclock.perf_counter(), None
    for d in deliveries:
        t0 = d.time if t0 is None else t0
        due = wall0 + (d.time - t0) / rate
        while not stopped() and (wait := due - wallclock.perf_counter()) > 0:
            wallclock.sleep(min(wait, 0.1))
        yield d


def with_start(deliveries: list[Delivery], start: str | None, trace: Path) -> tuple[list[Delivery], str, int]:
    """The stream started as `start` says (see ReplayOptions): (deliveries, the start used,
    scans dropped before it). A tracking start drops the sensor messages before the start
    pose, as nav2's AMCL ignores scans until it has an initial pose; `truth` starts from the
    first true pose with nav2's default initial covariance."""
    if start not in (None, *STARTS):
        raise StackConfigError(f"--start {start}: must be one of {', '.join(STARTS)}")
    has_initial = any(d.topic == INITIAL_POSE and d.msg is not None for d in deliveries)
    if start is None:
        start = "initialpose" if has_initial else "global"
    others = [d for d in deliveries if d.topic != INITIAL_POSE]
    if start == "global":
        return others, start, 0
    if start == "initialpose":
        if not has_initial:
            raise StackConfigError(f"{trace}: --start initialpose: the trace has no /initialpose "
                                   "(geometry_msgs/msg/PoseWithCovarianceStamped); use --start truth or global")
        first = next(i for i, d in enumerate(deliveries) if d.topic == INITIAL_POSE and d.msg is not None)
        head = [d for d in deliveries[:first] if d.topic not in SENSORS and d.topic != INITIAL_POSE]
        rest = [d for d in deliveries[first + 1:] if d.topic != INITIAL_POSE]
        skipped = sum(d.topic == SCAN for d in deliveries[:first])
        return head + [deliveries[first]] + rest, start, skipped
    first = next((i for i, d in enumerate(others) if d.topic == GROUND_TRUTH), None)
    if first is None:
        raise StackConfigError(f"{trace}: --start truth: the trace has no /ground_truth to start from")
    truth = others[first]
    from harness.live import initial_pose  # here: harness.live imports the scenario operator (0.1 s)

    pose = initial_pose(truth.msg.pose.xyyaw(), DEFAULT_INITIAL_STD)
    head = [d for d in others[:first] if d.topic not in SENSORS]
    skipped = sum(d.topic == SCAN for d in others[:first])
    return head + [truth, Delivery(truth.time, INITIAL_POSE, pose)] + others[first + 1:], start, skipped


def replay(trace: Path, grid: OccupancyGrid | None = None, method: str | None = None, params: dict | None = None,
           seed: int | None = None, inputs: BagInputs | None = None,
           options: ReplayOptions = ReplayOptions()) -> ReplayResult:
    """Replay `trace` (a twin trace or a robot's bag: harness.trace.bag). What is not given
    comes from the trace's run metadata (a twin trace), else the defaults: the bag's map,
    `dead_reckoning`, no parameters, seed 0, the scenario format's default success
    criterion. `inputs` chooses the bag's topics and frames (harness.trace.inputs); the scan
    topic defaults to the recorded run's `stack.scan_topic`, the lidar it localized on, and the
    camera (`inputs.camera_topic`, a namespace) to its `stack.camera_topic`; a camera asked
    for in `inputs` that gives no image is a TraceError."""
    # the folder: the trace's copies of the files its parameters name (harness.trace.param_files)
    with gc_pause.released(), tempfile.TemporaryDirectory(prefix="twin-replay-") as folder:
        return _replay(trace, grid, method, params, seed, inputs, options, Path(folder))


def _replay(trace: Path, grid: OccupancyGrid | None, method: str | None, params: dict | None, seed: int | None,
            inputs: BagInputs | None, options: ReplayOptions, folder: Path) -> ReplayResult:
    from harness.trace.param_files import absolute_files, local_params, stored_files

    meta = run_metadata(trace)
    inputs = inputs or BagInputs()
    taken = tuple(k for k, given in (("method", method), ("params", params if method is None else {}), ("seed", seed),
                                     ("scan_topic", inputs.scan_topic), ("camera_topic", inputs.camera_topic))
                  if given is None and k in meta)
    camera_asked = inputs.camera_topic
    if inputs.scan_topic is None and meta.get("scan_topic", SCAN) != SCAN:
        inputs = dataclasses.replace(inputs, scan_topic=meta["scan_topic"])  # the lidar the recorded run localized on
    if inputs.camera_topic is None and meta.get("camera_topic", FIRST_CAMERA) != FIRST_CAMERA:
        inputs = dataclasses.replace(inputs, camera_topic=meta["camera_topic"])  # the camera the run's stack read
    copied: list[str] = []
    if method is None and params is None and "params" in meta:  # the recorded run's, its files from the trace
        recorded = meta["params"]
        params, copied, texts = local_params(recorded, meta, trace, folder)
    else:
        recorded = absolute_files(params)
        texts = stored_files(recorded)
    if method is None:
        method = meta.get("method", DEFAULT_METHOD)
    seed = int(meta.get("seed", 0)) if seed is None else seed
    with gc_pause.paused():  # the bag's objects hold no cycles (harness.gc_pause)
        source = TraceSource(trace, inputs)
    if camera_asked is not None and not source.has(IMAGE):
        raise TraceError(f"{trace}: --camera-topic {camera_asked}: the bag has no images under it "
                         f"({camera_asked}{IMAGE_RAW}[/compressed] with {camera_asked}/camera_info). "
                         f"Its topics: {source.bag.listing()}")
    if grid is None:
        grid = source.grid
        if grid is None:
            raise StackConfigError(f"{trace}: the bag has no map (no nav_msgs/msg/OccupancyGrid topic); give the map "
                                   "(--map map.yaml) or its topic (--map-topic NAME)")
    deliveries, start, skipped = with_start(list(source), options.start, Path(trace))
    localizer = create_localizer(method, grid, params, stream(seed, "stack"))
    scorer = Scorer(map_floor=meta.get("floor"))
    estimates = _Estimates()
    scan_times = [d.time for d in deliveries if d.topic == SCAN]
    result = ReplayResult(trace=Path(trace), method=method, seed=seed, truncated=source.truncated,
                          messages=source.messages, from_metadata=taken, file_copies=tuple(copied), start=start,
                          skipped_scans=skipped,
                          scans_total=len(scan_times), grid=grid,
                          bag_seconds=scan_times[-1] - scan_times[0] if scan_times else 0.0)
    wall0 = wallclock.perf_counter()
    result.interrupted = _pump_replay(deliveries, localizer, [scorer, estimates], options, result, meta,
                                      (recorded, texts), scorer, any(d.topic == MAP for d in deliveries))
    result.wall_seconds = wallclock.perf_counter() - wall0
    result.scans = estimates.scans
    result.estimates, result.record = estimates.rows, scorer.record
    result.inputs = source.describe()
    if scorer.record.samples and source.has(GROUND_TRUTH):
        success = SuccessCriterion(**meta["success"]) if "success" in meta else SuccessCriterion()
        result.metrics = run_metrics(scorer.record, success.max_position_error, success.max_heading_error,
                                     door_spacing=meta.get("door_spacing"))
        result.scored = True
    else:
        result.metrics = {"iterations": float(len(result.estimates))}
        result.unscored = (_no_truth(source) if not source.has(GROUND_TRUTH)
                           else "no estimate to score against the ground truth")
    _trajectory_metrics(result, estimates, options.trajectory)
    result.estimates_off_map = off_map_fraction(grid, result.estimates)
    if result.estimates_off_map > OFF_MAP_LIMIT:
        result.failures.append(
            f"estimates off the map: {result.estimates_off_map:.0%} of {len(result.estimates)} estimates are outside "
            f"the map ({grid.width} x {grid.height} cells of {grid.resolution} m from ({grid.origin[0]:g}, "
            f"{grid.origin[1]:g})) or in occupied or unknown cells; is it this trace's map?")
        if result.scored:
            result.metrics["success"] = 0.0
    return result


def _pump_replay(deliveries, localizer, subscribers, options: ReplayOptions, result: ReplayResult, meta: dict,
                 params: tuple[object, dict[str, str]], scorer: Scorer, has_map: bool) -> str:
    """Pump the stream with the options' pace, progress line and trace; SIGINT and SIGTERM
    end it after the message in hand (the trace finished up to there). Returns the
    signal's name, or "". `params`: the parameters as the replay's trace stores them and the
    texts of the files they name (replay_metadata)."""
    from harness.trace import TraceWriter, install_signal_handlers
    from harness.trace.recorder import RUN_METADATA, TraceRecorder

    subscribers = list(subscribers)
    line = ScanProgress(result.trace.name, result.scans_total) if options.progress else None
    if line:
        subscribers.append(line)
    with install_signal_handlers(), StopOnSignal() as stop:
        stream_in = paced(deliveries, options.rate, stop.stopped) if options.rate else iter(deliveries)
        try:
            with TraceWriter(options.record) if options.record else contextlib.nullcontext() as trace:
                if trace is not None:
                    trace.metadata(RUN_METADATA, replay_metadata(result, meta, *params))
                    recorder = TraceRecorder(trace, lambda: scorer.path.metres)
                    subscribers.append(recorder)
                    if not has_map:  # the map given with --map: the trace carries it like a run's
                        recorder.on_message(Delivery(deliveries[0].time if deliveries else 0.0, MAP, result.grid))
                pump(stop.stream(stream_in), localizer, subscribers,
                     InterleavedReference(result.grid) if options.timing else None)
        finally:
            if line:
                line.close()
    return SIGNALS.get(stop.signal, "")


def replay_metadata(result: ReplayResult, meta: dict, params, files: dict[str, str]) -> dict[str, str]:
    """The run metadata of a replay's trace, so that replaying it reproduces this replay:
    `params` with the files they name as absolute paths, and `files` the texts the replay
    read them as (self-contained as a run's trace: harness.trace.param_files)."""
    from harness.trace.param_files import PARAM_FILES

    doc = {k: v for k, v in meta.items() if k in ("floor", "success", "door_spacing", "scenario_name", "label")}
    doc.update(method=result.method, params=params, seed=result.seed, replay_of=str(result.trace), start=result.start)
    doc[PARAM_FILES] = files
    return {k: json.dumps(v, default=str) for k, v in doc.items()}


def _trajectory_metrics(result: ReplayResult, estimates: _Estimates, options: TrajectoryOptions) -> None:
    result.estimate_trajectory = Trajectory.from_poses(estimates.poses)
    result.truth_trajectory = Trajectory.from_poses(estimates.truth)
    if not estimates.truth or not estimates.poses:
        result.trajectory_unscored = "no /ground_truth in the trace" if not estimates.truth else "no estimate"
        return
    try:
        result.trajectory = evaluate(result.estimate_trajectory, result.truth_trajectory, options).metrics
    except NoMatch as err:
        result.trajectory_unscored = str(err)
    except ValueError as err:  # --align on degenerate positions
        result.trajectory_unscored = f"--align: {err}"


def write_replay_report(result: ReplayResult, path: Path) -> Path:
    """The report picture of a replay (harness.scenario.report.write_report_png): the true and
    estimated paths on the map, the position error against time, the events."""
    from harness.scenario.report import report_path, write_report_png
    from harness.scenario.runner import RunResult

    run = RunResult(scenario=result.trace.stem, seed=result.seed, start=result.start, metrics=result.metrics,
                    checks=[], record=result.record, grid=result.grid, failures=list(result.failures))
    m = result.trajectory
    scores = (f"  APE {m['ape_translation_rmse']:.3f} m / {m['ape_rotation_rmse']:.2f} deg RMSE, "
              f"{m['within_bounds_fraction']:.0%} within bounds" if "ape_translation_rmse" in m else "")
    title = (f"replay {result.trace.name}  {result.method}  seed {result.seed}  start {result.start}{scores}"
             + (f"  CUT SHORT by {result.interrupted}" if result.interrupted else ""))
    return write_report_png(run, report_path(path, result.trace.stem), against="time", title=title)
def _no_truth(source: TraceSource) -> str:
    candidates = source.truth_candidates()
    hint = f"; topics that could be: {', '.join(candidates)}" if candidates else ""
    return (f"no ground truth in the bag (no /ground_truth{hint}; give --truth-topic NAME or "
            "--truth-tf PARENT:CHILD)")


def off_map_fraction(grid: OccupancyGrid, estimates) -> float:
    """The fraction of `estimates` ((t, (x, y, yaw), hypotheses) rows) whose position is
    not in a free cell of `grid`: outside its extent, occupied, unknown, or not finite."""
    if not estimates:
        return 0.0
    xy = np.array([pose[:2] for _, pose, _ in estimates], dtype=np.float64)
    finite = np.isfinite(xy).all(axis=1)
    free = np.zeros(len(xy), dtype=bool)
    free[finite] = grid.is_free(grid.world_to_cell(xy[finite]))
    return float(np.count_nonzero(~free)) / len(xy)


