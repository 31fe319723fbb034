"""The grid methods' mode counting (stack/core/modes.py) on small hand-made grids: the
connectivity (26 / 8 neighbours), the heading axis wrapping, and both methods' rules."""

from __future__ import annotations

import math

import numpy as np

from stack.core.modes import (BinnedModeRule, ModeRule, count_binned_modes, count_separated_modes,
                              label_periodic)


def test_components_touch_diagonally_and_across_the_wrapped_axis():
    mask = np.zeros((4, 3, 4), dtype=bool)
    mask[0, 0, 0] = mask[1, 1, 1] = True  # diagonal neighbours in adjacent layers: one component
    mask[3, 1, 1] = True  # the last layer touches the first: the same component
    mask[1, 2, 3] = True  # two columns from (1, 1, 1): a component of its own
    labels, count = label_periodic(mask, axis=0)
    assert count == 2
    assert labels[0, 0, 0] == labels[1, 1, 1] == labels[3, 1, 1] != labels[1, 2, 3]
    assert (labels > 0).sum() == 4 and set(np.unique(labels)) == {0, 1, 2}
    unwrapped = np.zeros((4, 3, 4), dtype=bool)
    unwrapped[0, 0, 0] = unwrapped[2, 0, 0] = True  # layers 0 and 2 do not touch
    assert label_periodic(unwrapped, axis=0)[1] == 2
    ring = np.zeros((3, 6), dtype=bool)
    ring[1, 0] = ring[2, 5] = True  # 2-D, the column axis wrapping: diagonal across the seam
    assert label_periodic(ring, axis=1)[1] == 1 and label_periodic(ring, axis=0)[1] == 2


def binned_rule(max_std=0.5):
    return BinnedModeRule(threshold=0.01, cells_per_bin=5.0, steps_per_bin=3, min_mass=0.05, max_std=max_std,
                          max_heading_std=math.radians(30.0))


def test_markov_modes_are_bins_joined_across_the_heading_seam():
    n, ny, nx = 90, 20, 30  # 4 degree headings, 10 cm cells: bins of 0.5 m x 12 degrees
    xs, ys, headings = 0.05 + 0.1 * np.arange(nx), 0.05 + 0.1 * np.arange(ny), np.arange(n) * (2 * math.pi / n)
    bel = np.zeros((n, ny, nx), np.float32)
    bel[0, 5, 5] = bel[89, 5, 5] = 0.25  # one pose either side of 0 degrees: one mode
    bel[45, 15, 25] = 0.5  # another pose 2 m away, heading 180 degrees
    assert count_binned_modes(bel, binned_rule(), xs, ys, headings) == 2
    bel[45, 15, 25] = 0.001  # below min_mass: not a mode
    assert count_binned_modes(bel / bel.sum(), binned_rule(), xs, ys, headings) == 1
    uniform = np.full((n, ny, nx), 1.0 / (n * ny * nx), np.float32)
    assert count_binned_modes(uniform, binned_rule(), xs, ys, headings) == 0  # a region, not a pose


def separated(ks, js, is_, weights=None, extent=0.6, n=90):
    ks, js, is_ = (np.asarray(v) for v in (ks, js, is_))
    w = np.ones(ks.size) if weights is None else np.asarray(weights, dtype=float)
    rule = ModeRule(fraction=0.1, separation=0.3, heading_gap=math.radians(12.0), max_extent=extent)
    return count_separated_modes(ks, js, is_, w, rule, (n, 20, 20), 0.1, 2 * math.pi / n)


def test_histogram_modes_are_heading_runs_in_dilated_xy_components():
    assert separated([], [], []) == 0
    assert separated([0, 1, 89], [5, 5, 5], [5, 5, 5]) == 1  # headings 356..4 degrees: one run across 0
    assert separated([0, 45], [5, 5], [5, 5]) == 2  # the same cell, opposite headings
    assert separated([0, 0], [5, 6], [5, 6]) == 1  # diagonal cells: one component
    assert separated([0, 0], [5, 5], [5, 7]) == 1  # two cells apart: joined by the dilation (0.3 m)
    assert separated([0, 0], [5, 5], [5, 15]) == 2  # a metre apart
    assert separated([0, 0], [5, 5], [5, 15], weights=[1.0, 0.05]) == 1  # a sliver is not a mode
    assert separated([0, 0, 0], [5, 5, 5], [2, 4, 6], extent=0.3) == 2  # wider than max_extent: +1
