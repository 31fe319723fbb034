"""The grid belief's prediction touches only what changed (stack/grid/belief.py
`GridBelief.predict`: shifted slices re-summed alone, headings rolled in place, the whole
belief renormalised only when a blur is due, the blurs in place a slice at a time) and
gives the posterior of the version that masked and renormalised every slice after any
change and blurred through copies of the whole belief (both kept here as the oracle,
verbatim), to float64 rounding, with and without heading-dependent validity (a laser
mount offset)."""

from __future__ import annotations


import numpy as np
import pytest

import cv2

from stack.grid.belief import BLUR_MIN_VARIANCE, GridBelief, _blur_heading, _blur_xy, _gaussian_kernel, _noise_kernel
from stack.grid.lattice_fans import build_state_grid
from stack.core.se2 import rotate
from stack.maps import OccupancyGrid


def old_blur_xy(p: np.ndarray, kernel: np.ndarray) -> np.ndarray:
    n, ny, nx = p.shape
    r = len(kernel) // 2
    stacked = np.zeros((n, ny + 2 * r, nx), np.float64)
    stacked[:, r:r + ny] = p
    image = stacked.reshape(n * (ny + 2 * r), nx)
    k = kernel.astype(np.float64)
    out = cv2.sepFilter2D(image, cv2.CV_64F, k, k, borderType=cv2.BORDER_CONSTANT)
    return np.ascontiguousarray(out.reshape(n, ny + 2 * r, nx)[:, r:r + ny])


def old_blur_heading(p: np.ndarray, kernel: np.ndarray) -> np.ndarray:
    n = p.shape[0]
    r = len(kernel) // 2
    image = p.reshape(n, -1)
    wrapped = cv2.copyMakeBorder(image, r, r, 0, 0, cv2.BORDER_WRAP) if r < n else np.concatenate([image] * 3)[n - r:2 * n + r]
    out = cv2.sepFilter2D(wrapped, cv2.CV_64F, np.ones(1), kernel.astype(np.float64), borderType=cv2.BORDER_CONSTANT)
    return np.ascontiguousarray(out[r:r + n]).reshape(p.shape)


class OracleBelief(GridBelief):
    """The prediction before it touched only what changed."""

    def predict(self, dx, dy, dtheta, var_xy, var_theta):
        sg = self.sg
        changed = False
        if dx != 0.0 or dy != 0.0:
            move = np.column_stack(rotate(sg.headings, dx, dy)) / sg.cell
            total = self.residual_xy + move
            whole = np.rint(total).astype(np.int64)
            self.residual_xy = total - whole
            ks = np.flatnonzero(whole.any(axis=1))
            if ks.size:
                self._old_shift_slices(ks, whole[ks])
                changed = True
        self.residual_theta += dtheta / sg.step
        turns = int(np.rint(self.residual_theta))
        if turns:
            self.residual_theta -= turns
            self.p = np.roll(self.p, turns, axis=0)
            self.log_scale = np.roll(self.log_scale, turns)
            self.mass = np.roll(self.mass, turns)
            self.top = np.roll(self.top, turns)
            self._top_exact = np.roll(self._top_exact, turns)
            self.residual_xy = np.roll(self.residual_xy, turns, axis=0)
            changed = True
        self.pending_var_xy += var_xy / sg.cell ** 2
        self.pending_var_theta += var_theta / sg.step ** 2
        if self.pending_var_xy >= BLUR_MIN_VARIANCE:
            self.p = old_blur_xy(self.p, _noise_kernel(self.pending_var_xy))
            self.pending_var_xy = 0.0
            changed = True
        if self.pending_var_theta >= BLUR_MIN_VARIANCE:
            self.materialise()
            self.p = old_blur_heading(self.p, _noise_kernel(self.pending_var_theta))
            self.pending_var_theta = 0.0
            changed = True
        if changed:
            self.p *= self._valid
            self._renormalise_slices(0, sg.n_theta)
            self.normalise()

    def _old_shift_slices(self, ks, shifts):
        sg = self.sg
        for sx, sy in np.unique(shifts, axis=0):
            group = ks[(shifts[:, 0] == sx) & (shifts[:, 1] == sy)]
            moved = np.zeros((group.size, sg.ny, sg.nx))
            dst_x, src_x = slice(max(0, sx), sg.nx + min(0, sx)), slice(max(0, -sx), sg.nx - max(0, sx))
            dst_y, src_y = slice(max(0, sy), sg.ny + min(0, sy)), slice(max(0, -sy), sg.ny - max(0, sy))
            moved[:, dst_y, dst_x] = self.p[group][:, src_y, src_x]
            self.p[group] = moved


