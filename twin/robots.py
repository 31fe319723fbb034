"""Robot profiles: every number of a robot that is not geometry, with its source.

Geometry (wheel radius and separation, sensor mounts, masses) lives in the URDF files
under `twin/urdf/` (package data, found through importlib.resources); `nominal_geometry`
reads the driver's nominal wheel radius and separation back from the URDF so there is one
source. Sensor, drive and encoder numbers live in each
robot's profile file next to its URDF (`twin/urdf/*.profile.yaml`, read by twin.robot_files;
format in docs/robots.md); this module holds the structures they fill and their bounds.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass, replace
from importlib import resources
from pathlib import Path

import numpy as np

# the shipped robots' files: package data of `twin`, in a checkout and in an installed wheel alike
URDF_DIR = Path(str(resources.files("twin") / "urdf"))


class RobotProfileError(ValueError):
    """A robot name, URDF file or sensor override that cannot be used."""


# Bounds on what sizes the simulation's work per second (a lidar's rays, a camera's pixels).
# Real 2D lidars turn at 5 to 40 Hz (RPLIDAR A2: 5-15, SICK LMS 200: up to 75, Hokuyo UTM: 40)
# with 180 to 3000 beams; a camera of 4096 x 4096 at 60 Hz is beyond what the TinyRenderer does.
LIDAR_RATE_HZ = (1.0, 100.0)  # scans per second
LIDAR_BEAMS = (10, 10_000)  # beams per scan (the Kobuki at 1 Hz: 8000)
LIDAR_MAX_RANGE = 100.0  # m (each beam is cast up to it)
LIDAR_MAX_NOISE_SCALE = 1_000.0
CAMERA_SIZE = (16, 4096)  # pixels, width and height each
CAMERA_MAX_RATE_HZ = 60.0


@dataclass(frozen=True)
class LidarSpec:
    frame_id: str
    angle_min: float  # rad, first beam, counter-clockwise from the laser's x axis
    angle_increment: float  # rad
    beam_count: int
    rate_hz: float  # revolutions (scans) per second
    sweep_fraction: float  # share of the scan period spent measuring (1.0 for a spinning 360 lidar)
    range_min: float
    range_max: float
    # Range noise: sigma = noise_sigma_near below noise_near_limit, else noise_sigma_rel * range.
    noise_sigma_near: float
    noise_near_limit: float
    noise_sigma_rel: float
    systematic_error: float  # per-sensor bias drawn once, uniformly in +-systematic_error [m]
    dropout_prob: float = 0.0  # chance per beam of no return (+inf), e.g. a dark surface
    intensity: float = 47.0  # reported for every return
    samples_per_second: float | None = None  # a spinning lidar trades rate for resolution
    topic: str = "/scan"  # where its scans are published (a robot's lidars each have their own)

    def check(self) -> None:
        """Raise RobotProfileError when the lidar is past the bounds above."""
        lo, hi = LIDAR_RATE_HZ
        if not (math.isfinite(self.rate_hz) and lo <= self.rate_hz <= hi):
            raise RobotProfileError(f"lidar rate_hz: must be from {lo:g} to {hi:g} Hz (LIDAR_RATE_HZ), "
                                    f"got {self.rate_hz!r}")
        lo, hi = LIDAR_BEAMS
        if not lo <= self.beam_count <= hi:
            raise RobotProfileError(f"lidar beam_count: must be from {lo} to {hi} (LIDAR_BEAMS), got {self.beam_count}")
        if not (math.isfinite(self.range_max) and self.range_min < self.range_max <= LIDAR_MAX_RANGE):
            raise RobotProfileError(f"lidar range_max: must be above range_min {self.range_min} m and at most "
                                    f"{LIDAR_MAX_RANGE:g} m (LIDAR_MAX_RANGE), got {self.range_max!r}")

    @property
    def angle_max(self) -> float:
        return self.angle_min + (self.beam_count - 1) * self.angle_increment

    @property
    def scan_time(self) -> float:
        return 1.0 / self.rate_hz

    @property
    def time_increment(self) -> float:
        return self.sweep_fraction * self.scan_time / self.beam_count

    def noise_sigma(self, ranges):
        """The range noise's sigma at `ranges` (a scan's is computed beam by beam in
        twin.lidar._noisy_ranges, the same values: tests/test_twin_step_speed.py)."""
        r = np.asarray(ranges)
        return np.where(r < self.noise_near_limit, self.noise_sigma_near, self.noise_sigma_rel * r)


@dataclass(frozen=True)
class CameraSpec:
    frame_id: str  # optical frame: z forward, x right, y down
    width: int
    height: int
    horizontal_fov: float  # rad
    rate_hz: float
    near: float = 0.05
    far: float = 30.0
    pixel_noise_sigma: float = 2.0  # additive Gaussian noise on 0..255 intensities
    topic: str = "/camera"  # namespace of its <topic>/image_raw and <topic>/camera_info (each camera its own)
    # (top, bottom) fractions of the image height that are rendered; the other rows are RENDER_FILL
    # (twin/camera.py). (0, 1): the whole frame. A simulation setting, not the lens: CameraInfo is the full frame's
    render_band: tuple[float, float] = (0.0, 1.0)
    render_columns: tuple[float, float] = (0.0, 1.0)  # (left, right) fractions of the width, the same way

    def check(self) -> None:
        """Raise RobotProfileError when the camera is past the bounds above."""
        lo, hi = CAMERA_SIZE
        for name in ("width", "height"):
            v = getattr(self, name)
            if not (isinstance(v, int) and lo <= v <= hi):
                raise RobotProfileError(f"camera {name}: must be an integer from {lo} to {hi} pixels (CAMERA_SIZE), "
                                        f"got {v!r}")
        if not (math.isfinite(self.rate_hz) and 0 < self.rate_hz <= CAMERA_MAX_RATE_HZ):
            raise RobotProfileError(f"camera rate_hz: must be above 0 and at most {CAMERA_MAX_RATE_HZ:g} Hz "
                                    f"(CAMERA_MAX_RATE_HZ), got {self.rate_hz!r}")
        top, bottom = self.render_band
        if not (_is_number(top) and _is_number(bottom) and 0.0 <= top < bottom <= 1.0):
            raise RobotProfileError(f"camera render_band: must be [top, bottom], fractions of the image height "
                                    f"with 0 <= top < bottom <= 1, got {list(self.render_band)!r}")
        left, right = self.render_columns
        if not (_is_number(left) and _is_number(right) and 0.0 <= left < right <= 1.0):
            raise RobotProfileError(f"camera render_columns: must be [left, right], fractions of the image width "
                                    f"with 0 <= left < right <= 1, got {list(self.render_columns)!r}")

    @property
    def rendered_rows(self) -> tuple[int, int]:
        """The image rows [first, end) render_band covers (whole rows, rounded outwards)."""
        top, bottom = self.render_band
        return int(math.floor(top * self.height)), int(math.ceil(bottom * self.height))

    @property
    def rendered_columns(self) -> tuple[int, int]:
        """The image columns [first, end) render_columns covers (whole columns, rounded outwards)."""
        left, right = self.render_columns
        return int(math.floor(left * self.width)), int(math.ceil(right * self.width))

    @property
    def fx(self) -> float:
        return (self.width / 2.0) / math.tan(self.horizontal_fov / 2.0)

    def at_resolution(self, width: int, height: int) -> CameraSpec:
        """The same lens on a smaller sensor mode: same field of view."""
        camera = replace(self, width=width, height=height)
        camera.check()
        return camera


@dataclass(frozen=True)
class DriveSpec:
    max_linear: float  # m/s
    max_angular: float  # rad/s
    max_linear_accel: float  # m/s^2
    max_angular_accel: float  # rad/s^2
    wheel_max_torque: float  # N m per wheel motor
    # kg m^2 about each wheel's axle: the drive train's inertia reflected there (rotor inertia x
    # gear ratio^2, MuJoCo's joint `armature`), added to the URDF wheel's (docs/physics.md)
    wheel_armature: float = 0.0


@dataclass(frozen=True)
class OdometrySpec:
    ticks_per_revolution: float
    encoder_bits: int  # counters wrap at 2**bits, as on the real board
    rate_hz: float
    use_gyro_heading: bool
    gyro_noise_density: float = 0.0  # rad/s/sqrt(Hz)
    gyro_bias_sigma: float = 0.0  # rad/s, residual bias after the start-up calibration


@dataclass(frozen=True)
class RobotProfile:
    name: str
    urdf: Path  # a plain URDF (a .xacro expanded, package:// resolved: twin.urdf_source)
    base_frame: str
    lidar: LidarSpec
    camera: CameraSpec | None  # None: the robot has no camera
    drive: DriveSpec
    odometry: OdometrySpec
    caster_link: str | None = None  # the link whose <contact> the merged base takes (None: frictionless)
    more_lidars: tuple[LidarSpec, ...] = ()  # the robot's other lidars, each on its own topic and frame
    more_cameras: tuple[CameraSpec, ...] = ()  # the robot's other cameras (with `camera`), each its own namespace

    @property
    def lidars(self) -> tuple[LidarSpec, ...]:
        """Every lidar of the robot, the first (`lidar`) first."""
        return (self.lidar,) + self.more_lidars

    def lidar_on(self, topic: str) -> LidarSpec:
        """The lidar that publishes on `topic`; RobotProfileError naming the robot's topics."""
        for lidar in self.lidars:
            if lidar.topic == topic:
                return lidar
        raise RobotProfileError(f"robot {self.name!r} has no lidar on {topic!r}; its scan topics: "
                                f"{', '.join(lidar.topic for lidar in self.lidars)}")

    @property
    def cameras(self) -> tuple[CameraSpec, ...]:
        """Every camera of the robot, the first (`camera`) first; () without one."""
        return () if self.camera is None else (self.camera,) + self.more_cameras

    def camera_on(self, topic: str) -> CameraSpec:
        """The camera that publishes under namespace `topic`; RobotProfileError naming the robot's."""
        for camera in self.cameras:
            if camera.topic == topic:
                return camera
        raise RobotProfileError(f"robot {self.name!r} has no camera on {topic!r}; its camera topics: "
                                f"{', '.join(c.topic for c in self.cameras) or 'none'}")


