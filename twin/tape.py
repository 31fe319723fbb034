"""A scripted drive's twin, simulated once and replayed under every seed's sensor noise.

What the twin computes with physics and ray casts (the robot's true path, its wheels' angles,
the gyro's true rate, each scan's true ranges, bumper contacts) is a function of the world, the
robot, the start and the commands; the seed only draws the sensors' noise, each sensor from its
own stream (twin/random_streams.py). When the commands cannot depend on the sensors (a harness
script without behaviours or events: harness/live.py decides), a run is its drive's recording
plus that seed's noise. `TapeRecorder` records a live `Simulation` into a `DriveTape`;
`TapedSimulation` replays one through the sensors' own noise code (SimulatedLidar._finish_scan,
YawGyro.sample, DiffDriveOdometry.update) with the seed's streams, so every message is the live
run's, bit for bit (tests/test_tape.py). A replay given another command than the recorded one
raises TapeDiverged: it never makes up a step.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from twin.lidar import SimulatedLidar
from twin.odometry import Calibration, DiffDriveOdometry, YawGyro
from twin.random_streams import stream
from twin.robot import TruePose
from twin.robots import RobotProfile, nominal_geometry
from twin.sim import Simulation, StepOutput

TAPE_CACHE_BYTES = 512 * 2 ** 20  # a sweep worker keeps its drives' tapes up to this much (oldest dropped)


class TapeDiverged(RuntimeError):
    """A replay asked for a step its tape does not hold."""


@dataclass
class DriveTape:
    """What a drive's twin computed, step by step (index i: after step i + 1)."""

    dt: float
    physics_hz: float
    odom_every: int
    floor: int
    start_truth: TruePose
    start_wheels: tuple[float, float]
    commands: list[tuple[float, float]] = field(default_factory=list)
    truths: list[TruePose] = field(default_factory=list)
    contacts: list[tuple[float, float] | None] = field(default_factory=list)
    yaw_rates: list[float] = field(default_factory=list)  # the gyro's true rate (a robot without one: empty)
    wheels: dict[int, tuple[float, float]] = field(default_factory=dict)  # step count -> wheel angles read
    scans: dict[int, list[tuple[int, float, np.ndarray]]] = field(default_factory=dict)  # -> (lidar, start, true)

    @property
    def nbytes(self) -> int:
        return 200 * len(self.commands) + sum(true.nbytes + 64 for step in self.scans.values() for _, _, true in step)


class TapeRecorder:
    """A live Simulation, recorded as it steps (the Simulator the harness drives)."""

    def __init__(self, sim: Simulation) -> None:
        self.sim = sim
        self._count = 0
        sim_wheels = sim.robot.wheel_angles
        self.tape = DriveTape(sim.dt, sim.physics_hz, sim._odom_every, sim.floor, sim.true_pose(), sim_wheels())

        def wheel_angles():
            angles = sim_wheels()
            self.tape.wheels[self._count] = angles
            return angles

        sim.robot.wheel_angles = wheel_angles
        if sim.gyro is not None:
            sample = sim.gyro.sample

            def gyro_sample(rate, dt):
                self.tape.yaw_rates.append(rate)
                sample(rate, dt)

            sim.gyro.sample = gyro_sample
        for k, lidar in enumerate(sim.lidars):
            lidar.on_true_ranges = (lambda start, true, k=k:
                                    self.tape.scans.setdefault(self._count, []).append((k, start, true.copy())))

    @property
    def time(self) -> float:
        return self.sim.time

    def step(self, v: float, omega: float) -> StepOutput:
        self._count += 1
        self.tape.commands.append((v, omega))
        out = self.sim.step(v, omega)
        self.tape.truths.append(self.sim.true_pose())
        return out

    def true_pose(self) -> TruePose:
        return self.sim.true_pose()

    def bumper_contact(self):
        where = self.sim.bumper_contact()
        if len(self.tape.contacts) < self._count:  # once per step, as the harness asks
            self.tape.contacts.append(where)
        return where

    def capture_image(self, topic=None):
        raise TapeDiverged("a taped drive takes no pictures (its runs have no behaviour)")

    def __getattr__(self, name):  # the sensor faults and kidnaps of events: taped runs have none
        raise TapeDiverged(f"a taped drive has no {name} (its runs have no events)")

    def close(self) -> None:
        self.sim.close()

    def __enter__(self) -> TapeRecorder:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


