"""Run one scenario for one seed and one start location: the twin feeds the stack.

The flow is the architecture's picture: the twin (`harness.live.TwinSource`) yields the
run's stream, `harness.pump.pump` feeds the localizer from it, and the subscribers (the
scorer, and when asked the trace recorder and a progress line) see every message and
estimate. Replay (`harness.replay`) runs a trace through the same pump and scorer.
"""

from __future__ import annotations

import contextlib
import json
import math
import sys
import time as wallclock
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path

import numpy as np

from harness.live import TwinSource, initial_pose
from harness.pump import Feed, pump
from harness.signals import SIGNALS, StopOnSignal
from harness.scenario.changes import apply_changes
from harness.scenario.metrics import TIMING_METRICS, RunRecord, run_metrics
from harness.scenario.stack_map import stack_grid
from harness.scenario.model import Scenario
from harness.scorer import Scorer
from harness.timing import InterleavedReference
from harness.stream import ESTIMATE, Delivery, SensorMount, image_topic
from stack.registry import create_localizer
from stack.maps import OccupancyGrid
from twin.random_streams import stream
from twin.urdf_frames import Transform, UrdfModel

PROGRESS_EVERY = 0.5  # s of wall time between progress lines on a terminal


@dataclass(frozen=True)
class Check:
    metric: str
    op: str
    expected: float
    measured: float | None
    unit: str
    source: str
    ok: bool


@dataclass
class RunResult:
    scenario: str
    seed: int
    start: str
    metrics: dict[str, float]
    checks: list[Check]
    record: RunRecord = field(repr=False)
    grid: OccupancyGrid | None = field(default=None, repr=False)
    start_pose: tuple[float, float, float] = (0.0, 0.0, 0.0)
    error: str | None = None
    captures: list = field(default_factory=list, repr=False)  # ((Image, CameraInfo), true pose)
    label: str = ""  # the compared stack's label, in a comparison
    failures: list[str] = field(default_factory=list)  # why the run failed besides its checks
    interrupted: str = ""  # the signal that cut the run short ("SIGINT", "SIGTERM"), else ""

    @property
    def verdict(self) -> bool:
        return self.error is None and not self.failures and all(c.ok for c in self.checks)


_OPS = {"<=": lambda a, b: a <= b, ">=": lambda a, b: a >= b, "<": lambda a, b: a < b,
        ">": lambda a, b: a > b, "==": lambda a, b: a == b}


def evaluate(expectations, metrics: dict[str, float]) -> list[Check]:
    checks = []
    for e in expectations:
        measured = metrics.get(e.metric)
        ok = measured is not None and not (isinstance(measured, float) and math.isnan(measured)) \
            and _OPS[e.op](measured, e.value)
        checks.append(Check(e.metric, e.op, e.value, measured, e.unit, e.source, bool(ok)))
    return checks


def unmeasured(checks: list[Check], timing_off: bool = False) -> list[str]:
    """Why a check failed when its metric was not measured at all (not a value that missed)."""
    def why(metric: str) -> str:
        if timing_off and metric in TIMING_METRICS:
            return "timing is off (--no-timing): no reference work was timed beside the updates"
        if metric.startswith("twin_"):
            from harness.timing import TWIN_REFERENCE_RUNS_MIN
            return (f"the twin's speed needs {TWIN_REFERENCE_RUNS_MIN} reference runs between its steps, spread over "
                    "about 0.25 s of its CPU time: a replay steps no twin, and a shorter run is too short; "
                    "docs/timing.md")
        return "a metric only some runs have: docs/scenarios.md, Metrics"
    return [f"expect.run: {c.metric} was not measured in this run ({why(c.metric)}), so the expectation "
            f"{c.op} {c.expected:g} cannot hold" for c in checks if c.measured is None]


def start_locations(scenario: Scenario, seed: int) -> list[tuple[str, tuple[float, float, float], int | None]]:
    """(name, (x, y, yaw), floor) of every start the scenario names; a random start is drawn
    from the seed, so each seed gets its own."""
    s = scenario.start
    if s.kind == "random":
        r = s.region
        rng = stream(seed, "start")
        yaw = rng.uniform(-math.pi, math.pi) if r.yaw is None else rng.uniform(*r.yaw)
        return [("random", (rng.uniform(r.x_min, r.x_max), rng.uniform(r.y_min, r.y_max), yaw), r.floor)]
    return [(p.name, (p.x, p.y, p.yaw), p.floor) for p in s.poses]


