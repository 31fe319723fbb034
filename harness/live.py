"""The live source of the stream: a scenario driven through the twin.

This is the harness's one door to the simulator: `Simulator` is all it uses of it, and
`twin.sim` is imported only when a live run starts, so loading scenarios, replaying traces
and scoring need no PyBullet. Each physics step yields, in order: the events that fell
due, the true pose (GROUND_TRUTH), the step's odometry, streamed images (each camera's
under its own namespace) and scans (each lidar's on its own topic), then the image a
behaviour asked for (from the camera the stack reads, `stack.camera_topic`).
"""

from __future__ import annotations


from dataclasses import dataclass, replace
from typing import Protocol
from collections.abc import Iterator

import numpy as np

from harness.scenario.operator import Operator, ScriptError
from harness.scorer import PathLength
from harness.timing import TwinStepTimer
from harness.stream import (BEHAVIOUR, CONTACT, EVENT, GROUND_TRUTH, INITIAL_POSE, MAP, ODOM, TF_STATIC,
                            WORLD_CHANGE, Delivery, Event, SensorMount, TruePose, image_topic)
from stack.msgs import CameraInfo, Image, Pose, PoseWithCovariance

CAMERA_STREAM_HZ = 1.0  # robot.camera: true streams each camera at its rate, at most this (TinyRenderer is slow)
# A step that should move the robot (drive, goto, a behaviour) but leaves it within this many
# metres for this long has stalled: pinned, circling or stuck, an event and a failure.
STALL_DISTANCE, STALL_WINDOW = 0.10, 30.0  # m, s
MOVING_STEPS = ("drive", "goto", "strategy")


class Simulator(Protocol):
    """What the harness uses of `twin.sim.Simulation`."""

    @property
    def time(self) -> float: ...

    def step(self, v: float, omega: float): ...  # -> StepOutput(odometry, images, scans)

    def true_pose(self): ...  # -> x, y, yaw, floor

    def capture_image(self, topic: str | None = None) -> tuple[Image, CameraInfo] | None: ...

    def kidnap(self, x: float, y: float, yaw: float, floor: int | None = None) -> None: ...

    def swing_door(self, floor: int, index: int, open_deg: float, seconds: float) -> None: ...

    def set_lidar_enabled(self, enabled: bool) -> None: ...

    def set_lidar_noise_scale(self, scale: float) -> None: ...

    def set_camera_enabled(self, enabled: bool) -> None: ...

    def set_odometry_slip(self, factor: float) -> None: ...

    def bumper_contact(self) -> tuple[float, float] | None: ...  # where the robot touches a wall, or None


@dataclass
class RunControl:
    """What a scenario event may act on (harness/scenario/events.py)."""

    sim: Simulator
    operator: Operator
    path: PathLength


