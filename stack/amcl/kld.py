"""KLD-sampling: how many particles the next set needs (Fox 2003, nav2's `pf_resample_limit`).

Poses fall into histogram bins of 0.5 m x 0.5 m x 10 deg (nav2's kd-tree leaf size). While
resampling, nav2 draws one particle at a time and stops as soon as the count exceeds

    n(k) = ceil((k - 1) / (2 pf_err) * (1 - 2 / (9 (k - 1)) + sqrt(2 / (9 (k - 1))) * pf_z)^3)

clamped to [min_particles, max_particles], where k is the number of bins the drawn particles
occupy so far. With k <= 1 nav2 returns max_particles (the bound is undefined there), so a
cloud that fits in one bin keeps drawing until it straddles a second bin or hits the cap.
`stop_count` evaluates the same stopping rule at once over a whole candidate sequence.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

BIN_SIZE = (0.5, 0.5, math.radians(10.0))  # nav2 pf_kdtree: x [m], y [m], yaw [rad]
YAW_BINS = int(round(2 * math.pi / BIN_SIZE[2]))  # 36


def bin_keys(particles: np.ndarray) -> np.ndarray:
    """(N, 3) int64 bin indices of poses (x, y, yaw), yaw wrapped to [-pi, pi) first."""
    yaw = (particles[:, 2] + math.pi) % (2 * math.pi)  # [0, 2 pi): bin 0 starts at -pi
    return np.column_stack([np.floor(particles[:, 0] / BIN_SIZE[0]), np.floor(particles[:, 1] / BIN_SIZE[1]),
                            np.minimum(np.floor(yaw / BIN_SIZE[2]), YAW_BINS - 1)]).astype(np.int64)


def encode(keys: np.ndarray) -> np.ndarray:
    """(N,) int64: one number per bin (equal exactly when the bins are equal; |y bin| < 2^19)."""
    return (keys[:, 0] << 40) + ((keys[:, 1] + (1 << 19)) << 8) + keys[:, 2]


def bin_ids(particles: np.ndarray) -> np.ndarray:
    return encode(bin_keys(particles))


@dataclass(frozen=True)
class Bins:
    """The distinct bins of a particle set: `keys` (L, 3) and each particle's bin `label` (N,)."""

    keys: np.ndarray
    label: np.ndarray

    def take(self, index: np.ndarray) -> Bins:
        """The bins of the particle set `particles[index]` (copies keep their bins)."""
        return Bins(self.keys, self.label[index])


def binned(particles: np.ndarray) -> Bins:
    keys = bin_keys(particles)
    first, inverse = first_and_inverse(encode(keys))
    return Bins(keys[first], inverse)


def first_and_inverse(ids: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """np.unique(ids, return_index=True, return_inverse=True)[1:] for a 1-D array, the same
    steps without np.unique's per-call overhead (it runs on every filter update): the first
    index of each distinct id in ascending order of the ids, and each element's rank among them."""
    perm = ids.argsort(kind="mergesort")
    aux = ids[perm]
    new = np.empty(len(ids), dtype=bool)
    new[:1] = True
    np.not_equal(aux[1:], aux[:-1], out=new[1:])
    inverse = np.empty(len(ids), dtype=np.intp)
    inverse[perm] = np.cumsum(new) - 1
    return perm[new], inverse


def kld_limit(k, min_particles: int, max_particles: int, pf_err: float, pf_z: float) -> np.ndarray:
    """nav2's pf_resample_limit for bin counts k (array or scalar)."""
    k = np.asarray(k, dtype=np.float64)
    km1 = np.maximum(k - 1.0, 1.0)
    b = 2.0 / (9.0 * km1)
    x = 1.0 - b + np.sqrt(b) * pf_z
    n = np.ceil(km1 / (2.0 * pf_err) * x ** 3)
    n = np.clip(n, min_particles, max_particles)
    return np.where(k <= 1, max_particles, n).astype(np.int64)


def stop_count(candidate_bins: np.ndarray, min_particles: int, max_particles: int, pf_err: float,
               pf_z: float) -> int:
    """How many of the candidates (drawn in this order) nav2's loop would keep: the first
    count c with c > n(k_c), k_c = distinct bins among the first c; else all of them (at
    most max_particles)."""
    m = min(len(candidate_bins), max_particles)
    bins = candidate_bins[:m]
    _, first = np.unique(bins, return_index=True)
    new_bin = np.zeros(m, dtype=np.int64)
    new_bin[first] = 1
    k = np.cumsum(new_bin)
    count = np.arange(1, m + 1)
    over = np.flatnonzero(count > kld_limit(k, min_particles, max_particles, pf_err, pf_z))
    return int(over[0] + 1) if len(over) else m


def stop_count_labels(labels: np.ndarray, n_bins: int, min_particles: int, max_particles: int, pf_err: float,
                      pf_z: float) -> int:
    """`stop_count` for candidates given as bin labels 0 .. n_bins-1 (no sorting)."""
    m = min(len(labels), max_particles)
    labels = labels[:m]
    first = np.full(n_bins, m, dtype=np.int64)
    np.minimum.at(first, labels, np.arange(m))
    new_bin = np.zeros(m + 1, dtype=np.int64)
    new_bin[first] = 1
    k = np.cumsum(new_bin[:m])
    limits = _limits_up_to(int(k[-1]) if m else 0, min_particles, max_particles, pf_err, pf_z)
    over = np.flatnonzero(np.arange(1, m + 1) > limits[k])
    return int(over[0] + 1) if len(over) else m


@functools.lru_cache(maxsize=256)
def _limits_up_to(k_max: int, min_particles: int, max_particles: int, pf_err: float, pf_z: float) -> np.ndarray:
    """kld_limit for k = 0 .. k_max (read-only), computed once per k_max: every resample asks."""
    limits = kld_limit(np.arange(k_max + 1), min_particles, max_particles, pf_err, pf_z)
    limits.setflags(write=False)
    return limits


def particles_needed(particles: np.ndarray, rng: np.random.Generator, min_particles: int = 500,
                     max_particles: int = 5000, pf_err: float = 0.05, pf_z: float = 0.99) -> int:
    """The particle count KLD-sampling settles on for a set drawn from this cloud (equal
    weights): the stopping rule over the cloud's particles in random order."""
    order = rng.permutation(len(particles))
    return stop_count(bin_ids(particles[order]), min_particles, max_particles, pf_err, pf_z)
