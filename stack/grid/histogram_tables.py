"""Precomputed reference tables of the angle-histogram localizers (paper 000 sec. 4).

For every state of the belief grid (a cell centre and a heading) the tables hold what the
laser would see there according to the map, reduced to what the update compares:

* basic (sec. 4.1): the 4 largest local maxima of the reference angle histogram, as
  base-frame bins and lengths;
* SFML (sec. 4.2): the exact lengths of the histogram's four 90-degree parts (pieces
  projected onto the map's wall directions) and the minimum range.

Both are made from the lattice's ray fans, cut into heading blocks and summed over each
heading's scan window (`stack.grid.lattice_fans`), without a Python loop per state or per
beam. A state is the pose of the robot's base: SFML's continuous features are
interpolated bilinearly at the laser's position from the four nearest lattice fans (only
those whose centre is in free space); the basic method's peaks come from the nearest fan.

The basic method's reference fans are low-pass filtered like the observed scan (the filter
rounds corners, which shortens the histogram's lengths; both sides then agree). SFML
compares unfiltered pieces on both sides. `stack.grid.table_cache` keeps the built tables.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from stack.grid.histogram import N_PARTS, QUARTER, fold_heading
from stack.grid.lattice_fans import (FanLayout, ScanGeometry, StateGrid, block_min_ranges, block_sum,
                                     cast_lattice_fans, fan_angles, fan_layout, fan_pieces, fan_pieces_filtered,
                                     laser_shift, window_min, window_sums)
from stack.maps import OccupancyGrid


# ---------------------------------------------------------------------------- the map's wall direction
def _map_direction(vx: np.ndarray, vy: np.ndarray, ok: np.ndarray, n_bins: int) -> float:
    """The map's dominant wall direction modulo 90 degrees, from the fans' pieces."""
    x, y = vx[ok].astype(np.float64), vy[ok].astype(np.float64)
    return fold_heading(np.arctan2(y, x), np.hypot(x, y), n_bins).direction


def _fans_direction(fans: np.ndarray, sg: StateGrid, layout: FanLayout, jump_distance: float) -> float:
    """The map's wall direction modulo 90 deg, from the pieces of every 4th fan each way."""
    vx, vy, ok = fan_pieces(fans[:, ::4, ::4], fan_angles(sg, layout), jump_distance)
    return _map_direction(vx, vy, ok, max(4, int(round(QUARTER / sg.step))))


# ---------------------------------------------------------------------------- SFML table
@dataclass
class SfmlTable:
    """features[k, c] = (L_0, L_1, L_2, L_3, min_range) of base state (heading k, cell c),
    L_w the projected length of the pieces facing map direction alpha + w * 90 deg."""

    features: np.ndarray  # (n_theta, ny * nx, 5) float32
    alpha: float  # the map's wall direction modulo 90 deg [rad]
    build_seconds: float = 0.0

    @property
    def nbytes(self) -> int:
        return int(self.features.nbytes)


