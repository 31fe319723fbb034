"""Particle clusters as nav2_amcl forms them (`pf_kdtree_cluster`, `pf_cluster_stats`).

Particles are binned as for KLD (0.5 m x 0.5 m x 10 deg); two occupied bins are in the same
cluster when they are neighbours (differ by at most one in each index, the 26-neighbourhood;
here the heading wraps around, nav2's unwrapped headings do not) or are linked through a chain
of such bins. Each cluster's statistics are nav2's: total weight, weighted mean of x and y,
circular mean of yaw (atan2 of the weighted sums of sin and cos), x-y covariance, and the
circular variance -2 log R of the heading (R = length of the weighted mean unit vector).

The connected components are found on the bins, not the particles: the 13 forward
neighbour offsets are looked up among the sorted bin ids, and labels are merged by repeated
hooking and pointer jumping, all in numpy.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np

from stack.amcl.kld import YAW_BINS, Bins, binned

# the 13 offsets (dx, dy, dyaw) of the 26-neighbourhood that come "after" (0, 0, 0)
FORWARD_OFFSETS = [o for o in itertools.product((-1, 0, 1), repeat=3) if o > (0, 0, 0)]
OFFSETS = np.array(FORWARD_OFFSETS, dtype=np.int64)


@dataclass(frozen=True)
class Clusters:
    labels: np.ndarray  # (N,) cluster of each particle, 0 .. count-1 (heaviest first)
    weight: np.ndarray  # (C,) total weight
    mean: np.ndarray  # (C, 3) x, y, yaw
    cov: np.ndarray  # (C, 3, 3): x-y covariance and the circular variance of yaw; no cross terms
    count_particles: np.ndarray  # (C,)

    @property
    def count(self) -> int:
        return len(self.weight)

    def significant(self, min_share: float) -> int:
        """Clusters holding at least `min_share` of the total weight."""
        total = self.weight.sum()
        return int((self.weight >= min_share * total).sum()) if total > 0 else 0


def _linear(keys: np.ndarray, lo: np.ndarray, span: np.ndarray) -> np.ndarray:
    k = keys - lo
    return (k[:, 0] * span[1] + k[:, 1]) * YAW_BINS + k[:, 2]


def bin_components(keys: np.ndarray) -> np.ndarray:
    """Component label (0-based, arbitrary order) of each of the distinct bins `keys` (M, 3)."""
    m = len(keys)
    if m <= 1:
        return np.zeros(m, dtype=np.int64)
    lo = keys.min(axis=0) - 1
    lo[2] = 0
    span = keys.max(axis=0) - lo + 2
    ids = _linear(keys, lo, span)
    order = np.argsort(ids)
    sorted_ids = ids[order]
    # every bin's 13 forward neighbours at once, the heading wrapping around
    nb = keys[:, None, :] + OFFSETS[None, :, :]
    nb[:, :, 2] %= YAW_BINS
    nid = _linear(nb.reshape(-1, 3), lo, span)
    pos = np.minimum(np.searchsorted(sorted_ids, nid), m - 1)
    hit = sorted_ids[pos] == nid
    a = np.repeat(np.arange(m), len(OFFSETS))[hit]
    b = order[pos[hit]]
    parent = np.arange(m)
    while len(a):
        while True:  # pointer jumping: every bin points at its root
            grand = parent[parent]
            if np.array_equal(grand, parent):
                break
            parent = grand
        pa, pb = parent[a], parent[b]
        differ = pa != pb
        if not differ.any():
            break
        a, b, pa, pb = a[differ], b[differ], pa[differ], pb[differ]
        np.minimum.at(parent, np.maximum(pa, pb), np.minimum(pa, pb))  # hook the larger root under the smaller
    while True:
        grand = parent[parent]
        if np.array_equal(grand, parent):
            break
        parent = grand
    root = np.zeros(m, dtype=bool)  # np.unique(parent, return_inverse=True)[1], the roots ranked in id order
    root[parent] = True
    return (np.cumsum(root) - 1)[parent]


def _one_box(keys: np.ndarray) -> bool:
    """Every bin of `keys` (M, 3) within one 2 x 2 x 2 box, the heading wrapping around (bins
    0 and YAW_BINS - 1 are neighbours, as in bin_components: a cloud heading west)."""
    span = np.ptp(keys, axis=0)
    if span[0] > 1 or span[1] > 1:
        return False
    return bool(span[2] <= 1 or ((keys[:, 2] == 0) | (keys[:, 2] == YAW_BINS - 1)).all())


def cluster(particles: np.ndarray, weights: np.ndarray, bins: Bins | None = None) -> Clusters:
    """nav2's clusters of a weighted particle set, heaviest first. `bins`: the set's
    histogram bins when already known (bins that no particle occupies are ignored)."""
    if bins is None:
        bins = binned(particles)
    if len(bins.keys) and _one_box(bins.keys):
        # every bin within one 2 x 2 x 2 box, all neighbours of each other: one cluster (a
        # tracking cloud, most updates), the components not searched for
        label = np.zeros(len(bins.label), dtype=np.int64)
    else:
        occupied = np.bincount(bins.label, minlength=len(bins.keys)) > 0
        if occupied.all():
            label = bin_components(bins.keys)[bins.label]
        else:  # components over the occupied bins only
            compact = np.cumsum(occupied) - 1
            label = bin_components(bins.keys[occupied])[compact[bins.label]]
    c = int(label.max()) + 1 if len(label) else 0
    if c == 1:  # the common case when tracking: plain weighted moments
        label = np.zeros(len(label), dtype=np.int64)
    weight, mean, cov = _moments(particles, weights, label, c)
    counts = np.bincount(label, minlength=c)
    if c == 1:
        return Clusters(label, weight, mean, cov, counts)
    order = np.argsort(-weight, kind="stable")
    rank = np.empty(c, dtype=np.int64)
    rank[order] = np.arange(c)
    return Clusters(rank[label], weight[order], mean[order], cov[order], counts[order])


def set_covariance(particles: np.ndarray, weights: np.ndarray) -> np.ndarray:
    """(3, 3): the whole set's x-y covariance and circular heading variance, what nav2 publishes
    with the heaviest cluster's mean (`publishAmclPose`: set->cov)."""
    return _moments(particles, weights, np.zeros(len(particles), dtype=np.int64), 1)[2][0]