def run_scenario(scenario: Scenario, *, seed: int = 0, start: str | None = None, record: Path | None = None,
                 progress: bool = False, stop_on_signal: bool = False, worlds=None, timing: bool = True,
                 twin_timing: bool | None = None, tapes=None) -> RunResult:
    """One run of a scenario (one of `scenario.expand()` when it compares stacks).
    `worlds`: a twin.sim.WorldCache to take the built world from and leave it in (a sweep
    worker's, so its runs of one scenario build it once); None: the run builds its own.
    `stop_on_signal`: SIGINT / SIGTERM end the run after the message in hand and the result
    is of the run so far (`interrupted` names the signal; a failure says it was cut short).
    `timing`: False times no reference work beside the updates (harness/timing.py), so the
    update time ratios are not measured; an expectation on one fails, saying why.
    `twin_timing`: whether the twin's steps are timed against reference work (the twin_*
    metrics); None: as `timing` (a sweep times them only where an expectation reads one:
    `Scenario.asserts_twin_timing`). `tapes`: a twin.tape.DriveTapes to replay the drive
    from, or record it in (a sweep worker's; see harness.live.TwinSource.tape_key)."""
    run = _Run(scenario, seed, start)
    lane = _Lane(run, scenario, seed, timing)
    source = run.source(lane.grid, worlds, timing if twin_timing is None else twin_timing, tapes)
    scorer = lane.scorer
    line = ProgressLine(scenario.name, scorer) if progress and sys.stderr.isatty() else None
    subscribers = lane.subscribers + ([line] if line else [])
    from harness.trace import TraceWriter, install_signal_handlers
    handlers = install_signal_handlers() if record is not None or stop_on_signal else contextlib.nullcontext()
    try:
        with handlers, StopOnSignal() if stop_on_signal else contextlib.nullcontext() as stop:
            stream_in = stop.stream(source) if stop is not None else source
            if record is None:
                pump(stream_in, lane.localizer, subscribers, lane.reference, scenario.stack.scan_topic, lane.images)
            else:
                from harness.trace.recorder import RUN_METADATA, TraceRecorder
                with TraceWriter(record) as trace:
                    trace.metadata(RUN_METADATA, run_metadata(scenario, seed, run.name, run.floor, run.world))
                    recorder = TraceRecorder(trace, lambda: scorer.path.metres, robot=run.profile.urdf, world=run.world,
                                             floor=run.floor, localizer_name=scenario.stack.method)
                    pump(stream_in, lane.localizer, subscribers + [recorder], lane.reference,
                         scenario.stack.scan_topic, lane.images)
    finally:
        if line:
            print(file=sys.stderr)
    stopped = stop is not None and bool(stop.signal)
    result = lane.result(source, stopped)
    if stopped:
        result.interrupted = SIGNALS[stop.signal]
        t = scorer.record.truth_path[-1][0] if scorer.record.truth_path else 0.0
        result.failures.insert(0, f"cut short by {result.interrupted} at t={t:.1f} s (simulated) after "
                                  f"{scorer.path.metres:.2f} m: the metrics are of the run so far")
    return result


def run_shared(scenarios: list[Scenario], *, seed: int = 0, start: str | None = None, worlds=None,
               timing: bool = True, twin_timing: bool | None = None, tapes=None) -> list[RunResult | Exception]:
    """The runs of `scenarios` (expanded, each `may_share` with the first) at one seed and start,
    on ONE simulation: the twin's stream, a function of the world, robot, script, start and
    seed only (no behaviour, event or stack can steer it: `may_share`), goes message by
    message to every stack in lockstep, each with its own localizer, scorer and reference
    work. Each result is the one run_scenario gives for its scenario (timing metrics aside;
    the twin's are the one simulation's, each stack's update times its own). A stack that
    raises gets its exception in its place and the others run on; an error of the twin is the
    exception of every stack still running. `timing`, `twin_timing`, `tapes`: as run_scenario's."""
    first = scenarios[0]
    refused = [s.label for s in scenarios[1:] if not may_share(first, s)]
    if refused:
        raise ValueError(f"{first.path}: stacks {', '.join(map(repr, refused))} cannot share the simulation of "
                         f"{first.label!r} (harness.scenario.runner.may_share)")
    run = _Run(first, seed, start)
    lanes: list[_Lane | Exception] = []
    for scenario in scenarios:
        try:
            lanes.append(_Lane(run, scenario, seed, timing))
        except Exception as err:  # the stack refused to start: its run crashed, the others go on
            lanes.append(err)
    live = [lane for lane in lanes if isinstance(lane, _Lane)]
    if not live:  # no stack started: nothing to simulate for
        return lanes
    if any(s.asserts_twin_timing() for s in scenarios):  # each stack's runs must time the twin then
        tapes = None
    source = run.source(live[0].grid, worlds, timing if twin_timing is None else twin_timing, tapes)
    feeds = [lane.feed for lane in live]
    failed: Exception | None = None
    with contextlib.closing(iter(source)) as messages:
        try:
            for d in messages:
                for i, feed in enumerate(feeds):
                    if feed is None:
                        continue
                    try:
                        feed(d)
                    except Exception as err:  # this stack's run crashed here; the others run on
                        live[i].error, feeds[i] = err, None
                if not any(feeds):
                    break
        except Exception as err:  # the twin's: every stack still running crashed on it
            failed = err
    return [lane if isinstance(lane, Exception) else lane.error or failed or lane.result(source) for lane in lanes]