def room() -> OccupancyGrid:
    occ = np.zeros((60, 80), bool)
    occ[[0, -1], :] = occ[:, [0, -1]] = True
    occ[20:24, 30:50] = True
    return OccupancyGrid.from_occupied(occ, ~occ, 0.05, (0.0, 0.0, 0.0))


@pytest.mark.parametrize("offset_validity", [False, True])
def test_prediction_gives_the_old_posterior(offset_validity):
    sg = build_state_grid(room(), 0.1, 24)
    rng = np.random.default_rng(3)
    beliefs = [GridBelief(sg), OracleBelief(sg)]
    valid = np.broadcast_to(sg.free[None], (sg.n_theta, sg.ny, sg.nx)).copy()
    if offset_validity:  # a laser ahead of the base: some states are invalid at some headings only
        valid[: sg.n_theta // 2, :, : sg.nx // 3] = False
    start = rng.random((sg.n_theta, sg.ny, sg.nx)) ** 8
    for b in beliefs:
        b.p[:] = start
        b.set_valid(valid)
    # a drive with turns: shifts, rolls both ways, x/y and heading blurs, a peaked update
    steps = [(0.013, 0.0, 0.02)] * 30 + [(0.0, 0.0, -0.3)] * 3 + [(0.06, 0.01, 0.0)] * 10 + [(0.0, 0.0, 1.0)]
    for n, (dx, dy, dth) in enumerate(steps):
        var_xy, var_theta = 0.5 * (dx * dx + dy * dy) + 1e-4 * dth ** 2, 0.05 * dth ** 2
        for b in beliefs:
            b.predict(dx, dy, dth, var_xy, var_theta)
        if n % 7 == 3:  # a measurement in between, the same for both
            factor = np.exp(-rng.random((sg.n_theta, sg.ny * sg.nx)) * 30)
            for b in beliefs:
                b.multiply_range(0, sg.n_theta, factor)
                b.normalise()
        new, old = (b.probability() for b in beliefs)
        assert np.abs(new - old).max() <= 1e-12 * old.max(), n
        assert new.sum() == pytest.approx(1.0, abs=1e-12)
    k, j, i, p = beliefs[0].best()
    k2, j2, i2, p2 = beliefs[1].best()
    assert (k, j, i) == (k2, j2, i2) and p == pytest.approx(p2, rel=1e-12)


def test_rolling_in_place_equals_numpy_roll():
    sg = build_state_grid(room(), 0.1, 12)
    b = GridBelief(sg)
    rng = np.random.default_rng(0)
    for turns in (1, -1, 5, 12, 25, -7):
        b.p[:] = rng.random(b.p.shape)
        want = np.roll(b.p, turns, axis=0)
        b._roll_slices(turns)
        assert np.array_equal(b.p, want), turns


@pytest.mark.parametrize("n", [5, 12, 90])
@pytest.mark.parametrize("kernel", [_noise_kernel(0.3), _gaussian_kernel(0.8), _gaussian_kernel(1.6)])
def test_the_in_place_blurs_give_the_old_blurs(n, kernel):
    p = np.random.default_rng(n).random((n, 23, 31))
    assert np.array_equal(_blur_xy(p.copy(), kernel), old_blur_xy(p, kernel))
    assert np.abs(_blur_heading(p.copy(), kernel) - old_blur_heading(p, kernel)).max() <= 4 * np.finfo(float).eps
