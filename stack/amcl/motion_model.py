"""The differential-drive odometry motion model (Thrun et al., Probabilistic Robotics, table
5.6), exactly as nav2_amcl's DifferentialMotionModel samples it, vectorised over particles.

The odometry motion between two filter updates (odom-frame poses `old` -> `new`) is split
into a turn `rot1` toward the direction of travel, a straight `trans` and a turn `rot2`.
Each particle gets its own noisy copy of the three, with standard deviations

    sigma_rot1  = sqrt(alpha1 * rot1n^2 + alpha2 * trans^2)
    sigma_trans = sqrt(alpha3 * trans^2 + alpha4 * rot1n^2 + alpha4 * rot2n^2)
    sigma_rot2  = sqrt(alpha1 * rot2n^2 + alpha2 * trans^2)

where rotN_n is the turn's distance from the nearest of 0 and pi (nav2 treats driving
backwards like forwards), and `rot1` is 0 below 1 cm of travel (a turn on the spot has no
meaningful bearing). The alphas are variances per squared motion (nav2's definition: the
alphas enter under the square root).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from stack.core.se2 import odometry_delta, wrap_angle_mod

MIN_TRANS_FOR_BEARING = 0.01  # m; nav2: below it, a turn on the spot, rot1 = 0


@dataclass(frozen=True)
class OdometryMotion:
    rot1: float
    trans: float
    rot2: float
    sigma_rot1: float
    sigma_trans: float
    sigma_rot2: float


@dataclass(frozen=True)
class DifferentialMotionModel:
    alpha1: float = 0.2
    alpha2: float = 0.2
    alpha3: float = 0.2
    alpha4: float = 0.2

    def decompose(self, old, new) -> OdometryMotion:
        """The motion old -> new (odom-frame poses x, y, yaw) as rot1, trans, rot2 and the
        standard deviations of their noise."""
        dx, dy, dyaw = odometry_delta(old, new)
        trans = math.hypot(dx, dy)
        rot1 = 0.0 if trans < MIN_TRANS_FOR_BEARING else wrap_angle_mod(math.atan2(dy, dx) - old[2])
        rot2 = wrap_angle_mod(dyaw - rot1)
        rot1n = min(abs(wrap_angle_mod(rot1)), abs(wrap_angle_mod(rot1 - math.pi)))
        rot2n = min(abs(wrap_angle_mod(rot2)), abs(wrap_angle_mod(rot2 - math.pi)))
        a1, a2, a3, a4 = self.alpha1, self.alpha2, self.alpha3, self.alpha4
        return OdometryMotion(
            rot1, trans, rot2,
            sigma_rot1=math.sqrt(a1 * rot1n ** 2 + a2 * trans ** 2),
            sigma_trans=math.sqrt(a3 * trans ** 2 + a4 * rot1n ** 2 + a4 * rot2n ** 2),
            sigma_rot2=math.sqrt(a1 * rot2n ** 2 + a2 * trans ** 2))

    def sample_motions(self, n: int, old, new, rng: np.random.Generator):
        """(rot1_hat, trans_hat, rot2_hat), each (n,): the noisy motions of n particles."""
        m = self.decompose(old, new)
        noise = rng.standard_normal((3, n))
        rot1 = wrap_angle_mod(m.rot1 - m.sigma_rot1 * noise[0])
        trans = m.trans - m.sigma_trans * noise[1]
        rot2 = wrap_angle_mod(m.rot2 - m.sigma_rot2 * noise[2])
        return rot1, trans, rot2

    def sample(self, particles: np.ndarray, old, new, rng: np.random.Generator) -> np.ndarray:
        """Particles (N, 3) moved by the odometry motion old -> new, each with its own noise.
        Returns a new array; yaws stay wrapped to [-pi, pi)."""
        rot1, trans, rot2 = self.sample_motions(len(particles), old, new, rng)
        heading = particles[:, 2] + rot1
        out = np.empty_like(particles)
        out[:, 0] = particles[:, 0] + trans * np.cos(heading)
        out[:, 1] = particles[:, 1] + trans * np.sin(heading)
        out[:, 2] = wrap_angle_mod(heading + rot2)
        return out
