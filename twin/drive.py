"""From a (v, omega) command to wheel-joint velocity targets, as the base's firmware does.

The command is clipped to the robot's speed limits, then slewed toward at the robot's
acceleration limits (the velocity smoother every real base runs), then split into wheel
speeds with the driver's nominal radius and separation. PyBullet's motors then chase
those speeds against physics; the robot is never placed by hand.
"""

from __future__ import annotations

from dataclasses import dataclass

from twin.robots import DriveSpec, NominalGeometry


@dataclass
class DiffDriveController:
    drive: DriveSpec
    nominal: NominalGeometry
    v: float = 0.0  # smoothed command actually sent to the wheels
    w: float = 0.0

    def wheel_speeds(self, v_cmd: float, w_cmd: float, dt: float) -> tuple[float, float]:
        """Advance the smoother by dt and return (left, right) wheel speeds in rad/s."""
        d = self.drive
        # each min(max(x, lo), hi) written out as the builtins decide it (max keeps x unless
        # lo > x, min keeps that unless hi < it; -(a * dt) is (-a) * dt): the same floats,
        # without eight calls a step
        lo, hi = -d.max_linear, d.max_linear
        v_cmd = lo if lo > v_cmd else v_cmd
        v_cmd = hi if hi < v_cmd else v_cmd
        lo, hi = -d.max_angular, d.max_angular
        w_cmd = lo if lo > w_cmd else w_cmd
        w_cmd = hi if hi < w_cmd else w_cmd
        hi = d.max_linear_accel * dt
        dv = v_cmd - self.v
        dv = -hi if -hi > dv else dv
        self.v += hi if hi < dv else dv
        hi = d.max_angular_accel * dt
        dw = w_cmd - self.w
        dw = -hi if -hi > dw else dw
        self.w += hi if hi < dw else dw
        half_track = self.nominal.wheel_separation / 2.0
        r = self.nominal.wheel_radius
        return (self.v - self.w * half_track) / r, (self.v + self.w * half_track) / r

    def stop(self) -> None:
        self.v = self.w = 0.0
