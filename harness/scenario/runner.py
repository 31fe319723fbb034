"""Run one scenario for one seed and one start location: the twin feeds the stack.

The loop is the architecture's picture: the twin steps its physics and sensors, the
messages go to the localizer through its public interface, the estimates and the truth
(kept aside) go to the metrics and, when asked, to an MCAP trace.
"""

from __future__ import annotations

import collections
import json
import math
import sys
import time as wallclock
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from stack.localizer import PoseEstimate, create_localizer
from stack.maps import OccupancyGrid, cast_rays
from stack.msgs import Pose, PoseWithCovariance, Quaternion
from twin.geometry import floor_geometry
from twin.map_export import rasterise
from twin.random_streams import stream
from harness.scenario.metrics import RunEvent, RunRecord, Sample, run_metrics
from harness.scenario.model import (CameraOff, Kidnap, LidarDropout, LidarNoiseBurst, OdometrySlip, Scenario)
from harness.scenario.operator import Operator, ScriptError
from twin.sim import Simulation
from twin.urdf_frames import Transform, UrdfModel

MAP_RESOLUTION = 0.05  # m per cell of the map handed to the stack
CAMERA_STREAM_HZ = 1.0  # robot.camera: true streams images at this rate (TinyRenderer is slow)
PROGRESS_EVERY = 0.5  # s of wall time between progress lines on a terminal
BASELINE_POSES, BASELINE_BEAMS, BASELINE_RANGE = 100, 60, 8.0
CAPTURE_LOG_DELAY = 1e-6  # s: a capture answers a scan, so replay must deliver it after that step's scans
TRUTH_HISTORY = 200  # steps of true poses kept to score an estimate at its own stamp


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

    @property
    def verdict(self) -> bool:
        return self.error is None and all(c.ok for c in self.checks)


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
                 progress: bool = False) -> RunResult:
    """One run of a scenario (one of `scenario.expand()` when it compares stacks)."""
    if scenario.variants:
        raise ValueError(f"{scenario.path}: compares {len(scenario.variants)} stacks "
                         f"({', '.join(v.label for v in scenario.variants)}); run each of scenario.expand()")
    starts = start_locations(scenario, seed)
    if start is not None:
        starts = [s for s in starts if s[0] == start]
        if not starts:
            names = ", ".join(n for n, _, _ in start_locations(scenario, seed))
            raise ValueError(f"{scenario.path}: no start location named {start!r}; named: {names}")
    name, pose, start_floor = starts[0]
    world = scenario.world.build()
    floor = start_floor or scenario.world.floor or world.floors[0]
    profile, calibration = scenario.robot.build()
    laser_height = float(UrdfModel(profile.urdf).fixed_transform(profile.lidar.frame_id).t[2])
    grid = rasterise(floor_geometry(world, floor), MAP_RESOLUTION, laser_height)
    localizer = create_localizer(scenario.stack.method, grid, scenario.stack.params, stream(seed, "stack"))
    run = _Run(scenario, seed, name, pose, floor, world, profile, calibration, grid, localizer, progress)
    if record is None:
        run.execute(None)
    else:
        from harness.trace import TraceWriter, install_signal_handlers
        with install_signal_handlers(), TraceWriter(record) as trace:
            run.execute(trace)
    metrics = run_metrics(run.record, scenario.success.max_position_error, scenario.success.max_heading_error,
                          door_spacing=_door_spacing(world))
    result = RunResult(scenario.name, seed, name, metrics, evaluate(scenario.expect.run, metrics),
                       run.record, grid, pose)
    result.captures = run.captures
    result.label = scenario.label
    return result