def build_sfml_laser_features(ranges: np.ndarray, sg: StateGrid, layout: FanLayout, geo: ScanGeometry,
                              jump_distance: float, part_halfwidth: float, alpha: float) -> np.ndarray:
    """Per laser position (lattice centre) and base heading: (n_theta, 5, ny, nx) float32."""
    angles = fan_angles(sg, layout)
    m = layout.rays_per_block
    out = np.empty((sg.n_theta, N_PARTS + 1, sg.ny, sg.nx), np.float32)
    rows_per_chunk = max(1, int(4e6 // (angles.size * sg.nx)))
    for r0 in range(0, sg.ny, rows_per_chunk):  # chunks of lattice rows, to bound memory
        r1 = min(sg.ny, r0 + rows_per_chunk)
        rng = ranges[:, r0:r1]
        vx, vy, ok = fan_pieces(rng, angles, jump_distance)
        ang = np.arctan2(vy, vx) - np.float32(alpha)
        part = np.mod(np.floor(ang / QUARTER + 0.5), N_PARTS).astype(np.int8)
        # the wrap in complex64 (float32 angles), not stack.core.se2.wrap_angle: the tables were
        # built with these bits, and float32 atan2(sin, cos) differs in the last ones
        off = np.angle(np.exp(1j * (ang - part * np.float32(QUARTER)))).astype(np.float32)
        inside = ok & (np.abs(off) <= part_halfwidth + 1e-6)
        proj = np.hypot(vx, vy) * np.cos(off)
        for w in range(N_PARTS):  # the four parts
            blocks = block_sum(np.where(inside & (part == w), proj, 0).astype(np.float64), m)
            out[:, w, r0:r1] = window_sums(blocks, layout)
        out[:, N_PARTS, r0:r1] = window_min(block_min_ranges(rng, m, geo.range_max), layout)
    return out


def to_base_states_bilinear(laser_feat: np.ndarray, sg: StateGrid, geo: ScanGeometry) -> np.ndarray:
    """(n_theta, F, ny, nx) per laser position -> (n_theta, ny * nx, F) per base state,
    bilinear in the laser's position over the lattice fans whose centre is free. One
    heading slice at a time (the laser's shift is the slice's), so the temporaries are a
    slice's, not the table's."""
    shift = laser_shift(sg, geo)
    n, nf = laser_feat.shape[:2]
    jj, ii = np.meshgrid(np.arange(sg.ny), np.arange(sg.nx), indexing="ij")
    out = np.empty((n, sg.ny * sg.nx, nf), np.float32)
    for k in range(n):
        fx = ii + shift[k, 0]
        fy = jj + shift[k, 1]
        x0, y0 = np.floor(fx), np.floor(fy)
        tx, ty = (fx - x0).astype(np.float32), (fy - y0).astype(np.float32)
        x0, y0 = x0.astype(np.int64), y0.astype(np.int64)
        lf = laser_feat[k]  # (F, ny, nx)
        acc = np.zeros((nf, sg.ny, sg.nx), np.float32)
        wsum = np.zeros((sg.ny, sg.nx), np.float32)
        for ox, oy, wgt in ((0, 0, (1 - tx) * (1 - ty)), (1, 0, tx * (1 - ty)), (0, 1, (1 - tx) * ty),
                            (1, 1, tx * ty)):
            xi = np.clip(x0 + ox, 0, sg.nx - 1)
            yi = np.clip(y0 + oy, 0, sg.ny - 1)
            wgt = wgt * sg.laser_ok[yi, xi]
            acc += wgt[None] * lf[:, yi, xi]
            wsum += wgt
        nearest = lf[:, np.clip(np.rint(fy).astype(np.int64), 0, sg.ny - 1),
                     np.clip(np.rint(fx).astype(np.int64), 0, sg.nx - 1)]
        good = wsum > 1e-6
        feat = np.where(good[None], acc / np.where(good, wsum, 1)[None], nearest)
        out[k] = feat.reshape(nf, -1).T
    return out


def build_sfml_table(grid: OccupancyGrid, sg: StateGrid, geo: ScanGeometry, *, jump_distance: float,
                     part_halfwidth: float, fans: np.ndarray | None = None) -> SfmlTable:
    import time
    t0 = time.perf_counter()
    layout = fan_layout(sg, geo)
    if fans is None:
        fans = cast_lattice_fans(grid, sg, fan_angles(sg, layout), geo.range_max)
    alpha = _fans_direction(fans, sg, layout, jump_distance)
    laser = build_sfml_laser_features(fans, sg, layout, geo, jump_distance, part_halfwidth, alpha)
    del fans  # the largest array of the build: gone before the per-state table is made
    return SfmlTable(to_base_states_bilinear(laser, sg, geo), alpha, time.perf_counter() - t0)


# ---------------------------------------------------------------------------- basic table
@dataclass
class BasicTable:
    """bins[k, c, p] (base-frame histogram bins) and lengths[k, c, p] of the `peaks`
    largest local maxima of the reference histogram of base state (heading k, cell c)."""

    bins: np.ndarray  # (n_theta, ny * nx, peaks) int16
    lengths: np.ndarray  # (n_theta, ny * nx, peaks) float32
    alpha: float = 0.0  # the map's wall direction modulo 90 deg [rad]
    build_seconds: float = 0.0

    @property
    def nbytes(self) -> int:
        return int(self.bins.nbytes + self.lengths.nbytes)


CANDIDATE_BINS = 12  # per fan, the histogram bins with the most length that can hold peaks


def build_basic_laser_peaks(ranges: np.ndarray, sg: StateGrid, layout: FanLayout, jump_distance: float,
                            halfwidth: int, peaks: int, lowpass: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Per laser position and base heading: the `peaks` largest peaks of the reference
    angle histogram, as base-frame bins (n_theta, ny, nx, peaks) and lengths.

    A peak's length is its box sum over +-halfwidth bins (the length 'at that angle',
    tolerant to noise spreading the observed peak); peaks are the bins whose box sum is
    not beaten by a neighbour within halfwidth (non-maximum suppression), ranked by it.
    Missing peaks (a state that sees fewer walls) are filled with the bins 90-degree
    multiples away from the largest, with their (small) box sums: 'no wall expected there'.

    Only each fan's CANDIDATE_BINS bins with the most length (over the whole circle) are
    considered: a window's histogram is the sum of its blocks, so its large peaks are
    among them, and the rest (pieces across corners) is a few centimetres in all."""
    angles = fan_angles(sg, layout)
    m, n = layout.rays_per_block, sg.n_theta
    k_c = min(CANDIDATE_BINS, n)
    flat = ranges.reshape(ranges.shape[0], -1)
    n_cells = flat.shape[1]
    bins_out = np.empty((n, n_cells, peaks), np.int16)
    len_out = np.empty((n, n_cells, peaks), np.float32)
    block = (np.arange(angles.size) // m)[:, None]
    heading = np.arange(n)[:, None, None]
    cells_per_chunk = max(1, int(3e7 // (n * k_c * k_c)))
    for c0 in range(0, n_cells, cells_per_chunk):  # chunks of lattice cells, to bound memory
        c1 = min(n_cells, c0 + cells_per_chunk)
        vx, vy, ok = fan_pieces_filtered(flat[:, c0:c1], angles, jump_distance, lowpass)
        world_bin = np.mod(np.floor(np.arctan2(vy, vx) / sg.step + 0.5), n).astype(np.int64)
        length = np.where(ok, np.hypot(vx, vy), 0).astype(np.float64)
        cand, hist = _candidate_histograms(world_bin, length, block, layout, n, k_c)
        top_bin, top_score, found = _strongest_peaks(hist, cand, n, halfwidth, peaks)
        fill, fill_len = _orthogonal_fill(hist, cand, top_bin, found, n, halfwidth, peaks)
        world_peak = np.where(found, top_bin, fill)
        bins_out[:, c0:c1] = (world_peak - heading) % n  # base frame: world bin - heading
        len_out[:, c0:c1] = np.where(found, top_score, fill_len)
    shape = (n, sg.ny, sg.nx, peaks)
    return bins_out.reshape(shape), len_out.reshape(shape)


def _candidate_histograms(world_bin: np.ndarray, length: np.ndarray, block: np.ndarray, layout: FanLayout,
                          n: int, k_c: int) -> tuple[np.ndarray, np.ndarray]:
    """From the pieces (n_dir, nc) of nc fans (their world bins of n and lengths; `block`,
    (n_dir, 1), the heading block of each piece): each fan's k_c candidate bins, the ones
    with the most length over the whole circle, as world bins (nc, k_c), and the window
    histogram over the candidates of the scan at every base heading (n, nc, k_c) float32."""
    nc = world_bin.shape[1]
    cell = np.arange(nc)[None, :]
    total = np.bincount((cell * n + world_bin).ravel(), weights=length.ravel(), minlength=nc * n).reshape(nc, n)
    cand = np.argpartition(-total, k_c - 1, axis=1)[:, :k_c]  # (nc, K) world bins
    slot_of = np.full((nc, n), k_c, np.int64)
    np.put_along_axis(slot_of, cand, np.arange(k_c)[None, :], axis=1)
    slot = slot_of[cell, world_bin]  # (n_dir, nc); K = not a candidate
    index = ((block * nc + cell) * (k_c + 1) + slot).ravel()
    blocks = np.bincount(index, weights=length.ravel(), minlength=n * nc * (k_c + 1)).reshape(n, nc, k_c + 1)
    return cand, window_sums(blocks[..., :k_c], layout).astype(np.float32)  # (n, nc, K)


def _strongest_peaks(hist: np.ndarray, cand: np.ndarray, n: int, halfwidth: int,
                     peaks: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The `peaks` candidates (world bins, box sums) of each window histogram whose box sum
    over +-halfwidth bins no candidate within halfwidth beats (ties: the earlier candidate
    wins), largest first, and which of them are found (a positive box sum), each
    (n, nc, peaks)."""
    k_c = cand.shape[1]
    gap = np.abs(cand[:, :, None] - cand[:, None, :]) % n
    near = np.minimum(gap, n - gap) <= halfwidth  # (nc, K, K), self included
    boxed = np.einsum("kca,cab->kcb", hist, near.astype(np.float32))
    rank = np.arange(k_c)
    beats = (boxed[..., None, :] > boxed[..., :, None]) | \
        ((boxed[..., None, :] == boxed[..., :, None]) & (rank[None, :] < rank[:, None]))  # [a, b]: b beats a
    beaten = (beats & (near & ~np.eye(k_c, dtype=bool))[None]).any(axis=-1)
    score = np.where(~beaten & (boxed > 1e-6), boxed, -1.0)
    order = np.argsort(-score, axis=-1)[..., :peaks]
    top_score = np.take_along_axis(score, order, axis=-1)
    top_bin = np.take_along_axis(np.broadcast_to(cand[None], score.shape), order, axis=-1)
    return top_bin, top_score, top_score >= 0


def _orthogonal_fill(hist: np.ndarray, cand: np.ndarray, top_bin: np.ndarray, found: np.ndarray, n: int,
                     halfwidth: int, peaks: int) -> tuple[np.ndarray, np.ndarray]:
    """Bins (world) and box sums (n, nc, peaks) for the slots no peak was found for: the
    orthogonal directions of the largest peak not yet covered by a found peak first."""
    ortho = (top_bin[..., :1] + np.rint(np.arange(1, 4) * n / 4.0).astype(np.int64)) % n  # (n, nc, 3)
    gap_o = np.abs(ortho[..., :, None] - top_bin[..., None, :]) % n
    covered = ((np.minimum(gap_o, n - gap_o) <= halfwidth) & found[..., None, :]).any(axis=-1)
    ortho = np.take_along_axis(ortho, np.argsort(covered, axis=-1, kind="stable"), axis=-1)
    n_found = found.sum(axis=-1, keepdims=True)
    pick = np.clip(np.arange(peaks) - n_found, 0, 2)
    fill = np.take_along_axis(ortho, pick, axis=-1)
    gap_f = np.abs(fill[..., :, None] - cand[None, :, None, :]) % n
    fill_len = np.einsum("kcpa,kca->kcp", (np.minimum(gap_f, n - gap_f) <= halfwidth).astype(np.float32), hist)
    return fill, fill_len


def to_base_states_nearest(arrays, sg: StateGrid, geo: ScanGeometry):
    """(n_theta, ny, nx, P) per laser position -> (n_theta, ny * nx, P) per base state,
    from the lattice fan nearest to the laser's position."""
    shift = laser_shift(sg, geo)
    jj, ii = np.meshgrid(np.arange(sg.ny), np.arange(sg.nx), indexing="ij")
    xi = np.clip(np.rint(ii[None] + shift[:, 0, None, None]).astype(np.int64), 0, sg.nx - 1)
    yi = np.clip(np.rint(jj[None] + shift[:, 1, None, None]).astype(np.int64), 0, sg.ny - 1)
    kk = np.arange(sg.n_theta)[:, None, None]
    return [np.ascontiguousarray(a[kk, yi, xi].reshape(sg.n_theta, sg.ny * sg.nx, -1)) for a in arrays]


def build_basic_table(grid: OccupancyGrid, sg: StateGrid, geo: ScanGeometry, *, jump_distance: float,
                      halfwidth: int, peaks: int, lowpass: int = 0, fans: np.ndarray | None = None) -> BasicTable:
    import time
    t0 = time.perf_counter()
    layout = fan_layout(sg, geo)
    if fans is None:
        fans = cast_lattice_fans(grid, sg, fan_angles(sg, layout), geo.range_max)
    alpha = _fans_direction(fans, sg, layout, jump_distance)
    b, L = build_basic_laser_peaks(fans, sg, layout, jump_distance, halfwidth, peaks, lowpass)
    bins, lengths = to_base_states_nearest([b, L], sg, geo)
    return BasicTable(bins, lengths, alpha, time.perf_counter() - t0)
