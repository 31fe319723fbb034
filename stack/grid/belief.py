"""The belief of a grid localizer over (heading, y, x), as in paper 000 / Fox's Markov
localization: prediction from odometry, measurement update, normalisation, summary.

Storage: ``p[k, j, i]`` (float64) times ``exp(log_scale[k])`` is the probability of the
state (heading k, cell (i, j)). Each slice's sum (``mass``) and largest entry (``top``, or
an upper bound of it, made exact when the best state is asked for) are kept, so an update
that touches only some heading slices (SFML's reduced states) costs only those slices:
the others are rescaled by one number each (``scale_slices``), and normalisation is a sum
over slices of their stored masses; an update that raises a few states (``multiply_states``,
SFML's states above its likelihood floor) updates the masses and maxima from those alone.
States the robot cannot be in (cell not free, or the laser inside an obstacle at that
heading: ``set_valid``) hold 0. float64, so that the
neighbours of a sharp peak stay representable for the estimate's sub-cell fit.

The estimate (``summary``): the best state, refined inside its cell by the maximum of a
quadratic fitted to the log-probabilities of its 3 x 3 cells (summed over the best
heading and its two neighbours), weighted by (p / p_best)^2; the heading of the best
slice (the localizers replace it by the histogram's finer heading); the covariance of the
significant states plus the grid's own quantisation (cell^2 / 12, step^2 / 12).

Prediction (``predict``) is a convolution on the grid: each heading slice is shifted by
the odometry translation rotated into that heading (whole cells; the remainder is kept
per slice and carried along with it, so slow motion is not lost or smeared), the heading
axis is rolled by whole steps (remainder kept), then the belief is blurred with the
motion noise of nav2's differential model (alpha1..alpha4): a kernel of exactly the
accumulated variance (3 taps while it is small), applied once it reaches
BLUR_MIN_VARIANCE.

Modes (``summary``, counted by `stack.core.modes.count_separated_modes`), the rule behind
``hypotheses``:

1. significant states: probability >= ``mode_fraction`` x that of the best state;
2. their cells, dilated by ``mode_separation`` (cells closer than that belong together),
   form 8-connected xy components;
3. inside each component, the significant headings split into circular runs wherever
   a gap is wider than ``mode_heading_gap``; every run is a candidate mode, and it
   counts when its probability mass is at least ``mode_fraction`` x that of the
   heaviest one (a sliver that merely touches the threshold is not a hypothesis);
4. a component wider than ``mode_max_extent`` (bounding box of its significant cells) is
   a region, not a position: it counts one extra mode, so a spread-out belief never
   reports a single hypothesis.

``hypotheses`` is the number of modes; the runner's "converged" is ``hypotheses == 1``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

from stack.core.modes import ModeRule, count_separated_modes
from stack.core.se2 import rotate, wrap_angle
from stack.grid.lattice_fans import StateGrid

BLUR_MIN_VARIANCE = 0.25  # cells^2 (steps^2): motion noise is applied once its std reaches half a
# cell / heading step (fewer passes over the grid; smaller amounts wait, they are not lost)
SMALL_VARIANCE = 0.5  # up to this variance the blur is the 3-tap kernel of exactly that variance
RESCALE_BELOW = 1e-150  # a slice whose mass sinks below this is rescaled to a maximum of 1
# multiply_states raises states by factors of up to MAX_GAIN; a slice whose maximum rises
# above RESCALE_ABOVE is rescaled to 1. A slice's stored maximum then stays within about
# 1e-155 .. 1e50, so the best slice's scale is at most ~470 (natural log) below any other
# slice's: inside the 575 of TINY, which `materialise` drops slices at.
RESCALE_ABOVE = 1e30
MAX_GAIN = 1e20
TINY = 1e-250  # probabilities below this (relative to the largest) count as zero
MAX_REPORTED_STATES = 2000  # significant states handed out as weighted "particles"


@dataclass(frozen=True)
class BeliefSummary:
    best: tuple[int, int, int]  # (k, j, i)
    best_probability: float
    pose: tuple[float, float, float]  # x, y from the best state's neighbourhood; yaw of the best slice
    covariance: np.ndarray  # 3x3 over x, y, yaw
    hypotheses: int
    states: np.ndarray  # (N, 3) x, y, yaw of the significant states (at most MAX_REPORTED_STATES)
    weights: np.ndarray  # (N,)


def _noise_kernel(variance: float) -> np.ndarray:
    """A symmetric kernel with exactly `variance` (in cells^2): the 3-tap [v/2, 1-v, v/2]
    for small variances (a sampled Gaussian would overstate them), else a Gaussian."""
    if variance <= SMALL_VARIANCE:
        return np.array([variance / 2, 1.0 - variance, variance / 2])
    return _gaussian_kernel(math.sqrt(variance))


def _gaussian_kernel(std: float) -> np.ndarray:
    radius = max(1, int(math.ceil(3.0 * std)))
    x = np.arange(-radius, radius + 1, dtype=np.float64)
    k = np.exp(-0.5 * (x / std) ** 2)
    return k / k.sum()


def _blur_xy(p: np.ndarray, kernel: np.ndarray) -> np.ndarray:
    """Separable blur of every heading slice of p (n, ny, nx), zero outside the grid, in
    place, one slice at a time through one slice of scratch (OpenCV's sepFilter2D with a
    constant zero border): no copy of the whole belief. Returns p."""
    k = kernel.astype(np.float64)
    scratch = np.empty(p.shape[1:], np.float64)
    for s in range(p.shape[0]):
        cv2.sepFilter2D(p[s], cv2.CV_64F, k, k, dst=scratch, borderType=cv2.BORDER_CONSTANT)
        np.copyto(p[s], scratch)
    return p


def _blur_heading(p: np.ndarray, kernel: np.ndarray) -> np.ndarray:
    """Circular blur along the heading axis (axis 0) of p (n, ny, nx), in place, slice by
    slice: out[k] = sum_t kernel[t] p[k + t - r] (indices mod n), with the r + r original
    slices a slice's result still needs kept aside (2 r + 1 slices of scratch, not a
    second belief). Returns p."""
    n = p.shape[0]
    r = len(kernel) // 2
    if 2 * r + 1 > n:  # a kernel wider than the circle: the plain (copying) way
        wrapped = p.reshape(n, -1)[np.arange(-r, n + r) % n]
        out = cv2.sepFilter2D(wrapped, cv2.CV_64F, np.ones(1), kernel.astype(np.float64),
                              borderType=cv2.BORDER_CONSTANT)
        p[:] = out[r:r + n].reshape(p.shape)
        return p
    head = p[:r].copy()  # originals of slices 0..r-1, overwritten before the last slices need them
    window = [p[(k - r) % n].copy() for k in range(2 * r + 1)]  # originals of k - r .. k + r, for k = 0
    acc = np.empty(p.shape[1:], np.float64)
    for k in range(n):
        np.multiply(window[0], kernel[0], out=acc)
        for t in range(1, 2 * r + 1):
            acc += kernel[t] * window[t]
        np.copyto(p[k], acc)
        nxt = k + r + 1  # the original slice entering the window next
        window.pop(0)
        if k + 1 < n:
            window.append(head[nxt - n].copy() if nxt >= n else p[nxt].copy())
    return p


def _peak_offset(values: np.ndarray, centre: int) -> float:
    """Sub-cell position of a peak sampled at cells centre-1, centre, centre+1 (in cells,
    within +-0.5): the vertex of the parabola through the log-probabilities, exact for a
    Gaussian however narrow; the probability-weighted mean where a side is missing or
    empty (underflow, a wall)."""
    v = np.asarray(values, dtype=np.float64)
    if 0 < centre < len(v) - 1 and np.all(v[centre - 1:centre + 2] > 0):
        lm, l0, lp = np.log(v[centre - 1:centre + 2])
        curvature = lm - 2 * l0 + lp
        if curvature < 0:
            return float(np.clip(0.5 * (lm - lp) / curvature, -0.5, 0.5))
    total = v.sum()
    if total <= 0:
        return 0.0
    return float(np.clip(((np.arange(len(v)) - centre) * v).sum() / total, -0.5, 0.5))


_QUAD_OFFSETS = np.array([(u, v) for v in (-1, 0, 1) for u in (-1, 0, 1)], dtype=np.float64)  # row-major 3 x 3
_QUAD_DESIGN = np.column_stack([np.ones(9), _QUAD_OFFSETS[:, 0], _QUAD_OFFSETS[:, 1], _QUAD_OFFSETS[:, 0] ** 2,
                                _QUAD_OFFSETS[:, 0] * _QUAD_OFFSETS[:, 1], _QUAD_OFFSETS[:, 1] ** 2])


FIT_WEIGHT_FLOOR = 1e-2  # weights of the quadratic fit: (p / p_best)^2, at least this^2


def _peak_offset_2d(patch: np.ndarray, ci: int, cj: int) -> tuple[float, float]:
    """Sub-cell peak (du, dv) in cells from a patch of probabilities around the best cell
    (ci, cj): the maximum, over the best cell (+-0.5), of the quadratic fitted to the
    log-probabilities of the 3 x 3 cells by least squares weighted with (p / p_best)^2
    (Guo's weights for fitting a Gaussian in the log domain: a neighbour orders of
    magnitude down says "the peak is not there" without dictating the curvature). The
    2-D fit follows a tilted ridge, which per-axis fits miss. Per axis (`_peak_offset`)
    where the 3 x 3 is incomplete or the fit is not a peak."""
    if patch.shape == (3, 3) and (ci, cj) == (1, 1) and np.all(patch > 0):
        v = patch.ravel() / patch.max()
        w = np.maximum(v, FIT_WEIGHT_FLOOR) ** 2
        coef = np.linalg.lstsq(_QUAD_DESIGN * w[:, None], np.log(v) * w, rcond=None)[0]
        a, b, c, d, e, f = coef
        hess = np.array([[2 * d, e], [e, 2 * f]])
        if d < 0 and f < 0 and np.linalg.det(hess) > 0:
            du, dv = np.linalg.solve(hess, [-b, -c])
            if abs(du) > 0.5 or abs(dv) > 0.5:  # the maximum on the cell's border
                du, dv = _box_max(coef)
            return float(du), float(dv)
    return _peak_offset(patch[cj], ci), _peak_offset(patch[:, ci], cj)


def _box_max(coef) -> tuple[float, float]:
    """Maximum of the concave quadratic a + b u + c v + d u^2 + e u v + f v^2 on the
    border of [-0.5, 0.5]^2 (where its unconstrained vertex lies outside)."""
    a, b, c, d, e, f = coef
    def q(u, v):
        return b * u + c * v + d * u * u + e * u * v + f * v * v

    best = None
    for side in (-0.5, 0.5):
        u = float(np.clip(-(b + e * side) / (2 * d), -0.5, 0.5))  # along v = side
        v = float(np.clip(-(c + e * side) / (2 * f), -0.5, 0.5))  # along u = side
        for cand in ((u, side), (side, v)):
            if best is None or q(*cand) > q(*best):
                best = cand
    return best


class GridBelief:
    def __init__(self, sg: StateGrid):
        self.sg = sg
        # float64: a converged belief's neighbours of the best state stay representable
        # (float32 underflows within a few dozen sharp updates), and the estimate's sub-cell
        # fit needs them
        self.p = np.zeros((sg.n_theta, sg.ny, sg.nx), np.float64)
        self.log_scale = np.full(sg.n_theta, -np.inf)
        self.mass = np.zeros(sg.n_theta)  # sum of p[k] (unscaled)
        self.top = np.zeros(sg.n_theta)  # max of p[k] (unscaled), or an upper bound of it
        self._top_exact = np.zeros(sg.n_theta, dtype=bool)
        self.residual_xy = np.zeros((sg.n_theta, 2))  # motion not yet applied, in cells, per slice
        self.residual_theta = 0.0  # in heading steps
        self.pending_var_xy = 0.0  # cells^2
        self.pending_var_theta = 0.0  # steps^2
        self._free = sg.free
        # states the robot can be in: bool (multiplying by it is multiplying by 1.0 / 0.0, at
        # an eighth of a float64 copy's memory)
        self._valid = np.broadcast_to(self._free[None], self.p.shape)
        self._valid_same = True  # every heading slice has the same valid cells (no laser offset)

    # -------------------------------------------------------------- set-up
    def set_valid(self, valid: np.ndarray) -> None:
        """Restrict the belief to the states in `valid` (n_theta, ny, nx) bool, e.g. those
        whose laser is not inside an obstacle; applied now and after every prediction."""
        self._valid = np.asarray(valid, dtype=bool) & self._free[None]
        self._valid_same = bool((self._valid == self._valid[:1]).all())
        self.p *= self._valid
        if not self.p.any():
            self.p[:] = self._valid
        self._renormalise_all()

    def set_uniform(self) -> None:
        self.p[:] = self._valid
        self._reset_motion()
        self._renormalise_all()

    def set_gaussian(self, x: float, y: float, yaw: float, sx: float, sy: float, syaw: float) -> None:
        sg = self.sg
        gx = np.exp(-0.5 * ((sg.xs - x) / max(sx, 0.5 * sg.cell)) ** 2)
        gy = np.exp(-0.5 * ((sg.ys - y) / max(sy, 0.5 * sg.cell)) ** 2)
        d = wrap_angle(sg.headings - yaw)
        gt = np.exp(-0.5 * (d / max(syaw, 0.5 * sg.step)) ** 2)
        self.p[:] = gt[:, None, None] * gy[None, :, None] * gx[None, None, :] * self._valid
        if not self.p.any():  # the given pose is off the free space: fall back to global
            self.p[:] = self._valid
        self._reset_motion()
        self._renormalise_all()

    def _reset_motion(self) -> None:
        self.residual_xy[:] = 0.0
        self.residual_theta = 0.0
        self.pending_var_xy = self.pending_var_theta = 0.0

    # -------------------------------------------------------------- normalisation
    def _renormalise_slices(self, start: int, stop: int) -> None:
        """Rescale slices start..stop-1 to a maximum of 1, refresh their masses."""
        view = self.p[start:stop]
        top = view.reshape(stop - start, -1).max(axis=1).astype(np.float64)
        alive = top > TINY
        inv = np.where(alive, 1.0 / np.where(alive, top, 1.0), 0.0)
        view *= inv[:, None, None]
        with np.errstate(divide="ignore"):
            self.log_scale[start:stop] = np.where(alive, self.log_scale[start:stop] + np.log(np.where(alive, top, 1)),
                                                  -np.inf)
        view[~alive] = 0.0
        self.top[start:stop] = alive
        self._top_exact[start:stop] = True
        self.mass[start:stop] = view.reshape(stop - start, -1).sum(axis=1, dtype=np.float64)

    def _renormalise_all(self) -> None:
        self.log_scale[:] = 0.0
        self._renormalise_slices(0, self.sg.n_theta)
        self.normalise()

    def normalise(self) -> None:
        """Make the total probability 1 (O(n_theta): uses the stored slice masses)."""
        with np.errstate(divide="ignore"):
            terms = self.log_scale + np.log(self.mass)
        top = terms.max()
        if not np.isfinite(top):  # everything died (cannot happen with a likelihood floor): restart
            self.p[:] = self._valid
            self._renormalise_all()
            return
        self.log_scale -= top + math.log(np.exp(terms - top).sum())

    def scale_slices(self, mask: np.ndarray, log_factor: float) -> None:
        """Multiply the slices in `mask` by exp(log_factor) without touching their cells."""
        self.log_scale[mask] += log_factor

    def multiply_range(self, start: int, stop: int, factor: np.ndarray, log_shift=0.0) -> None:
        """p[start:stop] *= factor * exp(log_shift) (factor: (stop-start, ny*nx), at most 1;
        log_shift: a number or one per slice, applied to the slices' scales, not their
        cells). The slices' masses are refreshed; their maxima are not (``top`` stays an
        upper bound, made exact when the estimate asks, see `best`); a slice is rescaled to
        a maximum of 1 when its mass sinks below RESCALE_BELOW (its maximum is then at
        least RESCALE_BELOW / cells, far from float64's underflow)."""
        view = self.p[start:stop].reshape(stop - start, -1)
        view *= factor
        self.log_scale[start:stop] += log_shift
        self.mass[start:stop] = view.sum(axis=1, dtype=np.float64)
        self._top_exact[start:stop] = False
        low = np.flatnonzero(self.mass[start:stop] < RESCALE_BELOW)
        for k in low + start:  # rare: the few slices that sank that low
            self._renormalise_slices(int(k), int(k) + 1)

    def multiply_states(self, start: int, flat: np.ndarray, factors: np.ndarray) -> None:
        """p[start:].ravel()[flat] *= factors: a few states of slices start, start + 1, ...
        raised by factors from 1 to MAX_GAIN (flat: sorted, no repeats; the others keep
        their values). The slices' masses and maxima are updated from the changed states
        alone (an exact maximum stays exact, a bound stays a bound); a slice whose maximum
        rises above RESCALE_ABOVE is rescaled to a maximum of 1."""
        if flat.size == 0:
            return
        cells = self.p[0].size
        at = start * cells + flat
        view = self.p.reshape(-1)
        old = view.take(at)
        new = old * factors
        view[at] = new
        row = flat // cells
        n = int(row[-1]) + 1
        self.mass[start:start + n] += np.bincount(row, weights=new - old, minlength=n)
        peak = np.zeros(n)
        np.maximum.at(peak, row, new)
        top = self.top[start:start + n]
        np.maximum(top, peak, out=top)
        for k in np.flatnonzero(top > RESCALE_ABOVE) + start:  # rare: every few dozen sharp updates
            self._renormalise_slices(int(k), int(k) + 1)

    def _exact_top(self, ks: np.ndarray) -> None:
        ks = ks[~self._top_exact[ks]]
        if ks.size:
            self.top[ks] = self.p[ks].reshape(ks.size, -1).max(axis=1)
            self._top_exact[ks] = True

    def slice_log_max(self) -> np.ndarray:
        """log of the largest probability in each slice (-inf for an empty one)."""
        with np.errstate(divide="ignore"):
            return self.log_scale + np.log(self.top)

    def materialise(self) -> None:
        """Fold the slice scales into p (before operations that mix slices)."""
        top = self.log_scale.max()
        factor = np.exp(self.log_scale - top)
        factor = np.where(factor > TINY, factor, 0.0)
        self.p *= factor[:, None, None]
        self.log_scale[:] = np.where(factor > 0, top, -np.inf)

    # -------------------------------------------------------------- prediction
    def predict(self, dx: float, dy: float, dtheta: float, var_xy: float, var_theta: float) -> None:
        """Move the belief by the odometry increment (dx, dy [m] in the robot frame at the
        start of the motion, dtheta [rad]) and add motion noise (variances [m^2], [rad^2]).

        Cost: only what changed is touched. A whole-cell shift moves, masks and re-sums
        just the slices that moved; a whole-step turn rolls the slices in place (their
        masses and maxima go with them; the validity mask is applied only when it differs
        between headings); the passes over the whole belief (blur, mask, renormalise)
        happen only when a blur is due."""
        sg = self.sg
        self.pending_var_xy += var_xy / sg.cell ** 2
        self.pending_var_theta += var_theta / sg.step ** 2
        blur_xy = self.pending_var_xy >= BLUR_MIN_VARIANCE
        blur_theta = self.pending_var_theta >= BLUR_MIN_VARIANCE
        # with a blur due, every slice is masked and renormalised after it (mass shifted onto
        # a state the robot cannot be in is blurred before it is dropped, as it always was)
        everything = blur_xy or blur_theta
        changed = False
        if dx != 0.0 or dy != 0.0:
            move = np.column_stack(rotate(sg.headings, dx, dy)) / sg.cell
            total = self.residual_xy + move
            whole = np.rint(total).astype(np.int64)
            self.residual_xy = total - whole
            ks = np.flatnonzero(whole.any(axis=1))
            if ks.size:
                self._shift_slices(ks, whole[ks], refresh=not everything)
                changed = True
        self.residual_theta += dtheta / sg.step
        turns = int(np.rint(self.residual_theta))
        if turns:
            self.residual_theta -= turns
            self._roll_slices(turns)
            self.log_scale = np.roll(self.log_scale, turns)
            self.mass = np.roll(self.mass, turns)
            self.top = np.roll(self.top, turns)
            self._top_exact = np.roll(self._top_exact, turns)
            self.residual_xy = np.roll(self.residual_xy, turns, axis=0)
            everything |= not self._valid_same  # the rolled states meet other headings' validity
            changed = True
        if blur_xy:
            self.p = _blur_xy(self.p, _noise_kernel(self.pending_var_xy))
            self.pending_var_xy = 0.0
        if blur_theta:
            self.materialise()
            self.p = _blur_heading(self.p, _noise_kernel(self.pending_var_theta))
            self.pending_var_theta = 0.0
        if everything:
            self.p *= self._valid
            self._renormalise_slices(0, sg.n_theta)
        if changed or everything:
            self.normalise()

    def _roll_slices(self, turns: int) -> None:
        """p[k] moves to p[(k + turns) mod n], in place (one slice of scratch, not a second
        belief)."""
        n = self.sg.n_theta
        t = turns % n
        if t == 0:
            return
        done = np.zeros(n, dtype=bool)
        spare = np.empty_like(self.p[0])
        for start in range(n):
            if done[start]:
                continue
            np.copyto(spare, self.p[start])  # the slice whose place is taken first
            k = start
            while True:  # p[k] <- p[k - t]: walk backwards along the cycle
                src = (k - t) % n
                done[k] = True
                if src == start:
                    np.copyto(self.p[k], spare)
                    break
                np.copyto(self.p[k], self.p[src])
                k = src

    def _shift_slices(self, ks: np.ndarray, shifts: np.ndarray, refresh: bool = True) -> None:
        """p[k] moved by shifts (dx, dy) whole cells, zero where it comes from off the
        grid, slice by slice in place through one slice of scratch. With `refresh`, the
        moved slices are masked to the valid states and their masses refreshed (they lose
        what left the grid or landed where the robot cannot be; their stored maxima stay
        upper bounds); the others are not touched."""
        sg = self.sg
        scratch = np.empty((sg.ny, sg.nx))
        for k, (sx, sy) in zip(ks.tolist(), shifts.tolist(), strict=True):
            dst_x, src_x = slice(max(0, sx), sg.nx + min(0, sx)), slice(max(0, -sx), sg.nx - max(0, sx))
            dst_y, src_y = slice(max(0, sy), sg.ny + min(0, sy)), slice(max(0, -sy), sg.ny - max(0, sy))
            scratch[dst_y, dst_x] = self.p[k, src_y, src_x]
            out = self.p[k]
            if refresh:
                valid = self._valid[0] if self._valid_same else self._valid[k]
                np.multiply(scratch[dst_y, dst_x], valid[dst_y, dst_x], out=out[dst_y, dst_x])
            else:
                np.copyto(out[dst_y, dst_x], scratch[dst_y, dst_x])
            out[:dst_y.start] = 0.0  # what came from off the grid
            out[dst_y.stop:] = 0.0
            out[:, :dst_x.start] = 0.0
            out[:, dst_x.stop:] = 0.0
            if refresh:
                self.mass[k] = out.sum(dtype=np.float64)
                self._top_exact[k] = False  # a shift and a mask never raise the maximum: still a bound
        if not refresh:
            return
        low = ks[self.mass[ks] < RESCALE_BELOW]
        for k in low:  # rare: a slice that (nearly) left the grid
            self._renormalise_slices(int(k), int(k) + 1)

    # -------------------------------------------------------------- summary
    def best(self) -> tuple[int, int, int, float]:
        """(k, j, i, probability) of the best state. The slices' maxima are made exact in
        the order of their bounds until no bound can beat the best exact one."""
        while True:
            bound = self.slice_log_max()
            k = int(np.argmax(bound))
            if self._top_exact[k]:
                break
            self._exact_top(np.argsort(-bound)[:4])
        flat = int(np.argmax(self.p[k]))
        j, i = divmod(flat, self.sg.nx)
        return k, j, i, float(self.p[k, j, i] * math.exp(self.log_scale[k]))

    def probability(self) -> np.ndarray:
        """The full normalised belief (n_theta, ny, nx) float64 (for tests and tools)."""
        return self.p.astype(np.float64) * np.exp(self.log_scale)[:, None, None]

    def summary(self, rule: ModeRule) -> BeliefSummary:
        sg = self.sg
        k, j, i, p_best = self.best()
        # significant states: only slices whose maximum can reach the threshold
        with np.errstate(divide="ignore"):
            log_thr = math.log(rule.fraction * p_best) if p_best > 0 else -np.inf
        slices = np.flatnonzero(self.slice_log_max() >= log_thr)
        rel = np.exp(log_thr - self.log_scale[slices])
        # slice by slice (no copy of the qualifying slices), in the order np.nonzero gives
        found = [np.nonzero(self.p[k] >= r) for k, r in zip(slices.tolist(), rel.tolist(), strict=True)]
        ks = np.repeat(slices, [len(f[0]) for f in found]).astype(np.intp)
        js = np.concatenate([f[0] for f in found]) if found else np.zeros(0, np.intp)
        is_ = np.concatenate([f[1] for f in found]) if found else np.zeros(0, np.intp)
        weights = self.p[ks, js, is_].astype(np.float64) * np.exp(self.log_scale[ks])
        xs, ys, ths = sg.xs[is_], sg.ys[js], sg.headings[ks]
        hypotheses = count_separated_modes(ks, js, is_, weights, rule, self.p.shape, sg.cell, sg.step)
        # position: probability-weighted mean of the best state's 3 x 3 cells over its heading +-1
        nb_k = (k + np.arange(-1, 2)) % sg.n_theta
        j0, j1, i0, i1 = max(0, j - 1), min(sg.ny, j + 2), max(0, i - 1), min(sg.nx, i + 2)
        patch = (self.p[nb_k, j0:j1, i0:i1].astype(np.float64) * np.exp(self.log_scale[nb_k])[:, None, None]).sum(0)
        du, dv = _peak_offset_2d(patch, i - i0, j - j0)
        px, py = float(sg.xs[i]) + sg.cell * du, float(sg.ys[j]) + sg.cell * dv
        yaw = float(sg.headings[k])
        cov = self._covariance(xs, ys, ths, weights, (px, py, yaw))
        if ks.size > MAX_REPORTED_STATES:
            top = np.argpartition(-weights, MAX_REPORTED_STATES - 1)[:MAX_REPORTED_STATES]
            xs, ys, ths, weights = xs[top], ys[top], ths[top], weights[top]
        states = np.column_stack([xs, ys, wrap_angle(ths)])
        return BeliefSummary((k, j, i), p_best, (px, py, yaw), cov, hypotheses, states, weights)

    def _covariance(self, xs, ys, ths, w, centre) -> np.ndarray:
        sg = self.sg
        total = w.sum()
        cov = np.zeros((3, 3))
        if total > 0:
            d = np.column_stack([xs - centre[0], ys - centre[1], wrap_angle(ths - centre[2])])
            cov = (d * (w / total)[:, None]).T @ d
        cov[0, 0] += sg.cell ** 2 / 12.0  # the grid's own quantisation
        cov[1, 1] += sg.cell ** 2 / 12.0
        cov[2, 2] += sg.step ** 2 / 12.0
        return cov
