"""Angle-histogram maths of paper 000 (sec. 3 and 4.2), for one observed laser scan.

The scan is remodelled as the directions and lengths of the vector differences between
consecutive scan points (Weiss et al.'s angle histogram, paper 000 sec. 3.1):

1. REP 117 clean-up: beams that are NaN, -inf (too close), +inf (no return) or at or
   beyond ``range_max`` are left out; max-range beams would draw an arc that says
   nothing about the walls (paper sec. 3.1).
2. Points in the laser frame; consecutive kept beams are *linked* when they are
   neighbours in the scan (no dropped beam between them) and their points are at most
   ``jump_distance`` apart (otherwise the pair spans an occlusion edge, not a surface).
   Linked points form runs.
3. Low-pass filtering: each point is replaced by the mean of the points within
   ``half_window`` beams of it in its run (the window shrinks symmetrically at a run's
   ends, so the end points stay where they are and lengths are not shortened).
4. Pieces: the difference vectors of consecutive filtered points in a run. Their
   directions (laser frame, plus the laser's mounting yaw = base frame) and lengths make
   the histogram, weighted by length.

The filter also rounds the corners where two walls meet inside one run, shortening both
walls' histogram lengths by a few centimetres. SFML's exact part lengths therefore
project the pieces between the *unfiltered* points (``Pieces.raw_vectors``): projection
onto the fitted line already cancels the noise (paper sec. 4.2, 1), and the reference
fans (noise free, unfiltered) then measure the same thing.

The functions are plain numpy over arrays of points / pieces, so the reference tables
(`stack.grid.histogram_tables`) and the tests feed them synthetic data directly.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from stack.core.se2 import wrap_angle
from stack.msgs import LaserScan

QUARTER = math.pi / 2  # orthogonal buildings: the histogram repeats every 90 degrees
N_PARTS = 4  # four 90-degree parts of the SFML histogram (paper fig. 8)


@dataclass(frozen=True)
class Pieces:
    """The remodelled scan: difference vectors of consecutive filtered points."""

    vectors: np.ndarray  # (N, 2) base-frame difference vectors of the filtered points [m]
    min_range: float  # smallest kept range [m] (range_max when no beam was kept)
    kept_beams: int  # beams left after the REP 117 clean-up
    raw_vectors: np.ndarray | None = None  # (N, 2) the same pieces between the unfiltered points

    @property
    def lengths(self) -> np.ndarray:
        return np.hypot(self.vectors[:, 0], self.vectors[:, 1])

    @property
    def directions(self) -> np.ndarray:
        """Directions in [0, 2 pi)."""
        return np.mod(np.arctan2(self.vectors[:, 1], self.vectors[:, 0]), 2 * math.pi)


def valid_beams(ranges: np.ndarray, range_min: float, range_max: float) -> np.ndarray:
    """Mask of beams with a real return: finite, >= range_min and < range_max (REP 117:
    +inf no return, -inf too close, NaN invalid; a driver that reports range_max for
    'no return' is treated the same way)."""
    r = np.asarray(ranges, dtype=np.float64)
    with np.errstate(invalid="ignore"):
        return np.isfinite(r) & (r >= range_min) & (r < range_max)


def pieces_from_points(points: np.ndarray, neighbours: np.ndarray, jump_distance: float,
                       half_window: int, *, with_raw: bool = False):
    """Difference vectors (M, 2) of consecutive low-pass-filtered points (and, with_raw,
    also those of the unfiltered points, for the same M linked pairs).

    points: (N, 2) in scan order; neighbours: (N-1,) bool, True where point i+1 directly
    follows point i in the scan (no dropped beam between). A pair is linked when it is
    neighbours and at most jump_distance apart; see the module docstring for the filter.
    """
    pts = np.asarray(points, dtype=np.float64)
    n = len(pts)
    if n < 2:
        return (np.zeros((0, 2)), np.zeros((0, 2))) if with_raw else np.zeros((0, 2))
    gaps = np.hypot(*(pts[1:] - pts[:-1]).T)
    link = np.asarray(neighbours, dtype=bool) & (gaps <= jump_distance)
    # run boundaries: first and last index of each point's run
    starts = np.concatenate([[True], ~link])  # point i starts a run
    run_id = np.cumsum(starts) - 1
    first_of_run = np.flatnonzero(starts)
    last_of_run = np.concatenate([first_of_run[1:] - 1, [n - 1]])
    idx = np.arange(n)
    reach = np.minimum(np.minimum(idx - first_of_run[run_id], last_of_run[run_id] - idx), half_window)
    lo, hi = idx - reach, idx + reach
    csum = np.concatenate([np.zeros((1, 2)), np.cumsum(pts, axis=0)])
    filtered = (csum[hi + 1] - csum[lo]) / (hi - lo + 1)[:, None]
    pieces = (filtered[1:] - filtered[:-1])[link]
    return (pieces, (pts[1:] - pts[:-1])[link]) if with_raw else pieces


def scan_pieces(scan: LaserScan, *, jump_distance: float, half_window: int,
                laser_pose: tuple[float, float, float] = (0.0, 0.0, 0.0)) -> Pieces:
    """The remodelled scan (module docstring, steps 1-4) with vectors in the base frame
    (rotated by the laser's mounting yaw; a translation does not change differences)."""
    ranges = np.asarray(scan.ranges, dtype=np.float64)
    keep = valid_beams(ranges, scan.range_min, scan.range_max)
    index = np.flatnonzero(keep)
    r = ranges[index]
    phi = scan.angle_min + scan.angle_increment * index + laser_pose[2]
    points = np.column_stack([r * np.cos(phi), r * np.sin(phi)])
    vectors, raw = pieces_from_points(points, np.diff(index) == 1, jump_distance, half_window, with_raw=True)
    min_range = float(r.min()) if r.size else float(scan.range_max)
    return Pieces(vectors, min_range, int(index.size), raw)


def angle_histogram(directions: np.ndarray, lengths: np.ndarray, n_bins: int) -> np.ndarray:
    """Length-weighted histogram over direction; bin b is centred on b * 360/n_bins deg."""
    width = 2 * math.pi / n_bins
    bins = np.mod(np.floor(np.asarray(directions) / width + 0.5).astype(np.int64), n_bins)
    return np.bincount(bins, weights=np.asarray(lengths, dtype=np.float64), minlength=n_bins)


def box_sum(hist: np.ndarray, half_width: int) -> np.ndarray:
    """Circular sum over bins b-half_width .. b+half_width along the last axis: the
    length 'at an angle' tolerant to noise spreading a peak over neighbouring bins."""
    if half_width <= 0:
        return np.asarray(hist, dtype=np.float64)
    h = np.asarray(hist, dtype=np.float64)
    n = h.shape[-1]
    ext = np.concatenate([h[..., n - half_width:], h, h[..., :half_width]], axis=-1)
    c = np.concatenate([np.zeros(h.shape[:-1] + (1,)), np.cumsum(ext, axis=-1)], axis=-1)
    return c[..., 2 * half_width + 1:] - c[..., :n]


def folded_histogram(directions: np.ndarray, lengths: np.ndarray, n_bins: int) -> np.ndarray:
    """The histogram folded modulo 90 degrees (paper fig. 8-c/d): the four parts of an
    orthogonal building's histogram summed onto one; bin b is centred on b * 90/n_bins."""
    return angle_histogram(np.mod(directions, QUARTER) * 4.0, lengths, n_bins)


@dataclass(frozen=True)
class FoldedHeading:
    direction: float  # dominant wall direction in the base frame, modulo 90 deg, in [-45, 45) deg [rad]
    peak_bin: int  # the folded histogram's maximum (bins of 90/n_bins degrees)
    strength: float  # length [m] of the pieces that voted for it (0: nothing seen)


def fold_heading(directions: np.ndarray, lengths: np.ndarray, n_bins: int) -> FoldedHeading:
    """Dominant wall direction modulo 90 degrees: the maximum of the folded histogram
    (bins of 90/n_bins degrees), refined to the length-weighted mean direction of the
    pieces within one bin of it (on the 4x circle, so walls of all four parts agree):
    the direction of the line fitted through the dominant parts."""
    d = np.asarray(directions, dtype=np.float64)
    w = np.asarray(lengths, dtype=np.float64)
    if d.size == 0 or not np.any(w > 0):
        return FoldedHeading(0.0, 0, 0.0)
    hist = folded_histogram(d, w, n_bins)
    # a peak straddling two bins: smooth over +-1 bin (circular) before taking the maximum
    peak = int(np.argmax(box_sum(hist, 1)))
    centre = peak * (2 * math.pi / n_bins)  # on the 4x circle
    quad = np.mod(d, QUARTER) * 4.0
    off = wrap_angle(quad - centre)
    near = np.abs(off) <= 1.5 * (2 * math.pi / n_bins)
    z = np.sum(w[near] * np.exp(1j * quad[near]))
    direction = float(np.angle(z) / 4.0) if abs(z) > 0 else centre / 4.0
    direction = (direction + QUARTER / 2) % QUARTER - QUARTER / 2
    return FoldedHeading(direction, peak, float(w[near].sum()))


def part_lengths(vectors: np.ndarray, direction: float, half_width: float = QUARTER / 2) -> np.ndarray:
    """SFML's exact lengths of the four 90-degree parts (paper sec. 4.2, 1): each piece is
    assigned to the part whose direction (direction + j * 90 deg, j = 0..3) is nearest and
    within half_width, and contributes its projection onto that direction,
    l_i * cos(theta_i - a_j). Returns (4,) lengths [m]."""
    v = np.asarray(vectors, dtype=np.float64).reshape(-1, 2)
    out = np.zeros(N_PARTS)
    if v.size == 0:
        return out
    ang = np.arctan2(v[:, 1], v[:, 0]) - direction
    part = np.mod(np.floor(ang / QUARTER + 0.5).astype(np.int64), N_PARTS)
    off = wrap_angle(ang - part * QUARTER)
    axis = direction + part * QUARTER
    proj = v[:, 0] * np.cos(axis) + v[:, 1] * np.sin(axis)
    inside = np.abs(off) <= half_width + 1e-12
    return np.bincount(part[inside], weights=proj[inside], minlength=N_PARTS)
