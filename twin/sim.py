"""One simulated robot in one simulated building, on a fixed-step simulated clock.

A gymnasium-like surface: construct, then `step(v, omega)` as often as needed; each step
advances physics by one fixed step and returns the sensor messages that fell due in it.
Sensors fire at their own rates on the simulated clock; cameras stream only when
`camera_rate_hz` is given, each at its own rate but at most that. Ground truth is kept aside
(`true_pose`); it never appears in a message.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from twin.bullet import pybullet as p

from stack.msgs import CameraInfo, Image, LaserScan, Odometry
from twin.camera import SimulatedCamera
from twin.drive import DiffDriveController
from twin.lidar import SimulatedLidar
from twin.odometry import Calibration, DiffDriveOdometry, YawGyro
from twin.door_bodies import SwingingDoors
from twin.people_bodies import People
from twin.random_streams import stream
from twin.robot import SimRobot, TruePose, true_pose
from twin.robots import NominalGeometry, RobotProfile, nominal_geometry
from twin.world_builder import BuiltWorld, build_world
from twin.world_spec import WorldSpec

DEFAULT_PHYSICS_HZ = 100.0  # 10 ms steps: Kobuki's 50 Hz odometry on every 2nd, KARA's 20 Hz on every 5th
# Bullet's solver stops before its 50 iterations once a pass changes the impulses by less than
# this (a squared-impulse sum; PyBullet's own default is 1e-7). docs/physics.md has the study.
SOLVER_RESIDUAL_THRESHOLD = 1e-5
GRAVITY = 9.81


class SimulationError(RuntimeError):
    """A simulation that cannot be set up as asked (the message says why)."""


LATERAL_NORMAL_Z = 0.5  # |normal z| below this: a contact against something standing, not the floor
CONTACT_DISTANCE = 1e-3  # m: penetration or a touch within 1 mm


@dataclass
class StepOutput:
    stamp: float
    scans: list[LaserScan] = field(default_factory=list)  # every lidar's, in the profile's order (by header.frame_id)
    odometry: list[Odometry] = field(default_factory=list)
    images: list[tuple[Image, CameraInfo]] = field(default_factory=list)  # every camera's due (by header.frame_id)


class Simulation:
    def __init__(self, world: WorldSpec, robot: RobotProfile, start: tuple[float, float, float], *,
                 floor: int | None = None, seed: int = 0, physics_hz: float = DEFAULT_PHYSICS_HZ,
                 calibration: Calibration = Calibration(), camera_rate_hz: float | None = None,
                 with_plates: bool = True, people: tuple = (), swinging_doors: frozenset = frozenset(),
                 worlds: WorldCache | None = None):
        """`worlds`: reuse a built world kept there (the same spec, plates and swinging doors),
        and leave it there on close(), instead of building one and disconnecting."""
        self.world_spec = world
        self.profile = robot
        self._true_pose: TruePose | None = None  # this step's, once read
        self.seed = seed
        self.dt = 1.0 / physics_hz
        self.physics_hz = physics_hz
        self.floor = world.floors[0] if floor is None else floor
        odom_period = physics_hz / robot.odometry.rate_hz
        if abs(odom_period - round(odom_period)) > 1e-9:
            raise SimulationError(f"physics rate {physics_hz} Hz is not a multiple of the odometry rate "
                                  f"{robot.odometry.rate_hz} Hz of robot {robot.name!r}")
        self._odom_every = int(round(odom_period))
        self._camera_cap_hz = camera_rate_hz
        self._worlds = worlds
        key = (world, with_plates, frozenset(swinging_doors), physics_hz)
        kept = worlds.take(key) if worlds is not None else None
        self.client = p.connect(p.DIRECT) if kept is None else kept[0].client
        try:
            if kept is None:
                built = self._build(world, with_plates, swinging_doors)
                kept = built, frozenset(_bodies(self.client))
            self.world: BuiltWorld = kept[0]
            self._static = kept[1]  # the world's bodies (build_world's, plates included)
            self._key = key
            self._setup(world, robot, start, calibration, people, swinging_doors)
        except Exception:
            if kept is not None:
                kept[0].disconnect()
            else:
                p.disconnect(self.client)
            raise
        self.step_count = 0

    def _build(self, world, with_plates, swinging_doors) -> BuiltWorld:
        c = self.client
        p.resetSimulation(physicsClientId=c)
        p.setPhysicsEngineParameter(fixedTimeStep=self.dt, deterministicOverlappingPairs=1,
                                    solverResidualThreshold=SOLVER_RESIDUAL_THRESHOLD, physicsClientId=c)
        p.setGravity(0, 0, -GRAVITY, physicsClientId=c)
        return build_world(c, world, with_plates=with_plates, swinging=frozenset(swinging_doors))

    def _setup(self, world, robot, start, calibration, people, swinging_doors) -> None:
        c = self.client
        z0 = world.floor_z(self.floor)
        self.robot = SimRobot(c, robot, start[0], start[1], start[2], z0)
        geometry = nominal_geometry(robot.urdf)
        self.calibration = calibration
        self.controller = DiffDriveController(robot.drive, _believed(geometry, calibration))
        self.odometry = DiffDriveOdometry(robot.odometry, geometry, calibration,
                                          child_frame_id=robot.base_frame)
        self.gyro = YawGyro(robot.odometry, stream(self.seed, "gyro"), self.physics_hz) \
            if robot.odometry.use_gyro_heading else None
        # each lidar its own noise stream; the first keeps the name a one-lidar robot always had
        self.lidars = [SimulatedLidar(c, spec, stream(self.seed, "lidar" if i == 0 else f"lidar {spec.topic}"),
                                      static_rays=self.world.ray_world)
                       for i, spec in enumerate(robot.lidars)]
        self.lidar = self.lidars[0]
        self._lidar_frames = [lidar.spec.frame_id for lidar in self.lidars]
        # each camera its own noise stream; the first keeps the name a one-camera robot always had
        self.cameras = [SimulatedCamera(c, spec, stream(self.seed, "camera" if i == 0 else f"camera {spec.topic}"))
                        for i, spec in enumerate(robot.cameras)]
        self.camera = self.cameras[0] if self.cameras else None
        # (camera, every how many steps): each renders only in the steps its frame falls due in, at
        # its own rate capped at camera_rate_hz (TinyRenderer passes are the slowest part of a run)
        self._streamed = [] if not self._camera_cap_hz else [
            (camera, max(1, int(round(self.physics_hz / min(camera.spec.rate_hz, self._camera_cap_hz)))))
            for camera in self.cameras]
        self._laser_poses = self._lidar_poses()
        self._robot_radius = self.robot.model.footprint(robot.base_frame)[0]
        self.people = None  # twin/people.py: walkers the map does not show
        if people:
            self.people = People(c, tuple(people), self.world.floors, world.floor_z, self.floor,
                                 (start[0], start[1], self._robot_radius), self.seed)
            self._moving_world()
        self.doors = None  # twin/door_bodies.py: doors that open or close during the run
        if swinging_doors:
            self.doors = SwingingDoors(c, world, self.world.floors, self.world.plate_ids, frozenset(swinging_doors))
            self._moving_world()
        self._first_odometry = self._read_odometry(0.0)

    def _moving_world(self) -> None:
        for lidar in self.lidars:
            lidar.moving_world = True

    def _lidar_poses(self) -> list:
        link_pose = self.robot.link_pose
        return [link_pose(frame) for frame in self._lidar_frames]

    @property
    def _laser_pose(self):
        """The first lidar's pose after the last step."""
        return self._laser_poses[0]

    @property
    def time(self) -> float:
        return self.step_count * self.dt

    def step(self, v: float, omega: float) -> StepOutput:
        """Command (v, omega) for one physics step and collect the messages that fell due."""
        # locals for what the step reads more than once (it runs 100 times a simulated second)
        robot, dt = self.robot, self.dt
        left, right = self.controller.wheel_speeds(v, omega, dt)
        robot.set_wheel_speeds(left, right)
        if self.people is not None:
            x, y, _, _ = robot.planar_pose()
            self.people.advance(dt, (x, y), self._robot_radius, self.floor)
        if self.doors is not None:
            self.doors.advance(dt)
        t0, poses0 = self.step_count * dt, self._laser_poses  # self.time
        p.stepSimulation(self.client)
        robot.moved()
        self._true_pose = None
        self.step_count = count = self.step_count + 1
        t1 = count * dt
        out = StepOutput(t1)
        if self._first_odometry is not None:
            out.odometry.append(self._first_odometry)
            self._first_odometry = None
        if self.gyro is not None:
            self.gyro.sample(robot.yaw_rate(), dt)
        self._laser_poses = poses1 = self._lidar_poses()
        for lidar, pose0, pose1 in zip(self.lidars, poses0, poses1, strict=True):
            scans = lidar.advance(t0, pose0, t1, pose1)
            if scans:
                out.scans += scans
        if count % self._odom_every == 0:
            out.odometry.append(self._read_odometry(t1))
        for camera, every in self._streamed:
            if count % every == 0:
                shot = self._capture(camera)
                if shot is not None:
                    out.images.append(shot)
        return out

    def _read_odometry(self, stamp: float) -> Odometry:
        left, right = self.robot.wheel_angles()
        enc = self.odometry.encoder
        heading = self.gyro.heading if self.gyro is not None else None
        return self.odometry.update(enc.read(left), enc.read(right), stamp, heading)

    def capture_image(self, topic: str | None = None) -> tuple[Image, CameraInfo] | None:
        """An image from the camera under namespace `topic` (None: the first); None when it is
        off or the robot has none."""
        if self.camera is None:
            return None
        if topic is None:
            return self._capture(self.camera)
        spec = self.profile.camera_on(topic)
        return self._capture(next(c for c in self.cameras if c.spec is spec))

    def _capture(self, camera: SimulatedCamera) -> tuple[Image, CameraInfo] | None:
        return camera.capture(self.robot.link_pose(camera.spec.frame_id), self.time)

    def true_pose(self) -> TruePose:
        # read once per step: the operator's command and the ground truth both ask for it
        pose = self._true_pose
        if pose is None:
            x, y, yaw, _ = self.robot.planar_pose()
            pose = self._true_pose = true_pose(x, y, yaw, self.floor)
        return pose

    def swing_door(self, floor: int, index: int, open_deg: float, seconds: float) -> None:
        """Turn corridor door `index` on `floor` (one given in swinging_doors) to open_deg over `seconds`."""
        if self.doors is None or (floor, index) not in self.doors.doors:
            raise SimulationError(f"door {index} on floor {floor} was not built to swing (swinging_doors)")
        self.doors.swing(floor, index, open_deg, seconds)

    def kidnap(self, x: float, y: float, yaw: float, floor: int | None = None) -> None:
        """Carry the robot elsewhere without telling its sensors or the stack."""
        if floor is not None:
            self.world_spec.floor_z(floor)
            self.floor = floor
        self.robot.teleport(x, y, yaw, self.world_spec.floor_z(self.floor))
        self._true_pose = None
        self.controller.stop()
        self._laser_poses = self._lidar_poses()
        for lidar, pose in zip(self.lidars, self._laser_poses, strict=True):
            lidar.restart_track(self.time, pose)

    def bumper_contact(self) -> tuple[float, float] | None:
        """Where the robot touches a wall or an obstacle (a contact whose normal is not
        vertical: the wheels and casters on the floor do not count), or None. On a Kobuki
        this is what its bumpers report."""
        for c in p.getContactPoints(bodyA=self.robot.body, physicsClientId=self.client):
            body_b, normal, distance = c[2], c[7], c[8]
            if body_b != self.robot.body and abs(normal[2]) < LATERAL_NORMAL_Z and distance <= CONTACT_DISTANCE:
                return float(c[5][0]), float(c[5][1])
        return None

    # sensor faults a scenario scripts (harness/scenario/events.py)
    def set_lidar_enabled(self, enabled: bool) -> None:
        """Lidars that dropped out publish nothing, as their drivers do (every lidar of the robot)."""
        for lidar in self.lidars:
            lidar.enabled = bool(enabled)

    def set_lidar_noise_scale(self, scale: float) -> None:
        """Multiply the lidars' range noise models (1.0: the profile's; every lidar of the robot)."""
        for lidar in self.lidars:
            lidar.noise_scale = float(scale)

    def set_camera_enabled(self, enabled: bool) -> None:
        """Cameras that are off render nothing (every camera of the robot)."""
        for camera in self.cameras:
            camera.enabled = bool(enabled)

    def set_odometry_slip(self, factor: float) -> None:
        """The wheels report `factor` times their motion (1.0: no slip)."""
        self.odometry.slip_factor = float(factor)

    def close(self) -> None:
        if self.client is not None and p.isConnected(self.client):
            if self._worlds is not None:
                self._worlds.keep(self._key, self.world, self._static)
            else:
                self.world.disconnect()
        self.client = None

    def __enter__(self) -> Simulation:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