# Event kinds whose trigger and action read nothing of the stack: a time or a true distance
# triggers them, and they act on harness.live.RunControl (simulator, operator, true path),
# which holds no estimate. A kind not listed here keeps its runs from sharing a simulation.
TWIN_ONLY_EVENTS = ("kidnap", "lidar_dropout", "lidar_noise_burst", "camera_off", "odometry_slip", "door_open")


def may_share(a: Scenario, b: Scenario) -> bool:
    """Whether runs of `a` and `b` at the same seed and start see the same stream from the twin,
    so one simulation may feed both stacks (run_shared): nothing differs but the stack, its
    expectations and label; both stacks localize on the same lidar and read the same camera
    with the same map; the script has no behaviour (robot software answering the sensors,
    a plugin: it could, by any side channel, depend on the stack); every event is of
    TWIN_ONLY_EVENTS; and both methods are this project's own (stack/, which never imports
    the twin; a plugin could reach it). When in doubt: False."""
    from harness.scenario.model import Expectations, StackRef, StrategyStep
    from stack.plugins import PluginError
    from stack.registry import LOCALIZERS

    def own(method: str) -> bool:
        try:
            return getattr(LOCALIZERS.factory(method), "__module__", "").startswith("stack.")
        except PluginError:
            return False

    def twin_part(s: Scenario) -> Scenario:
        return replace(s, stack=StackRef(), expect=Expectations(), label="")

    sa, sb = a.stack, b.stack
    return (twin_part(a) == twin_part(b)
            and (sa.scan_topic, sa.camera_topic, sa.map) == (sb.scan_topic, sb.camera_topic, sb.map)
            and not a.variants and not any(isinstance(step, StrategyStep) for step in a.script)
            and all(e.kind in TWIN_ONLY_EVENTS for e in a.events)
            and own(sa.method) and own(sb.method))


class _Run:
    """What a run's twin is made of, from the scenario, seed and start: shared by run_shared's stacks."""

    def __init__(self, scenario: Scenario, seed: int, start: str | None) -> None:
        if scenario.variants:
            raise ValueError(f"{scenario.path}: compares {len(scenario.variants)} stacks "
                             f"({', '.join(v.label for v in scenario.variants)}); run each of scenario.expand()")
        starts = start_locations(scenario, seed)
        if start is not None:
            starts = [s for s in starts if s[0] == start]
            if not starts:
                names = ", ".join(n for n, _, _ in start_locations(scenario, seed))
                raise ValueError(f"{scenario.path}: no start location named {start!r}; named: {names}")
        self.scenario, self.seed = scenario, seed
        self.name, self.pose, start_floor = starts[0]
        self.world = scenario.world.build()
        self.floor = start_floor or scenario.world.floor or self.world.floors[0]
        self.profile, self.calibration = scenario.robot.build()
        self.laser_height = scan_height(self.profile, scenario.stack.scan_topic)

    def source(self, grid, worlds, timing: bool, tapes=None) -> TwinSource:
        sc = self.scenario
        initial = initial_pose(self.pose, sc.start.initial_covariance) if sc.start.initial_pose_known else None
        simulated = apply_changes(self.world, sc.changes)  # the twin runs the world as it is now
        return TwinSource(sc, self.seed, self.pose, self.floor, simulated, self.profile, self.calibration, grid,
                          sensor_mounts(self.profile), initial, stream(self.seed, "strategy"), worlds, timing, tapes)


