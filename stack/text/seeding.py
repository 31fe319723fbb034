"""Text-MCL's particle seeding at a recognised plate (paper 001, sec. 3.4, Algorithm 2 steps 2-3).

The robot stands facing the plate at the measured distance, so its position is near
mu = plate + normal * distance. Particles are drawn uniformly inside an ellipse around
mu, the long axis (about the door width) along the corridor and the short axis (about a
quarter of the corridor width) across it, and weighted by the 2-D Gaussian
P(x, y) = exp(-(along^2 / 2 sigma_along^2 + across^2 / 2 sigma_across^2)) / (2 pi sigma sigma), with
sigma_along > sigma_across because the error along the corridor is the larger (the paper's
sigma_y > sigma_x). Headings face the plate, spread uniformly by +-heading_spread_deg; when
the laser measured how far the robot is turned from the plate's wall (the paper computes the
observation point "based on the LiDar measured distance from the wall and the camera's
relative orientation"), headings are that measurement +-measured_heading_spread_deg. Without
it, 100 particles spread over x, y and +-5 degrees leave too few near the truth, and the
first laser update collapses them onto a pose a heading error away (measured: 0.2 m off).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from stack.amcl.params import MAX_PARTICLES  # Text-MCL's AMCL runs with `particles`
from stack.core.params import NON_NEGATIVE, POSITIVE, Check, param
from stack.core.se2 import wrap_angle
from stack.text.landmark_map import TextLandmark


MAX_CANDIDATES = 100_000  # candidates weighed by one scan (default 5000)


@dataclass(frozen=True)
class SeedingParams:
    particles: int = param(100, doc="particles seeded at a read plate (paper 001)",
                           check=Check(lambda v: 1 <= v <= MAX_PARTICLES,
                                       f"an integer from 1 to {MAX_PARTICLES} (MAX_PARTICLES)"))
    long_axis: float = param(0.90, unit="m", doc="the ellipse's full length along the corridor: about the door "
                             "width", check=POSITIVE)
    short_axis: float = param(0.46, unit="m", doc="the ellipse's full length across: about a quarter of the "
                              "1.85 m corridor", check=POSITIVE)
    sigma_along: float = param(0.20, unit="m", doc="the Gaussian weight's std along the corridor", check=POSITIVE)
    sigma_across: float = param(0.10, unit="m", doc="the Gaussian weight's std across (< sigma_along, as the "
                                "paper has sigma_x < sigma_y)", check=POSITIVE)
    heading_spread_deg: float = param(5.0, unit="deg", doc="headings facing the plate +-this, when the laser did "
                                      "not measure the angle", check=NON_NEGATIVE)
    measured_heading_spread_deg: float = param(1.0, unit="deg", doc="headings +-this around the laser-measured "
                                               "heading", check=NON_NEGATIVE)
    # Candidates drawn in the ellipse and weighed by the laser scan at the plate before the
    # `particles` are resampled from them; 0 = paper 001 as written (the particles drawn
    # directly). See TextMcl._seed for why.
    laser_candidates: int = param(5000, doc="candidates weighed by the scan at the plate (0: paper 001 as written)",
                                  check=Check(lambda v: 0 <= v <= MAX_CANDIDATES,
                                              f"an integer from 0 to {MAX_CANDIDATES} (MAX_CANDIDATES)"))


def observation_point(landmark: TextLandmark, distance: float) -> tuple[float, float, float]:
    """Where the robot stands (x, y) and which way it faces when it reads `landmark` from
    `distance` metres away."""
    nx, ny = math.cos(landmark.yaw), math.sin(landmark.yaw)
    facing = math.atan2(-ny, -nx)
    return landmark.x + nx * distance, landmark.y + ny * distance, facing


def seed_particles(landmark: TextLandmark, distance: float, params: SeedingParams,
                   rng: np.random.Generator, turned_from_wall: float | None = None,
                   count: int | None = None) -> tuple[np.ndarray, np.ndarray]:
    """(count, 3) poses uniform in the ellipse (default count: params.particles) and their
    normalised Gaussian weights. `turned_from_wall`: the robot's heading minus the heading
    that faces the plate's wall square on [rad], when the laser measured it."""
    mx, my, facing = observation_point(landmark, distance)
    spread = params.heading_spread_deg
    if turned_from_wall is not None:
        facing, spread = facing + turned_from_wall, params.measured_heading_spread_deg
    n = params.particles if count is None else count
    radius = np.sqrt(rng.random(n))  # uniform over the disc, then stretched to the ellipse
    angle = rng.uniform(0.0, 2 * math.pi, n)
    along = radius * np.cos(angle) * params.long_axis / 2
    across = radius * np.sin(angle) * params.short_axis / 2
    ax, ay = -math.sin(landmark.yaw), math.cos(landmark.yaw)  # along the wall the plate is on
    nx, ny = math.cos(landmark.yaw), math.sin(landmark.yaw)
    x = mx + along * ax + across * nx
    y = my + along * ay + across * ny
    yaw = facing + np.radians(rng.uniform(-spread, spread, n))
    weights = np.exp(-(along ** 2 / (2 * params.sigma_along ** 2) + across ** 2 / (2 * params.sigma_across ** 2)))
    weights /= weights.sum()
    return np.column_stack([x, y, wrap_angle(yaw)]), weights