class WorldCache:
    """Built worlds kept for the next Simulation of the same world (a sweep worker's runs).

    A world is handed back with only its static bodies (build_world's): the robot, people and
    swinging doors a run added are removed, and the next run adds its own, so a run on a kept
    world is the run on a fresh one (tests/test_world_reuse.py). At most `size` worlds are kept
    (the oldest disconnected); close() disconnects them all."""

    def __init__(self, size: int = 1) -> None:
        self.size = size
        self._kept: list[tuple[tuple, BuiltWorld, frozenset]] = []

    def take(self, key: tuple) -> tuple[BuiltWorld, frozenset] | None:
        for i, (k, built, static) in enumerate(self._kept):
            if _same(k, key):
                del self._kept[i]
                return built, static
        return None

    def keep(self, key: tuple, built: BuiltWorld, static: frozenset) -> None:
        """Keep `built` with only its `static` bodies."""
        for body in _bodies(built.client):
            if body not in static:
                p.removeBody(body, physicsClientId=built.client)
        self._kept.append((key, built, static))
        while len(self._kept) > self.size:
            self._kept.pop(0)[1].disconnect()

    def close(self) -> None:
        for _, built, _ in self._kept:
            built.disconnect()
        self._kept = []

    def __enter__(self) -> WorldCache:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def _same(a: tuple, b: tuple) -> bool:
    try:
        return bool(a == b)
    except ValueError:  # a spec holding arrays: not compared, not shared
        return False


def _bodies(client: int) -> list[int]:
    return [p.getBodyUniqueId(i, physicsClientId=client) for i in range(p.getNumBodies(physicsClientId=client))]


def _believed(geometry, calibration: Calibration):
    r_left, r_right, separation = calibration.believed(geometry)
    return NominalGeometry(wheel_radius=(r_left + r_right) / 2, wheel_separation=separation)

