"""Low-variance (systematic) resampling and the KLD-sized resampler (nav2's
`resample_interval` is `stack.core.update_policy.EveryN`).

Low-variance resampling (Probabilistic Robotics, table 4.4): one random offset r in
[0, 1/n) and the n equally spaced pointers r + i/n walk the cumulative weights, so a
particle with weight w gets floor(n w) or ceil(n w) copies, never a random number of them.

nav2 itself draws its particles one by one (multinomial), because that combines simply
with KLD's one-at-a-time stopping rule. Here KLD's count is found first (`stop_count` over a
shuffled low-variance candidate sequence, in `AdaptiveResampler`), and the set is then
drawn with the low-variance sampler at exactly that size.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from stack.amcl import kld
from stack.amcl.recovery import AugmentedMcl, FreeSpaceSampler


def low_variance_indices(weights: np.ndarray, n: int, rng: np.random.Generator,
                         cumulative: np.ndarray | None = None) -> np.ndarray:
    """(n,) indices into `weights` (any non-negative, not all zero), drawn low-variance.
    `cumulative`: np.cumsum(weights, dtype=np.float64) when already at hand."""
    if cumulative is None:
        cumulative = np.cumsum(weights, dtype=np.float64)
    total = cumulative[-1]
    pointers = (rng.random() + np.arange(n)) * (total / n)
    idx = np.searchsorted(cumulative, pointers, side="right")
    return np.minimum(idx, len(weights) - 1)


@dataclass
class AdaptiveResampler:
    """KLD-sized low-variance resampling with augmented-MCL random particles."""

    min_particles: int
    max_particles: int
    pf_err: float
    pf_z: float
    recovery: AugmentedMcl
    free_space: FreeSpaceSampler
    last_random: int = field(default=0)  # random particles injected by the last resample
    last_bins: kld.Bins | None = field(default=None)

    def resample(self, particles: np.ndarray, weights: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """The new particle set (equal weights) drawn from the weighted set. Afterwards
        `last_bins` holds the new set's histogram bins (for the clusters)."""
        m = self.max_particles
        w_diff = self.recovery.w_diff()
        bins = kld.binned(particles)
        # nav2's loop, all at once: each draw is a random pose with probability w_diff, else a
        # copy of a weighted particle; it stops when the count passes KLD's bound for the bins so far
        cumulative = np.cumsum(weights, dtype=np.float64)
        copies = rng.permutation(low_variance_indices(weights, m, rng, cumulative))
        labels = bins.label[copies]
        n_bins = len(bins.keys)
        randoms = np.zeros((0, 3))
        is_random = rng.random(m) < w_diff if w_diff > 0 else None
        if is_random is not None and is_random.any():
            randoms = self.free_space.sample(int(is_random.sum()), rng)
            extra = kld.binned(randoms)
            labels = labels.copy()
            labels[is_random] = n_bins + extra.label  # new bins (a random pose's bin may repeat an old one:
            n_bins += len(extra.keys)                 # counted twice, a slight overcount of k)
        n = kld.stop_count_labels(labels, n_bins, self.min_particles, self.max_particles, self.pf_err, self.pf_z)
        n_random = int(is_random[:n].sum()) if is_random is not None else 0
        index = low_variance_indices(weights, n - n_random, rng, cumulative)
        self.last_random = n_random
        if w_diff > 0:
            self.recovery.reset()  # nav2: "to avoid spiraling off into complete randomness"
        if n_random:
            self.last_bins = None
            return np.vstack([particles[index], randoms[:n_random]])
        self.last_bins = bins.take(index)
        return particles[index]
