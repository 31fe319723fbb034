"""Robot profiles: every number of a robot that is not geometry, with its source.

Geometry (wheel radius and separation, sensor mounts, masses) lives in the URDF files
under `urdf/`; `nominal_geometry` reads the driver's nominal wheel radius and separation
back from the URDF so there is one source. Sensor, drive and encoder numbers live here.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

URDF_DIR = Path(__file__).resolve().parents[1] / "urdf"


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
    urdf: Path
    base_frame: str
    lidar: LidarSpec
    camera: CameraSpec
    drive: DriveSpec
    odometry: OdometrySpec


def kobuki() -> RobotProfile:
    return RobotProfile(
        name="kobuki",
        urdf=URDF_DIR / "kobuki_rplidar_camera.urdf",
        base_frame="base_footprint",
        # RPLIDAR A2M8 datasheet: 360 deg, 8000 samples/s, 10 Hz -> 800 beams of 0.45 deg;
        # 0.15 m to 12 m (8 m in paper 001's test); resolution < 0.5 mm below 1.5 m and
        # < 1 % of the distance beyond (taken as 1 sigma = 1 % there, a conservative reading).
        lidar=LidarSpec(
            frame_id="laser_link", angle_min=-math.pi, angle_increment=math.radians(0.45),
            beam_count=800, rate_hz=10.0, sweep_fraction=1.0, range_min=0.15, range_max=12.0,
            noise_sigma_near=0.0005, noise_near_limit=1.5, noise_sigma_rel=0.01,
            systematic_error=0.0, samples_per_second=8000.0),
        # Paper 001: 1280 x 960 at 30 frames/s. Lens not given; 70 deg horizontal is ours.
        camera=CameraSpec(frame_id="camera_optical_frame", width=1280, height=960,
                          horizontal_fov=math.radians(70.0), rate_hz=30.0),
        # FACTS: top speed about 0.7 m/s, about 180 deg/s. Accelerations: the kobuki
        # velocity smoother's defaults (1.0 m/s^2, 2.0 rad/s^2).
        drive=DriveSpec(max_linear=0.7, max_angular=math.pi, max_linear_accel=1.0,
                        max_angular_accel=2.0, wheel_max_torque=1.0),
        # Kobuki: 2578.33 ticks per wheel revolution, 16-bit counters, core sensors at
        # 50 Hz, and kobuki_node takes the heading from the on-board gyro.
        # Gyro (L3G4200D class): noise density 0.03 deg/s/sqrt(Hz).
        odometry=OdometrySpec(ticks_per_revolution=2578.33, encoder_bits=16, rate_hz=50.0,
                              use_gyro_heading=True, gyro_noise_density=math.radians(0.03),
                              gyro_bias_sigma=math.radians(0.005)),
    )


def kara() -> RobotProfile:
    return RobotProfile(
        name="kara",
        urdf=URDF_DIR / "kara.urdf",
        base_frame="base_footprint",
        # Paper 000: SICK over the frontal 180 deg, 0.5 deg steps, 361 readings, 4 m.
        # SICK LMS 200 datasheet: statistical error 5 mm (1 sigma), systematic +-15 mm;
        # 75 Hz at 1 deg, interlaced to 0.5 deg -> 37.5 Hz; one 0.5 deg sweep of the
        # front half takes half of a 1/75 s mirror revolution.
        lidar=LidarSpec(
            frame_id="laser_link", angle_min=-math.pi / 2, angle_increment=math.radians(0.5),
            beam_count=361, rate_hz=37.5, sweep_fraction=0.25, range_min=0.10, range_max=4.0,
            noise_sigma_near=0.005, noise_near_limit=math.inf, noise_sigma_rel=0.0,
            systematic_error=0.015),
        # KARA has no camera in paper 000; this one is ours, for uniform frames.
        camera=CameraSpec(frame_id="camera_optical_frame", width=640, height=480,
                          horizontal_fov=math.radians(70.0), rate_hz=15.0),
        # Assumed: a research base of that era, 0.5 m/s and 90 deg/s.
        drive=DriveSpec(max_linear=0.5, max_angular=math.pi / 2, max_linear_accel=0.5,
                        max_angular_accel=1.0, wheel_max_torque=20.0),
        # Assumed: 500-line quadrature encoders (2000 counts) behind a 1:20 gearbox,
        # 32-bit counters, odometry at 20 Hz, no gyro.
        odometry=OdometrySpec(ticks_per_revolution=40000.0, encoder_bits=32, rate_hz=20.0,
                              use_gyro_heading=False),
    )


PROFILES = {"kobuki": kobuki, "kara": kara}
LIDAR_OVERRIDES = ("range_max", "rate_hz", "noise_scale", "dropout_prob")


def with_lidar(profile: RobotProfile, **overrides) -> RobotProfile:
    """The profile with its lidar reconfigured, as a driver's parameters would:
    range_max [m, above range_min, at most LIDAR_MAX_RANGE], rate_hz (within LIDAR_RATE_HZ; a
    spinning lidar keeps its sample rate, so its beam count, within LIDAR_BEAMS, and angular
    step follow), noise_scale (multiplies the noise model, at most LIDAR_MAX_NOISE_SCALE),
    dropout_prob."""
    unknown = sorted(set(overrides) - set(LIDAR_OVERRIDES))
    if unknown:
        raise RobotProfileError(f"lidar override {unknown[0]!r}: unknown; allowed: {', '.join(LIDAR_OVERRIDES)}")
    lidar = profile.lidar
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
    out = replace(profile, lidar=replace(lidar, **changes))
    out.lidar.check()
    return out


def _is_number(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def robot_profile(name: str) -> RobotProfile:
    if name not in PROFILES:
        raise RobotProfileError(f"unknown robot {name!r}; known: {', '.join(sorted(PROFILES))}")
    profile = PROFILES[name]()
    if not profile.urdf.is_file():
        raise RobotProfileError(f"{profile.urdf}: URDF of robot {name!r} is missing")
    profile.lidar.check()
    profile.camera.check()
    return profile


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
