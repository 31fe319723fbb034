"""How many pose hypotheses a grid belief holds: the mode counting of the grid methods, on
scipy's connected components (AMCL keeps nav2's particle clusters, `stack.amcl.clusters`).

A belief is (heading, y, x); the heading axis is circular, so components wrap around it.

* `count_binned_modes` (full grid Markov, `stack.grid.markov`): the significant states
  (>= `threshold` x the best state's probability) fall into bins of
  `cells_per_bin` x `cells_per_bin` cells x `steps_per_bin` headings (nav2's kd-tree bins);
  occupied bins that touch, 26-connected with the heading bins wrapping, form one
  component; a component with at least `min_mass` of the probability is a mode; while a
  mode is wider than `max_std` (m, sqrt of the summed x and y variances) or
  `max_heading_std` (rad, circular std) the belief is an unresolved region and the count
  is 0.
* `count_separated_modes` (the angle-histogram belief, `stack.grid.belief`): the
  significant states' cells, dilated by half of `separation` (a disc), form 8-connected
  xy components; inside each, the headings form circular runs joined across gaps of at
  most `heading_gap`; a run is a mode when its mass is at least `fraction` x the heaviest
  run's; a component wider than `max_extent` adds one mode (a region, not a position).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np
from scipy import ndimage
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components


def label_periodic(mask: np.ndarray, axis: int = 0) -> tuple[np.ndarray, int]:
    """Connected components of a bool array, every cell touching its 3^d - 1 neighbours
    (26 in 3-D, 8 in 2-D), `axis` wrapping around (its last layer touches its first).
    Returns labels (0 outside the mask, else 1..count) and count."""
    labels, count = ndimage.label(mask, structure=np.ones((3,) * mask.ndim, dtype=bool))
    n = mask.shape[axis]
    if count == 0 or n < 3:  # one or two layers: the wrap adds no neighbour
        return labels, count
    last, first = np.take(labels, -1, axis=axis), np.take(labels, 0, axis=axis)
    a, b = [], []
    for shift in np.ndindex(*(3,) * first.ndim):  # the 3^(d-1) cells of the first layer next to each cell
        src, dst = [], []
        for s, size in zip(shift, first.shape, strict=True):
            d = s - 1
            src.append(slice(max(0, -d), size - max(0, d)))
            dst.append(slice(max(0, d), size - max(0, -d)))
        la, lb = last[tuple(src)], first[tuple(dst)]
        both = (la > 0) & (lb > 0)
        a.append(la[both])
        b.append(lb[both])
    a, b = np.concatenate(a), np.concatenate(b)
    if a.size == 0:
        return labels, count
    graph = coo_matrix((np.ones(a.size), (a, b)), shape=(count + 1, count + 1))
    merged, component = connected_components(graph, directed=False)
    # background (0) is its own component; renumber the others 1..k in order of appearance
    _, dense = np.unique(component[1:], return_inverse=True)
    lookup = np.concatenate([[0], dense.ravel() + 1])
    return lookup[labels], int(dense.max()) + 1


@dataclass(frozen=True)
class BinnedModeRule:
    threshold: float  # significant states: >= this x the best state's probability
    cells_per_bin: float
    steps_per_bin: int
    min_mass: float  # a component holding at least this share of the probability is a mode
    max_std: float  # m
    max_heading_std: float  # rad


def count_binned_modes(bel: np.ndarray, rule: BinnedModeRule, xs: np.ndarray, ys: np.ndarray,
                       headings: np.ndarray) -> int:
    """Full grid Markov's hypotheses of belief `bel` (n_headings, ny, nx) with cell centres
    `xs`, `ys` and `headings` (module docstring)."""
    n, ny, nx = bel.shape
    flat = np.flatnonzero(bel >= np.float32(rule.threshold) * bel.max())
    wgt = bel.ravel()[flat].astype(np.float64)
    hh, rem = np.divmod(flat, ny * nx)
    jj, ii = np.divmod(rem, nx)
    bi = (ii / rule.cells_per_bin).astype(np.int64)
    bj = (jj / rule.cells_per_bin).astype(np.int64)
    bh = hh // rule.steps_per_bin
    occupied = np.zeros((-(-n // rule.steps_per_bin), int(bj.max()) + 1, int(bi.max()) + 1), dtype=bool)
    occupied[bh, bj, bi] = True
    labels, count = label_periodic(occupied, axis=0)
    comp = labels[bh, bj, bi] - 1
    m = np.bincount(comp, wgt, count)
    modes = np.flatnonzero(m >= rule.min_mass * float(bel.sum(dtype=np.float64)))
    if modes.size == 0:
        return 0

    def mean(v):
        return np.bincount(comp, wgt * v, count)[modes] / m[modes]

    x, y = xs[ii], ys[jj]
    var = mean(x * x) - mean(x) ** 2 + mean(y * y) - mean(y) ** 2
    resultant = np.hypot(mean(np.cos(headings)[hh]), mean(np.sin(headings)[hh]))
    heading_std = np.sqrt(-2.0 * np.log(np.clip(resultant, 1e-12, 1.0)))
    spread = (np.sqrt(np.maximum(var, 0.0)) > rule.max_std) | (heading_std > rule.max_heading_std)
    return 0 if spread.any() else int(modes.size)


@dataclass(frozen=True)
class ModeRule:
    fraction: float  # relative to the best state's probability
    separation: float  # m
    heading_gap: float  # rad
    max_extent: float  # m


def count_separated_modes(ks: np.ndarray, js: np.ndarray, is_: np.ndarray, weights: np.ndarray,
                          rule: ModeRule, shape: tuple[int, int, int], cell: float, step: float) -> int:
    """The angle-histogram belief's hypotheses from its significant states (heading,
    row, column indices and probabilities) on a grid of `shape` (n_theta, ny, nx) with
    cells of `cell` m and headings of `step` rad (module docstring)."""
    n, ny, nx = shape
    if ks.size == 0:
        return 0
    img = np.zeros((ny, nx), np.uint8)
    img[js, is_] = 1
    radius = int(math.floor(rule.separation / cell / 2.0))
    if radius > 0:
        img = cv2.dilate(img, cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * radius + 1, 2 * radius + 1)))
    labels, count = ndimage.label(img, structure=np.ones((3, 3), dtype=bool))
    lab = labels[js, is_].astype(np.int64)
    mode = _heading_runs(lab, ks, n, max(1, int(math.floor(rule.heading_gap / step))))
    mass = np.bincount(mode, weights=weights)
    kept = mass >= rule.fraction * mass.max()
    # a component wider than max_extent (bounding box of its significant cells) is a
    # region, not a position: one extra mode
    big = np.zeros(count + 1, dtype=bool)
    for axis_vals in (is_, js):
        lo = np.full(count + 1, np.iinfo(np.int64).max)
        hi = np.full(count + 1, -1)
        np.minimum.at(lo, lab, axis_vals)
        np.maximum.at(hi, lab, axis_vals)
        big |= (hi - lo + 1) * cell > rule.max_extent + 1e-9
    mode_lab = np.zeros(mass.size, np.int64)
    mode_lab[mode] = lab
    return int(kept.sum() + big[np.unique(mode_lab[kept])].sum())


def _heading_runs(lab: np.ndarray, ks: np.ndarray, n: int, gap_bins: int) -> np.ndarray:
    """The run of each state: its component's occupied headings (of n, circular) joined
    where consecutive ones are at most `gap_bins` apart, across 0 / 360 degrees too."""
    code_of_state = lab * n + ks
    code = np.unique(code_of_state)  # sorted by component, then heading
    lab_u, k_u = code // n, code % n
    same = lab_u[1:] == lab_u[:-1]
    close = same & (np.diff(k_u) <= gap_bins)
    a, b = [np.flatnonzero(close)], [np.flatnonzero(close) + 1]
    first = np.flatnonzero(np.concatenate([[True], ~same]))
    last = np.concatenate([first[1:] - 1, [code.size - 1]])
    wrap = (last != first) & (k_u[first] + n - k_u[last] <= gap_bins)
    a.append(first[wrap])
    b.append(last[wrap])
    a, b = np.concatenate(a), np.concatenate(b)
    graph = coo_matrix((np.ones(a.size), (a, b)), shape=(code.size, code.size))
    _, run = connected_components(graph, directed=False)
    return run[np.searchsorted(code, code_of_state)]