class TapedSimulation:
    """A DriveTape replayed with seed `seed`'s sensor noise: the Simulator the harness drives."""

    def __init__(self, tape: DriveTape, robot: RobotProfile, seed: int, calibration: Calibration) -> None:
        self.tape, self.dt, self.floor = tape, tape.dt, tape.floor
        self.step_count = 0
        self.odometry = DiffDriveOdometry(robot.odometry, nominal_geometry(robot.urdf), calibration,
                                          child_frame_id=robot.base_frame)
        self.gyro = YawGyro(robot.odometry, stream(seed, "gyro"), tape.physics_hz) \
            if robot.odometry.use_gyro_heading else None
        # each lidar's stream as Simulation names it; its bias is drawn on construction there too
        self.lidars = [SimulatedLidar(-1, spec, stream(seed, "lidar" if i == 0 else f"lidar {spec.topic}"))
                       for i, spec in enumerate(robot.lidars)]
        self._first_odometry = self._read_odometry(0.0, tape.start_wheels)

    @property
    def time(self) -> float:
        return self.step_count * self.dt

    def step(self, v: float, omega: float) -> StepOutput:
        tape, i = self.tape, self.step_count
        if i >= len(tape.commands) or tape.commands[i] != (v, omega):
            recorded = tape.commands[i] if i < len(tape.commands) else "the tape's end"
            raise TapeDiverged(f"step {i + 1}: commanded {(v, omega)}, the tape holds {recorded}")
        self.step_count = count = i + 1
        t1 = count * self.dt
        out = StepOutput(t1)
        if self._first_odometry is not None:
            out.odometry.append(self._first_odometry)
            self._first_odometry = None
        if self.gyro is not None:
            self.gyro.sample(tape.yaw_rates[i], self.dt)
        for k, start, true in tape.scans.get(count, ()):
            lidar = self.lidars[k]
            lidar._scan_start = start
            out.scans.append(lidar._finish_scan(true))
        if count % tape.odom_every == 0:
            out.odometry.append(self._read_odometry(t1, tape.wheels[count]))
        return out

    def true_pose(self) -> TruePose:
        return self.tape.truths[self.step_count - 1] if self.step_count else self.tape.start_truth

    def bumper_contact(self):
        return self.tape.contacts[self.step_count - 1]

    def capture_image(self, topic=None):
        raise TapeDiverged("a taped drive takes no pictures (its runs have no behaviour)")

    def __getattr__(self, name):
        raise TapeDiverged(f"a taped drive has no {name} (its runs have no events)")

    def close(self) -> None:
        pass

    def __enter__(self) -> TapedSimulation:
        return self

    def __exit__(self, *exc) -> None:
        pass

    def _read_odometry(self, stamp: float, wheels: tuple[float, float]):
        enc = self.odometry.encoder
        heading = self.gyro.heading if self.gyro is not None else None
        return self.odometry.update(enc.read(wheels[0]), enc.read(wheels[1]), stamp, heading)


class DriveTapes:
    """A sweep worker's tapes, by what makes a drive (the caller's key: everything but the seed)."""

    def __init__(self, max_bytes: int = TAPE_CACHE_BYTES) -> None:
        self.max_bytes = max_bytes
        self._kept: list[tuple[tuple, DriveTape]] = []

    def get(self, key: tuple) -> DriveTape | None:
        for k, tape in self._kept:
            try:
                if k == key:
                    return tape
            except ValueError:  # a key holding arrays: never matched
                continue
        return None

    def keep(self, key: tuple, tape: DriveTape) -> None:
        self._kept.append((key, tape))
        while len(self._kept) > 1 and sum(t.nbytes for _, t in self._kept) > self.max_bytes:
            self._kept.pop(0)
