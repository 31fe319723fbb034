"""Wheel odometry as the robot's driver computes it.

The twin reads the wheel joints' angles from physics, quantises them into encoder ticks
(with the counter width of the real board), and integrates the ticks with the driver's
nominal wheel radius and separation, which a `Calibration` can make differ from the
true (URDF) ones. On the Kobuki the heading comes from the integrated yaw gyro, as
kobuki_node does by default. Drift therefore comes from wheel slip under physics,
quantisation, gyro bias and noise, and miscalibration; nothing is added to the truth.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from stack.msgs import (Header, Odometry, Pose, PoseWithCovariance, Time, Twist, TwistWithCovariance, Vector3,
                        positional)
from twin.robots import NominalGeometry, OdometrySpec

# kobuki_node's published covariances: position 0.1 m^2, yaw 0.05 rad^2 with the gyro
# heading (a large value without it), the unobserved axes effectively infinite.
POSE_VARIANCE_XY = 0.1
YAW_VARIANCE_GYRO = 0.05
YAW_VARIANCE_WHEELS = 0.5
UNOBSERVED_VARIANCE = 1e6


@dataclass(frozen=True)
class Calibration:
    """How wrong the driver's nominal geometry is, as fractions of the true values."""

    wheel_radius_error: float = 0.0  # +0.01: driver believes the wheels are 1 % larger
    wheel_separation_error: float = 0.0
    wheel_radius_asymmetry: float = 0.0  # left believed larger than right by this fraction

    def believed(self, true: NominalGeometry) -> tuple[float, float, float]:
        """(left radius, right radius, separation) the driver uses."""
        r = true.wheel_radius * (1.0 + self.wheel_radius_error)
        half = self.wheel_radius_asymmetry / 2.0
        return r * (1.0 + half), r * (1.0 - half), true.wheel_separation * (1.0 + self.wheel_separation_error)


class WheelEncoder:
    """An incremental encoder read as the board's wrapping counter."""

    def __init__(self, ticks_per_revolution: float, bits: int):
        self.ticks_per_radian = ticks_per_revolution / (2.0 * math.pi)
        self.modulus = 1 << bits

    def read(self, wheel_angle: float) -> int:
        return int(math.floor(wheel_angle * self.ticks_per_radian)) % self.modulus

    def difference(self, now: int, before: int) -> int:
        """Signed tick difference across a counter wrap (the driver's unsigned-short trick)."""
        d = (now - before) % self.modulus
        return d - self.modulus if d >= self.modulus // 2 else d


class YawGyro:
    """Integrated z-rate gyro: true rate + residual bias + white noise."""

    NOISE_BLOCK = 1024  # noise values drawn at a time (one sample per physics step)

    def __init__(self, spec: OdometrySpec, rng: np.random.Generator, sample_hz: float):
        self.rng = rng
        self.bias = rng.normal(0.0, spec.gyro_bias_sigma) if spec.gyro_bias_sigma > 0 else 0.0
        self.noise_sigma = spec.gyro_noise_density * math.sqrt(sample_hz)
        self.heading = 0.0
        self._noise: list[float] = []  # the stream's next values, last first

    def sample(self, true_rate: float, dt: float) -> None:
        measured = true_rate + self.bias + (self._next_noise() if self.noise_sigma > 0 else 0.0)
        self.heading += measured * dt

    def _next_noise(self) -> float:
        """rng.normal(0, noise_sigma) of the next sample: drawn in blocks, the same values in the
        same order (the stream is the gyro's own; tests/test_twin_step_speed.py)."""
        if not self._noise:
            self._noise = (self.rng.normal(0.0, self.noise_sigma, self.NOISE_BLOCK)[::-1]).tolist()
        return self._noise.pop()


class DiffDriveOdometry:
    """Integrates encoder ticks (and gyro heading) into an Odometry message."""

    def __init__(self, spec: OdometrySpec, true_geometry: NominalGeometry, calibration: Calibration,
                 frame_id: str = "odom", child_frame_id: str = "base_footprint"):
        self.spec = spec
        self.encoder = WheelEncoder(spec.ticks_per_revolution, spec.encoder_bits)
        self.r_left, self.r_right, self.separation = calibration.believed(true_geometry)
        self.frame_id, self.child_frame_id = frame_id, child_frame_id
        self.x = self.y = self.yaw = 0.0
        self.slip_factor = 1.0  # a scripted slip: the wheels report this many times their motion
        self._last_ticks: tuple[int, int] | None = None
        self._last_stamp: float | None = None
        yaw_var = YAW_VARIANCE_GYRO if spec.use_gyro_heading else YAW_VARIANCE_WHEELS
        self._covariance = np.diag([POSE_VARIANCE_XY, POSE_VARIANCE_XY, UNOBSERVED_VARIANCE,
                                    UNOBSERVED_VARIANCE, UNOBSERVED_VARIANCE, yaw_var]).ravel()

    def update(self, ticks_left: int, ticks_right: int, stamp: float, gyro_heading: float | None) -> Odometry:
        if self._last_ticks is None:
            self._last_ticks, self._last_stamp = (ticks_left, ticks_right), stamp
            self._gyro_zero = gyro_heading if gyro_heading is not None else 0.0
            return self._message(stamp, 0.0, 0.0)
        rad_per_tick = self.slip_factor / self.encoder.ticks_per_radian
        d_left = self.encoder.difference(ticks_left, self._last_ticks[0]) * rad_per_tick * self.r_left
        d_right = self.encoder.difference(ticks_right, self._last_ticks[1]) * rad_per_tick * self.r_right
        ds = (d_left + d_right) / 2.0
        if self.spec.use_gyro_heading and gyro_heading is not None:
            new_yaw = gyro_heading - self._gyro_zero
        else:
            new_yaw = self.yaw + (d_right - d_left) / self.separation
        d_yaw = new_yaw - self.yaw
        mid = self.yaw + d_yaw / 2.0
        self.x += ds * math.cos(mid)
        self.y += ds * math.sin(mid)
        self.yaw = new_yaw
        dt = stamp - self._last_stamp
        self._last_ticks, self._last_stamp = (ticks_left, ticks_right), stamp
        return self._message(stamp, ds / dt if dt > 0 else 0.0, d_yaw / dt if dt > 0 else 0.0)

    def _message(self, stamp: float, v: float, w: float) -> Odometry:
        # the message's objects through stack.msgs.positional: the same objects, in about half the
        # time (tests/test_twin_step_speed.py against the keyword constructors)
        cov = self._covariance
        wrapped = math.atan2(math.sin(self.yaw), math.cos(self.yaw))
        return _odometry(
            _header(Time.from_seconds(stamp), self.frame_id),
            self.child_frame_id,
            _pose_cov(Pose.from_xyyaw(self.x, self.y, wrapped), cov),
            _twist_cov(_twist(_vector3(v, 0.0, 0.0), _vector3(0.0, 0.0, w)), cov.copy()),
        )


_odometry, _header, _pose_cov = positional(Odometry), positional(Header), positional(PoseWithCovariance)
_twist_cov, _twist, _vector3 = positional(TwistWithCovariance), positional(Twist), positional(Vector3)