class _Lane:
    """One stack's side of a run: its map, localizer, scorer and reference work."""

    def __init__(self, run: _Run, scenario: Scenario, seed: int, timing: bool) -> None:
        self.run, self.scenario, self.timing = run, scenario, timing
        self.grid = stack_grid(scenario, run.world, run.floor, run.laser_height)  # the world as mapped
        self.localizer = create_localizer(scenario.stack.method, self.grid, scenario.stack.params, stream(seed, "stack"))
        self.scorer = Scorer(map_floor=run.floor)
        self.images = image_topic(scenario.stack.camera_topic)  # the camera the stack reads; the others' go to the trace
        self.reference = InterleavedReference(self.grid) if timing else None
        self.subscribers = [self.scorer]
        self.error: Exception | None = None
        self.feed = Feed(self.localizer, self.subscribers, self.reference, scenario.stack.scan_topic, self.images)

    def result(self, source: TwinSource, stopped: bool = False) -> RunResult:
        sc, run = self.scenario, self.run
        metrics = score(self.scorer.record, sc.success, door_spacing(run.world)) | source.speed()
        result = RunResult(sc.name, run.seed, run.name, metrics, evaluate(sc.expect.run, metrics),
                           self.scorer.record, self.grid, run.pose)
        result.captures = list(source.captures)
        result.label = sc.label
        result.failures = source.failures(stopped=stopped) + unmeasured(result.checks, timing_off=not self.timing)
        return result


def score(record: RunRecord, success, spacing: float | None) -> dict[str, float]:
    """Every metric of a run from its record, against the scenario's success criterion."""
    return run_metrics(record, success.max_position_error, success.max_heading_error, door_spacing=spacing)


def run_metadata(scenario: Scenario, seed: int, start: str, floor: int, world) -> dict[str, str]:
    """What a trace stores about its run, so replay reproduces it: JSON values by key."""
    from harness.trace.param_files import PARAM_FILES, absolute_files, stored_files

    text = Path(scenario.path).read_text() if scenario.path and Path(scenario.path).is_file() else ""
    params = absolute_files(scenario.stack.params)
    meta = {"scenario": str(scenario.path), "scenario_name": scenario.name, "label": scenario.label,
            "seed": seed, "start": start, "floor": floor, "method": scenario.stack.method,
            "params": params, "scan_topic": scenario.stack.scan_topic,
            "camera_topic": scenario.stack.camera_topic, "success": asdict(scenario.success),
            "door_spacing": door_spacing(world), "scenario_text": text,
            PARAM_FILES: stored_files(params)}  # the trace replays where the files are not (param_files.py)
    return {k: json.dumps(v, default=str) for k, v in meta.items()}


class ProgressLine:
    """A subscriber printing the run's progress on a terminal every PROGRESS_EVERY s."""

    def __init__(self, name: str, scorer: Scorer) -> None:
        self.name, self.scorer = name, scorer
        self.updates = 0
        self.wall0 = self.next = wallclock.perf_counter()

    def on_message(self, d: Delivery) -> None:
        self.updates += d.topic == ESTIMATE
        now = wallclock.perf_counter()
        if now >= self.next:
            self.next += PROGRESS_EVERY
            print(f"\r{self.name}: t = {d.time:6.1f} s, {self.scorer.path.metres:6.1f} m, "
                  f"{self.updates} updates, {now - self.wall0:5.1f} s wall", end="", file=sys.stderr, flush=True)


def door_spacing(world) -> float | None:
    """The spacing of the corridor's doors when they are evenly spaced (within 1 cm), else None."""
    corridor = getattr(world, "corridor", None)
    positions = sorted(d.position for d in corridor.doors) if corridor is not None else []
    gaps = np.diff(positions)
    if len(gaps) == 0 or gaps.max() - gaps.min() > 0.01:
        return None
    return float(gaps.mean())


def scan_height(profile, scan_topic: str) -> float:
    """Height of the scan plane of the lidar on `scan_topic` above the root link: where the
    stack's map is sliced."""
    return float(UrdfModel(profile.urdf).fixed_transform(profile.lidar_on(scan_topic).frame_id).t[2])


def sensor_mounts(profile) -> list[SensorMount]:
    """Every lidar's and camera's mount on the base frame, from the URDF: what the robot's
    /tf_static carries."""
    model = UrdfModel(profile.urdf)
    base = model.fixed_transform(profile.base_frame)
    mounts = []
    for frame in (sensor.frame_id for sensor in profile.lidars + profile.cameras):
        t = model.fixed_transform(frame)
        rel = Transform(base.r.T @ (t.t - base.t), base.r.T @ t.r)
        mounts.append(SensorMount(profile.base_frame, frame, tuple(float(v) for v in rel.t), rel.quaternion()))
    return mounts


