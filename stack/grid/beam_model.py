"""Full grid Markov's beam model (`stack.grid.markov`): which beams of a scan it uses, and the
mixture of hit, short, max and random (nav2's components, normalised; a max reading is
also explained by the hit component's mass beyond range_max), tabulated per beam over the
expected-range codes of the table."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from stack.msgs import LaserScan

LOG_FLOOR = 1e-30  # p below this is taken as this in the beam model's log (z weights of 0)


@dataclass(frozen=True)
class UsableBeams:
    """The beams of a scan the update uses: relative angles, ranges, max-reading flags."""

    index: np.ndarray  # (B,) beam indices in the scan
    ranges: np.ndarray  # (B,) float64; range_max for max readings
    is_max: np.ndarray  # (B,) bool


def usable_beams(scan: LaserScan, max_beams: int | None) -> UsableBeams:
    """REP 117: NaN, -inf and finite readings below range_min are ignored; +inf and finite
    readings >= range_max are max readings. ``max_beams`` picks that many beams evenly
    over the whole scan first (as nav2 does), then drops the unusable ones."""
    r = np.asarray(scan.ranges, dtype=np.float64)
    n = r.size
    idx = np.arange(n)
    if max_beams is not None and max_beams < n:
        idx = np.unique(np.round(np.linspace(0, n - 1, max_beams)).astype(np.int64)) if max_beams > 1 \
            else np.array([0], dtype=np.int64)
    z = r[idx]
    is_max = (z == np.inf) | (np.isfinite(z) & (z >= scan.range_max))
    ok = is_max | (np.isfinite(z) & (z >= scan.range_min))
    z = np.where(is_max, scan.range_max, z)
    return UsableBeams(idx[ok], z[ok], is_max[ok])


def beam_log_table(code_ranges: np.ndarray, beams: UsableBeams, range_max: float, p) -> np.ndarray:
    """(B, Q) float32: log p(z_b | expected range `code_ranges[q]`) of the mixture, with the
    beam_* parameters of `p` (inf in `code_ranges`: no hit within range_max)."""
    r = code_ranges[None, :]  # (1, Q); inf = no hit within range_max
    z = beams.ranges[:, None]
    is_max = beams.is_max[:, None]
    sig = p["beam_sigma_hit"]
    with np.errstate(invalid="ignore", over="ignore", divide="ignore"):
        hit = np.where(np.isfinite(r), np.exp(-0.5 * ((z - r) / sig) ** 2) / (sig * math.sqrt(2 * math.pi)), 0.0)
        erfc = np.vectorize(math.erfc, otypes=[float])
        hit_beyond = np.where(np.isfinite(r), 0.5 * erfc((range_max - np.minimum(r, range_max)) / (sig * math.sqrt(2))),
                              1.0)
        lam = p["beam_lambda_short"]
        r_short = np.minimum(r, range_max)
        norm = -np.expm1(-lam * r_short)
        short = np.where((z < r_short) & (norm > 0), lam * np.exp(-lam * z) / np.where(norm > 0, norm, 1.0), 0.0)
    pz = np.where(is_max,
                  p["beam_z_hit"] * hit_beyond + p["beam_z_max"],
                  p["beam_z_hit"] * hit + p["beam_z_short"] * short + p["beam_z_rand"] / range_max)
    return np.log(np.maximum(pz, LOG_FLOOR)).astype(np.float32)