class _Run:
    def __init__(self, scenario, seed, start_name, pose, floor, world, profile, calibration, grid, localizer, progress):
        self.scenario, self.seed, self.start_name, self.pose = scenario, seed, start_name, pose
        self.floor, self.world, self.profile, self.calibration = floor, world, profile, calibration
        self.grid, self.localizer, self.progress = grid, localizer, progress and sys.stderr.isatty()
        self.record = RunRecord()
        self.recent_truth: collections.deque = collections.deque(maxlen=TRUTH_HISTORY)  # (t, pose) per step
        self.active: list[tuple[float, object]] = []  # (end time, event) of interval events
        self.captures: list = []  # ((Image, CameraInfo), true pose) taken on a strategy's request

    def execute(self, trace) -> None:
        sc = self.scenario
        camera_hz = CAMERA_STREAM_HZ if sc.robot.camera else None
        with Simulation(self.world, self.profile, self.pose, floor=self.floor, seed=self.seed,
                        calibration=self.calibration, camera_rate_hz=camera_hz) as sim:
            self.sim = sim
            self.record.baseline_seconds = _baseline_seconds(self.grid)
            tell_mounts(self.localizer, sensor_mounts(self.profile))
            if trace is not None:
                trace.receive_time = 0.0
                self._trace_static(trace)
            if sc.start.initial_pose_known:
                initial = _initial_pose(self.pose, sc.start.initial_covariance)
                self.localizer.initialize(initial)
                if trace is not None:
                    trace.initial_pose(0.0, initial)
            else:
                self.localizer.initialize(None)
            try:
                operator = Operator(sc.script, self.profile.drive.max_angular, rng=stream(self.seed, "strategy"))
            except ScriptError as err:
                raise ScriptError(f"{sc.path}: {err}") from None
            pending = list(sc.events)
            last = sim.true_pose()
            wall0 = next_progress = wallclock.perf_counter()
            while sim.time < sc.duration_limit:
                pending = self._fire_events(pending, trace, operator)
                cmd = operator.command(sim.true_pose(), sim.time, self.record.distance_travelled)
                if cmd is None:
                    break
                out = sim.step(*cmd)
                if trace is not None:
                    trace.receive_time = sim.time
                now = sim.true_pose()
                if now.floor == last.floor and not self._kidnapped_this_step:
                    self.record.distance_travelled += math.hypot(now.x - last.x, now.y - last.y)
                self._kidnapped_this_step = False
                last = now
                self.recent_truth.append((sim.time, now))
                self._feed(out, now, trace)
                operator.observe(out)
                if operator.capture_requested:  # the strategy stopped to read a doorplate
                    operator.capture_requested = False
                    shot = sim.capture_image()
                    if shot is not None:
                        self.captures.append((shot, sim.true_pose()))
                        self.localizer.on_image(*shot)
                        if trace is not None:  # delivered after this step's scans: log it just after them
                            trace.receive_time = sim.time + CAPTURE_LOG_DELAY
                            trace.image(*shot)
                self._log_notes(trace)
                if self.progress and wallclock.perf_counter() >= next_progress:
                    next_progress += PROGRESS_EVERY
                    print(f"\r{sc.name}: t = {sim.time:6.1f} s, {self.record.distance_travelled:6.1f} m, "
                          f"{len(self.record.samples)} updates, {wallclock.perf_counter() - wall0:5.1f} s wall",
                          end="", file=sys.stderr, flush=True)
            if self.progress:
                print(file=sys.stderr)

    _kidnapped_this_step = False

    def _feed(self, out, truth, trace) -> None:
        loc = self.localizer
        for odom in out.odometry:
            loc.on_odometry(odom)
            self._last_odom = odom
            self.record.truth_path.append((odom.header.stamp.to_seconds(), truth.x, truth.y))
            if trace is not None:
                trace.odometry(odom)
                t = odom.header.stamp.to_seconds()
                trace.ground_truth(t, truth.x, truth.y, truth.yaw)
                p = odom.pose.pose
                trace.transforms(t, [("odom", self.profile.base_frame, (p.position.x, p.position.y, 0.0),
                                      (p.orientation.x, p.orientation.y, p.orientation.z, p.orientation.w))])
        for image, info in out.images:
            loc.on_image(image, info)
            if trace is not None:
                trace.image(image, info)
        for scan in out.scans:
            if trace is not None:
                trace.scan(scan)
            t0 = wallclock.perf_counter()
            estimate = loc.on_scan(scan)
            spent = wallclock.perf_counter() - t0
            if estimate is not None:
                self._sample(estimate, truth, spent, trace)

    def _truth_at(self, t: float):
        """The true pose at time t: the step pose at or just after t (steps are 10 ms apart),
        never interpolated across a kidnap."""
        for when, pose in self.recent_truth:
            if when >= t - 1e-9:
                return pose
        return self.recent_truth[-1][1]

    def _sample(self, est: PoseEstimate, truth, spent: float, trace) -> None:
        truth = self._truth_at(est.stamp.to_seconds())
        cov = np.asarray(est.pose.covariance).reshape(6, 6)
        std = float(math.sqrt(max(np.linalg.eigvalsh(cov[:2, :2]).max(), 0.0)))
        self.record.samples.append(Sample(
            time=est.stamp.to_seconds(), travelled=self.record.distance_travelled,
            true_pose=(truth.x, truth.y, truth.yaw), true_floor=truth.floor, estimate=est.pose.pose.xyyaw(),
            # a method without a floor estimate localizes on the map it was given: the start floor's
            position_std=std, hypotheses=est.hypotheses, update_seconds=spent,
            estimated_floor=est.floor if est.floor is not None else self.floor,
            best_probability=est.best_probability))
        if trace is not None:
            t = est.stamp.to_seconds()
            trace.estimate(t, est.pose)
            trace.localizer_status(t, json.dumps({"hypotheses": est.hypotheses, "best_probability": est.best_probability,
                                                  "floor": est.floor}))
            if est.particles is not None:
                trace.particles(t, est.particles)
            odom = getattr(self, "_last_odom", None)
            if odom is not None:
                trace.transforms(t, [("map", "odom", *_map_to_odom(est.pose.pose.xyyaw(), odom.pose.pose.xyyaw()))])

    def _fire_events(self, pending, trace, operator):
        sim, rec = self.sim, self.record
        for end, event in list(self.active):
            if sim.time >= end:
                self.active.remove((end, event))
                self._apply(event, on=False)
                self._log(trace, type(event).__name__, "end")
        still = []
        for event in pending:
            trig = event.trigger
            due = (trig.at_time is not None and sim.time >= trig.at_time) or \
                  (trig.after_distance is not None and rec.distance_travelled >= trig.after_distance)
            if not due:
                still.append(event)
                continue
            self._apply(event, on=True)
            if isinstance(event, Kidnap):
                operator.on_kidnap()
                self._kidnapped_this_step = True
                self._log(trace, "kidnap", f"to x={event.x:.2f} y={event.y:.2f} yaw={math.degrees(event.yaw):.1f} deg"
                          + (f" floor {event.floor}" if event.floor is not None else ""))
            else:
                self._log(trace, type(event).__name__, "start")
                duration = getattr(event, "duration", None)
                if duration is not None:
                    self.active.append((sim.time + duration, event))
        return still

    def _apply(self, event, on: bool) -> None:
        sim = self.sim
        if isinstance(event, Kidnap):
            sim.kidnap(event.x, event.y, event.yaw, floor=event.floor)
        elif isinstance(event, LidarDropout):
            sim.lidar.enabled = not on
        elif isinstance(event, LidarNoiseBurst):
            sim.lidar.noise_scale = event.scale if on else 1.0
        elif isinstance(event, CameraOff):
            sim.camera.enabled = not on
        elif isinstance(event, OdometrySlip):
            sim.odometry.slip_factor = event.factor if on else 1.0

    def _log_notes(self, trace) -> None:
        """The localizer's own account of its decisions (optional take_notes), as events."""
        take = getattr(self.localizer, "take_notes", None)
        for _, note in (take() if take is not None else []):
            self._log(trace, "localizer", note)

    def _log(self, trace, kind: str, detail: str) -> None:
        import json
        ev = RunEvent(self.sim.time, self.record.distance_travelled, _snake(kind), detail)
        self.record.events.append(ev)
        if trace is not None:
            trace.event(ev.time, json.dumps({"kind": ev.kind, "detail": ev.detail, "travelled": round(ev.travelled, 4)}))

    def _trace_static(self, trace) -> None:
        trace.transforms(0.0, sensor_mounts(self.profile), static=True)
        trace.occupancy_map(0.0, self.grid)