def _moments(particles: np.ndarray, weights: np.ndarray, label: np.ndarray, c: int):
    """Per label 0 .. c-1: total weight (C,), mean (C, 3) and covariance (C, 3, 3), nav2's
    pf_cluster_stats."""
    w = weights.astype(np.float64)
    weight = np.bincount(label, weights=w, minlength=c)
    safe = np.where(weight > 0, weight, 1.0)
    x, y, yaw = particles[:, 0], particles[:, 1], particles[:, 2]
    mx = np.bincount(label, w * x, c) / safe
    my = np.bincount(label, w * y, c) / safe
    mc = np.bincount(label, w * np.cos(yaw), c) / safe
    ms = np.bincount(label, w * np.sin(yaw), c) / safe
    cov = np.zeros((c, 3, 3))
    # centred sums (nav2 uses E[xx] - E[x]^2; the same value without the cancellation)
    dx, dy = (x - mx[0], y - my[0]) if c == 1 else (x - mx[label], y - my[label])
    wdx = w * dx
    cov[:, 0, 0] = np.bincount(label, wdx * dx, c) / safe
    cov[:, 1, 1] = np.bincount(label, w * dy * dy, c) / safe
    cov[:, 0, 1] = cov[:, 1, 0] = np.bincount(label, wdx * dy, c) / safe
    r = np.clip(np.hypot(mc, ms), 1e-300, 1.0)
    cov[:, 2, 2] = -2.0 * np.log(r)
    mean = np.column_stack([mx, my, np.arctan2(ms, mc)])
    return weight, mean, cov