# The shipped robots: each a URDF and a profile file under twin/urdf/ (docs/robots.md).
SHIPPED = {"kobuki": ("kobuki_rplidar_camera.urdf", "kobuki.profile.yaml"), "kara": ("kara.urdf", "kara.profile.yaml")}


def shipped_files(name: str) -> tuple[Path, Path]:
    """(URDF, profile file) of a shipped robot."""
    urdf, profile = SHIPPED[name]
    return URDF_DIR / urdf, URDF_DIR / profile


def _shipped(name: str) -> RobotProfile:
    from twin.robot_files import load_robot  # it builds the dataclasses of this module

    return load_robot(shipped_files(name)[1], shipped_files(name)[0])


def kobuki() -> RobotProfile:
    """Paper 001's Kobuki + RPLIDAR A2 + camera (twin/urdf/kobuki.profile.yaml)."""
    return _shipped("kobuki")


def kara() -> RobotProfile:
    """Paper 000's KARA with its SICK LMS 200 (twin/urdf/kara.profile.yaml)."""
    return _shipped("kara")


LIDAR_OVERRIDES = ("range_max", "rate_hz", "noise_scale", "dropout_prob")


def with_lidar(profile: RobotProfile, **overrides) -> RobotProfile:
    """The profile with its lidars reconfigured (every one of them), as a driver's parameters would:
    range_max [m, above range_min, at most LIDAR_MAX_RANGE], rate_hz (within LIDAR_RATE_HZ; a
    spinning lidar keeps its sample rate, so its beam count, within LIDAR_BEAMS, and angular
    step follow), noise_scale (multiplies the noise model, at most LIDAR_MAX_NOISE_SCALE),
    dropout_prob."""
    unknown = sorted(set(overrides) - set(LIDAR_OVERRIDES))
    if unknown:
        raise RobotProfileError(f"lidar override {unknown[0]!r}: unknown; allowed: {', '.join(LIDAR_OVERRIDES)}")
    lidars = []
    for lidar in profile.lidars:
        try:
            lidars.append(_reconfigured(lidar, overrides))
        except RobotProfileError as err:
            if not profile.more_lidars:
                raise
            raise RobotProfileError(f"{err} (the lidar on {lidar.topic})") from None
    return replace(profile, lidar=lidars[0], more_lidars=tuple(lidars[1:]))