def _door_spacing(world) -> float | None:
    """The spacing of the corridor's doors when they are evenly spaced (within 1 cm), else None."""
    corridor = getattr(world, "corridor", None)
    positions = sorted(d.position for d in corridor.doors) if corridor is not None else []
    gaps = np.diff(positions)
    if len(gaps) == 0 or gaps.max() - gaps.min() > 0.01:
        return None
    return float(gaps.mean())


def sensor_mounts(profile) -> list[tuple[str, str, tuple, tuple]]:
    """(parent, child, xyz, quaternion) of the laser and camera on the base frame, from the URDF:
    what the robot's /tf_static carries."""
    model = UrdfModel(profile.urdf)
    base = model.fixed_transform(profile.base_frame)
    mounts = []
    for frame in (profile.lidar.frame_id, profile.camera.frame_id):
        t = model.fixed_transform(frame)
        rel = Transform(base.r.T @ (t.t - base.t), base.r.T @ t.r)
        mounts.append((profile.base_frame, frame, tuple(float(v) for v in rel.t), rel.quaternion()))
    return mounts


def tell_mounts(localizer, mounts) -> None:
    """Hand the sensor mounts to a localizer that takes them (stack/localizer.py)."""
    if not hasattr(localizer, "on_static_transform"):
        return
    for parent, child, (x, y, _), quat in mounts:
        localizer.on_static_transform(parent, child, x, y, Quaternion(*quat).yaw())


