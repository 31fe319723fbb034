"""A LaserScan turned into the beams nav2_amcl scores, in the base frame.

nav2 (`AmclNode::updateFilter`): the usable range limits are the scan's, narrowed by
`laser_max_range` / `laser_min_range` when those are > 0; a reading at or below the
minimum becomes `range_max` ("amcl doesn't have a concept of min range"); bearings are the
scan's angles turned into the base frame. The sensor models then take every `step`-th
beam (see `beam_indices`) and each skips what it cannot use.

The laser's mounting (`base_to_laser`) stands in for nav2's TF lookup. With `scan_deskew`
(not nav2) each beam is placed where the laser was when that beam was measured, from the
odometry, relative to the base at the scan's reference time; nav2 treats the whole scan as
taken at its stamp.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from stack.core.se2 import transform_point
from stack.msgs import LaserScan


@dataclass(frozen=True)
class ScanBeams:
    """The selected beams of one scan. Beam b starts at `origins[b]` (x, y in the base
    frame at the reference time) and points along `directions[b]` (rad, same frame);
    `ranges[b]` follows nav2's mapping (<= range_min -> range_max; +inf, NaN kept)."""

    ranges: np.ndarray  # (B,)
    directions: np.ndarray  # (B,)
    origins: np.ndarray  # (B, 2)
    range_max: float
    same_origin: bool  # every beam from the same point (no deskew): the sensor models take a faster path

    def endpoints(self, usable: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(x, y) of the usable beams' end points in the base frame."""
        r, d = self.ranges[usable], self.directions[usable]
        return self.origins[usable, 0] + r * np.cos(d), self.origins[usable, 1] + r * np.sin(d)


def beam_indices(count: int, max_beams: int, model: str) -> np.ndarray:
    """The beams nav2's sensor model reads: every `step`-th from the first, with
    step = (count - 1) // (max_beams - 1) for likelihood_field and beam (so 800 beams at
    max_beams 60 give 62), and ceil(count / max_beams) for likelihood_field_prob."""
    if model == "likelihood_field_prob":
        step = math.ceil(count / max_beams)
    else:
        step = (count - 1) // (max_beams - 1)
    return np.arange(0, count, max(step, 1))


def range_limits(scan: LaserScan, laser_max_range: float, laser_min_range: float) -> tuple[float, float]:
    range_max = min(scan.range_max, laser_max_range) if laser_max_range > 0 else scan.range_max
    range_min = max(scan.range_min, laser_min_range) if laser_min_range > 0 else scan.range_min
    return float(range_max), float(range_min)


def scan_beams(scan: LaserScan, indices: np.ndarray, base_to_laser, range_max: float, range_min: float,
               beam_offsets: np.ndarray | None = None) -> ScanBeams:
    """The beams `indices` of `scan`. `beam_offsets` (B, 3): the base's pose at each beam's
    time relative to the reference time (deskew), or None (nav2: the scan is one instant)."""
    raw = np.asarray(scan.ranges)[indices].astype(np.float64)
    ranges = np.where(raw <= range_min, range_max, raw)  # NaN compares false and stays NaN
    lx, ly, lyaw = base_to_laser
    angles = scan.angle_min + scan.angle_increment * indices.astype(np.float64) + lyaw
    if beam_offsets is None:
        origins = np.broadcast_to(np.array([lx, ly]), (len(indices), 2))
        return ScanBeams(ranges, angles, origins, range_max, same_origin=True)
    origins = np.column_stack(transform_point(beam_offsets, lx, ly))
    return ScanBeams(ranges, angles + beam_offsets[:, 2], origins, range_max, same_origin=False)