def with_camera_band(profile: RobotProfile, top: float, bottom: float,
                     columns: tuple[float, float] = (0.0, 1.0)) -> RobotProfile:
    """The profile with every camera rendering only rows top..bottom (fractions of the image height)
    and of them the columns columns[0]..columns[1] (fractions of the width)."""
    cameras = [replace(camera, render_band=(top, bottom), render_columns=tuple(columns)) for camera in profile.cameras]
    for camera in cameras:
        camera.check()
    if not cameras:
        raise RobotProfileError(f"robot {profile.name!r} has no camera")
    return replace(profile, camera=cameras[0], more_cameras=tuple(cameras[1:]))


def _reconfigured(lidar: LidarSpec, overrides: dict) -> LidarSpec:
    changes = {}
    if "range_max" in overrides:
        r = overrides["range_max"]
        if not _is_number(r) or not lidar.range_min < r <= LIDAR_MAX_RANGE:
            raise RobotProfileError(f"lidar override 'range_max': must be a number above range_min "
                                    f"{lidar.range_min} m and at most {LIDAR_MAX_RANGE:g} m (LIDAR_MAX_RANGE), got {r!r}")
        changes["range_max"] = float(r)
    if "rate_hz" in overrides:
        rate = overrides["rate_hz"]
        lo, hi = LIDAR_RATE_HZ
        if not _is_number(rate) or not lo <= rate <= hi:
            raise RobotProfileError(f"lidar override 'rate_hz': must be a number from {lo:g} to {hi:g} Hz "
                                    f"(LIDAR_RATE_HZ), got {rate!r}")
        changes["rate_hz"] = float(rate)
        if lidar.samples_per_second is not None:
            beams = int(round(lidar.samples_per_second / rate))
            lo_b, hi_b = LIDAR_BEAMS
            if not lo_b <= beams <= hi_b:
                raise RobotProfileError(
                    f"lidar override 'rate_hz': {rate:g} Hz gives {beams} beams at the lidar's "
                    f"{lidar.samples_per_second:g} samples/s; a scan has {lo_b} to {hi_b} beams (LIDAR_BEAMS), so "
                    f"rate_hz from {lidar.samples_per_second / hi_b:g} to {lidar.samples_per_second / lo_b:g} Hz")
            changes["beam_count"] = beams
            changes["angle_increment"] = 2 * math.pi / beams
    if "noise_scale" in overrides:
        k = overrides["noise_scale"]
        if not _is_number(k) or not 0 <= k <= LIDAR_MAX_NOISE_SCALE:
            raise RobotProfileError(f"lidar override 'noise_scale': must be a number from 0 to "
                                    f"{LIDAR_MAX_NOISE_SCALE:g} (LIDAR_MAX_NOISE_SCALE), got {k!r}")
        changes.update(noise_sigma_near=lidar.noise_sigma_near * k, noise_sigma_rel=lidar.noise_sigma_rel * k)
    if "dropout_prob" in overrides:
        q = overrides["dropout_prob"]
        if not _is_number(q) or not 0 <= q <= 1:
            raise RobotProfileError(f"lidar override 'dropout_prob': must be in [0, 1], got {q!r}")
        changes["dropout_prob"] = float(q)
    out = replace(lidar, **changes)
    out.check()
    return out