def _snake(name: str) -> str:
    out = "".join("_" + c.lower() if c.isupper() else c for c in name).lstrip("_")
    return out


def _initial_pose(pose, covariance) -> PoseWithCovariance:
    cov = np.zeros((6, 6))
    sx, sy, syaw = covariance
    cov[0, 0], cov[1, 1], cov[5, 5] = sx ** 2, sy ** 2, syaw ** 2
    return PoseWithCovariance(Pose.from_xyyaw(*pose), cov.ravel())


def _map_to_odom(map_base, odom_base):
    """map->odom = map->base * (odom->base)^-1, as a localizer node publishes it."""
    mx, my, myaw = map_base
    ox, oy, oyaw = odom_base
    yaw = myaw - oyaw
    c, s = math.cos(yaw), math.sin(yaw)
    tx, ty = mx - (c * ox - s * oy), my - (s * ox + c * oy)
    return (tx, ty, 0.0), (0.0, 0.0, math.sin(yaw / 2), math.cos(yaw / 2))


def _baseline_seconds(grid: OccupancyGrid) -> float:
    """A fixed reference workload on this run's map, timed now (median of 5): ray casting
    100 poses x 60 beams to 8 m. Update times are reported relative to it, so a gate on
    'update time' survives a busy or slower machine."""
    rng = np.random.default_rng(0)
    free = np.argwhere(grid.free_mask)
    cells = free[rng.integers(0, len(free), BASELINE_POSES)] if len(free) else np.zeros((BASELINE_POSES, 2), int)
    xy = grid.cell_to_world(cells[:, ::-1])
    poses = np.column_stack([xy, rng.uniform(-math.pi, math.pi, BASELINE_POSES)])
    angles = np.linspace(-math.pi, math.pi, BASELINE_BEAMS, endpoint=False)
    times = []
    for _ in range(5):
        t0 = wallclock.perf_counter()
        cast_rays(grid, poses, angles, BASELINE_RANGE)
        times.append(wallclock.perf_counter() - t0)
    return float(np.median(times))