class TwinSource:
    """Iterate to run the scenario in the twin; `captures` holds the images a behaviour
    asked for, with the true pose they were taken at."""

    def __init__(self, scenario, seed: int, pose, floor: int, world, profile, calibration, grid,
                 mounts: list[SensorMount], initial: PoseWithCovariance | None, rng_strategy, worlds=None,
                 timing: bool = True, tapes=None) -> None:
        """`worlds`: a twin.sim.WorldCache whose built world the run may reuse (None: its own).
        `timing`: False times no reference work beside the steps (--no-timing): no twin_*
        metrics. `tapes`: a twin.tape.DriveTapes (a sweep worker's): a run whose commands
        cannot depend on its sensors (`tape_key`) replays its drive from there when another
        seed recorded it, and records it there when none did."""
        self.worlds, self.tapes = worlds, tapes
        self.scenario, self.seed, self.pose, self.floor = scenario, seed, pose, floor
        self.world, self.profile, self.calibration, self.grid = world, profile, calibration, grid
        self.mounts, self.initial = mounts, initial
        # each lidar publishes on its own topic; its frame (unique per robot) tells its scans apart
        self._topics = {lidar.frame_id: lidar.topic for lidar in profile.lidars}
        self._stack_frame = profile.lidar_on(scenario.stack.scan_topic).frame_id
        # and each camera under its own namespace; a behaviour's captures come from the stack's
        self._image_topics = {camera.frame_id: image_topic(camera.topic) for camera in profile.cameras}
        self._stack_camera = scenario.stack.camera_topic if profile.cameras else None
        try:
            self.operator = Operator(scenario.script, profile.drive.max_angular, rng=rng_strategy)
        except ScriptError as err:
            raise ScriptError(f"{scenario.path}: {err}") from None
        self.path = PathLength()
        self.captures: list = []
        self.script_finished = False  # the operator ran out of steps (else duration_limit cut it)
        self.unfired: list = []  # events whose trigger never came
        self.contacts: list[tuple[float, float, float]] = []  # (t, x, y) where each contact began
        self._touching = False
        self.stalls: list[str] = []  # steps that stopped making progress
        self._progress = (-1, 0.0, 0.0)  # (step index, time, metres) of the last progress
        # the twin's steps and captures, against interleaved reference work (None: not timed;
        # made in __iter__, once it is known whether the run steps a twin or replays a tape)
        self.timer = None
        self._timing = timing
        self.simulated = 0.0  # s of simulated time stepped

    def __iter__(self) -> Iterator[Delivery]:
        from twin.people import PeopleError
        from twin.sim import Simulation  # the simulator loads only for a live run
        from twin.tape import TapedSimulation, TapeRecorder

        sc = self.scenario
        camera_hz = CAMERA_STREAM_HZ if sc.robot.camera else None
        key = self.tape_key() if self.tapes is not None else None
        tape = self.tapes.get(key) if key is not None else None
        recorder = None
        try:
            if tape is not None:  # this drive, recorded under another seed: its noise is this seed's
                sim = TapedSimulation(tape, self.profile, self.seed, self.calibration)  # nothing to time
            else:
                self.timer = TwinStepTimer() if self._timing else None
                swinging = frozenset(e.door(self.world) for e in sc.events if e.kind == "door_open")
                sim = Simulation(self.world, self.profile, self.pose, floor=self.floor, seed=self.seed,
                                 calibration=self.calibration, camera_rate_hz=camera_hz, people=sc.people,
                                 swinging_doors=swinging, worlds=self.worlds)
                if key is not None:
                    sim = recorder = TapeRecorder(sim)
        except PeopleError as err:  # random walkers that found no free place at this seed
            raise sc.error(err.field, str(err)) from None
        with sim:
            run = RunControl(sim, self.operator, self.path)
            yield Delivery(0.0, TF_STATIC, tuple(self.mounts))
            yield Delivery(0.0, MAP, self.grid)
            yield Delivery(0.0, INITIAL_POSE, self.initial)
            yield Delivery(0.0, GROUND_TRUTH, self._truth(sim))
            for change in sc.changes:  # made after mapping: the twin has them, the stack's map does not
                yield Delivery(0.0, EVENT, Event(WORLD_CHANGE, change.describe()))
            pending, active = list(sc.events), []
            while sim.time < sc.duration_limit:
                if pending or active:
                    pending = yield from self._fire_events(run, pending, active)
                cmd = self.operator.command(sim.true_pose(), sim.time, self.path.metres)
                if cmd is None:
                    self.script_finished = True
                    break
                yield from self._step(sim, cmd)
            self.unfired = pending
            if recorder is not None:  # the drive ran to its own end: other seeds may replay it
                self.tapes.keep(key, recorder.tape)

    def tape_key(self) -> tuple | None:
        """What this run's drive is made of when nothing of it depends on the seed but the
        sensors' noise, so that another seed's run replays it (twin/tape.py): no behaviour (it
        answers the sensors), no event, no people, no camera stream, no twin timing asserted
        (a replay steps no twin); None otherwise. The scenario without its stack, expectations
        and label, the start pose and floor."""
        from harness.scenario.model import Expectations, StackRef, StrategyStep
        sc = self.scenario
        if (sc.events or sc.people or sc.robot.camera or any(isinstance(s, StrategyStep) for s in sc.script)
                or sc.asserts_twin_timing()):
            return None
        return replace(sc, stack=StackRef(), expect=Expectations(), label=""), tuple(self.pose), self.floor

    def speed(self) -> dict[str, float]:
        """The twin's speed metrics (harness.timing.twin_speed); empty before a step."""
        return self.timer.speed(self.simulated) if self.timer else {}

    def failures(self, stopped: bool = False) -> list[str]:
        """Why this run cannot be judged as scripted: a script cut short, an event that never fired.
        `stopped`: the run was ended from outside (a signal), which says so itself: its script
        and events are not reported as unfinished."""
        out = []
        if not self.script_finished and not stopped:
            step = self.operator.steps[min(self.operator.index, len(self.operator.steps) - 1)]
            out.append(f"script cut short: duration_limit {self.scenario.duration_limit:g} s reached in step "
                       f"{self.operator.index + 1} of {len(self.operator.steps)} ({step.kind}) after "
                       f"{self.path.metres:.2f} m")
        out += self.stalls
        out += self.operator.failures
        if self.contacts and not self.scenario.allow_contact:
            t, x, y = self.contacts[0]
            out.append(f"robot in contact with a wall or obstacle {len(self.contacts)} time(s), first at t={t:.2f} s "
                       f"(x={x:.2f}, y={y:.2f}); set allow_contact: true where that is intended")
        for event in () if stopped else self.unfired:
            trig = event.trigger
            when = f"at_time {trig.at_time:g} s" if trig.at_time is not None else f"after_distance {trig.after_distance:g} m"
            out.append(f"event never fired: {event.kind} {when} (the run ended at {self.path.metres:.2f} m)")
        return out

    def _step(self, sim, cmd) -> Iterator[Delivery]:
        out = self.timer.timed(sim.step, *cmd) if self.timer else sim.step(*cmd)
        t = self.simulated = sim.time
        yield Delivery(t, GROUND_TRUTH, self._truth(sim))
        contact = self._contact(sim, t)
        if contact is not None:
            yield contact
        stall = self._stall(t)
        if stall is not None:
            yield stall
        for odom in out.odometry:
            yield Delivery(t, ODOM, odom)
        for shot in out.images:
            yield Delivery(t, self._image_topics[shot[0].header.frame_id], shot)
        if out.scans:
            for scan in out.scans:
                yield Delivery(t, self._topics[scan.header.frame_id], scan)
            # a behaviour is the robot's software: it drives on the lidar the stack localizes on
            mine = [s for s in out.scans if s.header.frame_id == self._stack_frame]
            if len(mine) != len(out.scans):
                out = replace(out, scans=mine)
        self.operator.observe(out)  # it only reads
        if self.operator.notes:
            for note in self.operator.notes:
                yield Delivery(t, EVENT, Event(BEHAVIOUR, note))
            self.operator.notes.clear()
        if self.operator.capture_requested:  # the behaviour stopped to read a doorplate
            self.operator.capture_requested = False
            shot = (self.timer.timed(sim.capture_image, self._stack_camera) if self.timer
                    else sim.capture_image(self._stack_camera))
            if shot is not None:
                self.captures.append((shot, sim.true_pose()))
                yield Delivery(t, image_topic(self._stack_camera), shot)

    def _contact(self, sim, t: float) -> Delivery | None:
        """A contact with a wall or obstacle begins or ends: an event (the robot's bumper)."""
        where = sim.bumper_contact()
        if (where is not None) == self._touching:
            return None
        self._touching = where is not None
        if where is not None:
            self.contacts.append((t, *where))
            return Delivery(t, EVENT, Event(CONTACT, f"against a wall or obstacle at x={where[0]:.2f} y={where[1]:.2f}"))
        return Delivery(t, EVENT, Event(CONTACT, "end"))

    def _stall(self, t: float) -> Delivery | None:
        """A moving step that has not moved STALL_DISTANCE in STALL_WINDOW s: once per step."""
        index, since, metres = self._progress
        if index != self.operator.index or self.path.metres - metres >= STALL_DISTANCE:
            self._progress = (self.operator.index, t, self.path.metres)
            return None
        steps = self.operator.steps
        if t - since < STALL_WINDOW or index >= len(steps) or steps[index].kind not in MOVING_STEPS:
            return None
        step = steps[index]
        what = f"script[{index}] ({step.kind}{' ' + step.name if step.kind == 'strategy' else ''})"
        detail = (f"{what} made no progress: {self.path.metres - metres:.3f} m in the last "
                  f"{t - since:.0f} s")
        self.stalls.append(f"stalled at t={t:.1f} s: {detail}")
        self._progress = (index, float("inf"), metres)  # reported: not again for this step
        return Delivery(t, EVENT, Event("stall", detail))

    def _truth(self, sim) -> TruePose:
        p = sim.true_pose()
        pose = TruePose.at(sim.time, p.x, p.y, p.yaw, p.floor)
        self.path.add(pose)
        return pose

    def _fire_events(self, run: RunControl, pending: list, active: list):
        """Deliver the events that end or start now; returns the ones still pending."""
        t = run.sim.time
        for end, event in list(active):
            if t >= end:
                active.remove((end, event))
                event.end(run)
                yield Delivery(t, EVENT, Event(event.kind, event.describe_end()))
        still = []
        for event in pending:
            if not event.trigger.due(t, self.path.metres):
                still.append(event)
                continue
            event.start(run)
            yield Delivery(t, EVENT, Event(event.kind, event.describe()))
            if event.duration is not None:
                active.append((t + event.duration, event))
        return still


def initial_pose(pose, covariance) -> PoseWithCovariance:
    """The start pose handed to a tracking localizer, with the scenario's standard deviations."""
    cov = np.zeros((6, 6))
    sx, sy, syaw = covariance
    cov[0, 0], cov[1, 1], cov[5, 5] = sx ** 2, sy ** 2, syaw ** 2
    return PoseWithCovariance(Pose.from_xyyaw(*pose), cov.ravel())