def _is_number(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def robot_profile(name: str) -> RobotProfile:
    """A shipped robot by name (its pair of files under twin/urdf/)."""
    if name not in SHIPPED:
        raise RobotProfileError(f"unknown robot {name!r}; known: {', '.join(sorted(SHIPPED))}")
    return _shipped(name)


@dataclass(frozen=True)
class NominalGeometry:
    """What the robot's driver believes: read from the URDF's joints and wheel collisions."""

    wheel_radius: float
    wheel_separation: float


def nominal_geometry(urdf: Path) -> NominalGeometry:
    try:
        root = ET.parse(urdf).getroot()
    except (OSError, ET.ParseError) as err:
        raise RobotProfileError(f"{urdf}: cannot read URDF: {err}") from None
    joints = {j.get("name"): j for j in root.iter("joint")}
    links = {link.get("name"): link for link in root.iter("link")}
    ys, radii = [], []
    for side in ("left", "right"):
        joint = joints.get(f"wheel_{side}_joint")
        if joint is None:
            raise RobotProfileError(f"{urdf}: joint 'wheel_{side}_joint' is missing")
        xyz = [float(v) for v in joint.find("origin").get("xyz").split()]
        ys.append(xyz[1])
        cyl = links[joint.find("child").get("link")].find("collision/geometry/cylinder")
        if cyl is None:
            raise RobotProfileError(f"{urdf}: link 'wheel_{side}_link' has no cylinder collision")
        radii.append(float(cyl.get("radius")))
    return NominalGeometry(wheel_radius=sum(radii) / 2, wheel_separation=abs(ys[0] - ys[1]))
