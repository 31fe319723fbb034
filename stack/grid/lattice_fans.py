"""The geometry the angle-histogram reference tables (`stack.grid.histogram_tables`) are
made from: the belief lattice, the ray fans cast from its cell centres, their cutting into
heading blocks and scan windows, and the laser's mounting offset. No Python loop per state
or per beam:

1. **Fans.** From every cell centre of the lattice, rays over the full circle at the
   scan's angular step (the heading step divided into whole rays) are cast in the map
   (the same model as `stack.maps.cast_rays`: the range is where the ray enters the first
   occupied map cell). All lattice centres sit at the same fractional position inside
   their map pixel, so the sequence of map cells a ray in a given direction crosses is
   the same for every centre, shifted: it is traced once per direction (a *stencil*),
   and a ray's first hit is then read for all centres at once from strided views of
   the occupancy table (``cast_lattice_fans``, about 10x faster than general casting).
2. **Blocks.** The fan is cut into blocks of one heading step; each block's pieces
   (differences of consecutive ray end points, linked as for the observed scan: both
   returns present and at most ``jump_distance`` apart, ``fan_pieces``) are summed into
   per-block features, and the block's smallest range is kept (``block_min_ranges``).
3. **Windows.** The scan seen at heading k covers a fixed run of blocks; its features are
   differences of prefix sums over the blocks (``window_sums``) and a sliding minimum
   (``window_min``), for all headings.
4. **Laser offset.** A state is the pose of the robot's base; its laser sits at
   ``R(theta) (laser_x, laser_y)`` from the cell centre (``laser_shift``), a shift that is
   the same for every cell of a heading slice.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from stack.core.se2 import rotate
from stack.maps import OccupancyGrid
from stack.maps.occupancy_grid import OCCUPIED

ORIGIN_NUDGE = (1.0e-4, 2.3e-4)  # fan origins sit this far (map pixels, x and y) off the pixel
# corner, so no ray runs along a grid line or through pixel corners (decided by rounding)
FREE_FRACTION = 1.0  # a state cell is free when (at least) this share of its map pixels is


class TableConfigError(ValueError):
    """A grid or scan geometry the tables cannot be built for; the message says why."""


# ---------------------------------------------------------------------------- the lattice
@dataclass(frozen=True)
class StateGrid:
    """The belief lattice: nx x ny cells of `cell` m, n_theta headings k * 360/n_theta.

    Cell (i, j) spans [x0 + i cell, x0 + (i+1) cell) x [y0 + j cell, ...); it covers map
    pixels i0 + f i .. i0 + f i + f - 1 (f = cell / map resolution, an integer)."""

    x0: float
    y0: float
    cell: float
    nx: int
    ny: int
    n_theta: int
    f: int
    i0: int
    j0: int
    free: np.ndarray  # (ny, nx) bool: the robot's centre may be in the cell
    laser_ok: np.ndarray  # (ny, nx) bool: a laser at the cell centre is not inside an obstacle

    @property
    def step(self) -> float:
        return 2 * math.pi / self.n_theta

    @property
    def headings(self) -> np.ndarray:
        return np.arange(self.n_theta) * self.step

    @property
    def xs(self) -> np.ndarray:
        return self.x0 + (np.arange(self.nx) + 0.5) * self.cell

    @property
    def ys(self) -> np.ndarray:
        return self.y0 + (np.arange(self.ny) + 0.5) * self.cell

    def key(self) -> tuple:
        return (round(self.x0, 9), round(self.y0, 9), round(self.cell, 9), self.nx, self.ny, self.n_theta)


# States (cells x headings) a grid method may hold: its belief and per-update likelihoods are
# float32 arrays of this size (80 MB each at the cap). Paper 000's corridor, 250 x 70 cells of
# 10 cm x 90 headings: 1.6 M.
MAX_GRID_STATES = 20_000_000


def check_state_count(grid: OccupancyGrid, cell_size: float, n_theta: int) -> None:
    """Raise TableConfigError when a lattice of `cell_size` over the map's extent, times
    `n_theta` headings, is beyond MAX_GRID_STATES (checked before anything is allocated)."""
    nx = grid.width * grid.resolution / cell_size
    ny = grid.height * grid.resolution / cell_size
    states = nx * ny * n_theta
    if states > MAX_GRID_STATES:
        raise TableConfigError(f"{nx:.0f} x {ny:.0f} cells of {cell_size:g} m x {n_theta} headings = "
                               f"{states / 1e6:.1f} M states; at most {MAX_GRID_STATES / 1e6:g} M (MAX_GRID_STATES): "
                               "use larger cells or a larger heading step")


def build_state_grid(grid: OccupancyGrid, cell_size: float, n_theta: int) -> StateGrid:
    """The lattice over the bounding box of the map's free space, aligned with the map's
    pixels, and with the world axes (cell edges on multiples of cell_size) where the map
    allows it."""
    res = grid.resolution
    ratio = cell_size / res
    f = int(round(ratio))
    if f < 1 or abs(ratio - f) > 1e-6:
        raise TableConfigError(f"cell_size {cell_size} m must be a whole multiple of the map resolution {res} m")
    free_px = grid.free_mask
    if not free_px.any():
        raise TableConfigError("the map has no free cell to localize in")
    cols = np.flatnonzero(free_px.any(axis=0))
    rows = np.flatnonzero(free_px.any(axis=1))
    ox, oy = grid.origin[0], grid.origin[1]

    def axis(lo_px: int, hi_px: int, o: float) -> tuple[int, int, float]:
        lo = o + lo_px * res
        aligned = math.floor(lo / cell_size + 1e-9) * cell_size
        start = (aligned - o) / res
        p0 = int(round(start)) if abs(start - round(start)) < 1e-6 else f * (lo_px // f)
        n = int(math.ceil((hi_px + 1 - p0) / f - 1e-9))
        return p0, n, o + p0 * res

    i0, nx, x0 = axis(int(cols[0]), int(cols[-1]), ox)
    j0, ny, y0 = axis(int(rows[0]), int(rows[-1]), oy)
    free_frac = _block_mean(free_px, i0, j0, f, nx, ny)
    occ = grid.occupied_mask
    centre = f // 2  # the pixel holding the (nudged) cell centre
    ci = i0 + f * np.arange(nx) + centre
    cj = j0 + f * np.arange(ny) + centre
    inside_i = (ci >= 0) & (ci < grid.width)
    inside_j = (cj >= 0) & (cj < grid.height)
    laser_ok = np.zeros((ny, nx), dtype=bool)
    sub = ~occ[np.clip(cj, 0, grid.height - 1)][:, np.clip(ci, 0, grid.width - 1)]
    laser_ok[:] = sub & inside_j[:, None] & inside_i[None, :]
    return StateGrid(x0, y0, cell_size, nx, ny, n_theta, f, i0, j0, free_frac >= FREE_FRACTION, laser_ok)


def _block_mean(mask: np.ndarray, i0: int, j0: int, f: int, nx: int, ny: int) -> np.ndarray:
    """Mean of `mask` over each lattice cell's f x f pixels (pixels off the map count 0)."""
    h, w = mask.shape
    padded = np.zeros((ny * f, nx * f), dtype=np.float32)
    rj0, ri0 = max(0, j0), max(0, i0)
    rj1, ri1 = min(h, j0 + ny * f), min(w, i0 + nx * f)
    if rj1 > rj0 and ri1 > ri0:
        padded[rj0 - j0:rj1 - j0, ri0 - i0:ri1 - i0] = mask[rj0:rj1, ri0:ri1]
    return padded.reshape(ny, f, nx, f).mean(axis=(1, 3))


# ---------------------------------------------------------------------------- fans
def _stencils(frac_x: float, frac_y: float, angles: np.ndarray, max_range: float, res: float):
    """For rays from (frac_x, frac_y) inside pixel (0, 0) (pixel units): per direction the
    pixels entered in order, as offsets (di, dj), and the distance t [m] at which each is
    entered (inf beyond max_range). A vectorised Amanatides-Woo traversal over directions."""
    n = angles.size
    dx, dy = np.cos(angles), np.sin(angles)
    steps = int(math.ceil(2.0 * max_range / res)) + 3
    di = np.zeros((n, steps), np.int32)
    dj = np.zeros((n, steps), np.int32)
    t = np.full((n, steps), np.inf)
    with np.errstate(divide="ignore"):
        rdx = np.where(dx != 0, res / np.abs(dx), np.inf)
        rdy = np.where(dy != 0, res / np.abs(dy), np.inf)
    tx = np.where(dx > 0, (1 - frac_x) * rdx, np.where(dx < 0, frac_x * rdx, np.inf))
    ty = np.where(dy > 0, (1 - frac_y) * rdy, np.where(dy < 0, frac_y * rdy, np.inf))
    sx = np.where(dx > 0, 1, -1).astype(np.int32)
    sy = np.where(dy > 0, 1, -1).astype(np.int32)
    ci = np.zeros(n, np.int32)
    cj = np.zeros(n, np.int32)
    tc = np.zeros(n)
    for s in range(steps):  # one traversal step for all directions at once
        di[:, s], dj[:, s], t[:, s] = ci, cj, tc
        along_x = tx < ty
        tc = np.minimum(tx, ty)
        ci = ci + np.where(along_x, sx, 0)
        cj = cj + np.where(along_x, 0, sy)
        tx = np.where(along_x, tx + rdx, tx)
        ty = np.where(along_x, ty, ty + rdy)
    t[t > max_range] = np.inf
    return di, dj, t


def cast_lattice_fans(grid: OccupancyGrid, sg: StateGrid, angles: np.ndarray, max_range: float) -> np.ndarray:
    """Ranges (n_dir, ny, nx) float32 of rays at world angles `angles` from every lattice
    cell centre (nudged by ORIGIN_NUDGE pixels), inf where nothing is hit within
    max_range, 0 from a centre inside an occupied pixel. Agrees with `cast_rays` from the
    same origins (tests/test_angle_histogram.py)."""
    res = grid.resolution
    fx, fy = ((sg.f / 2.0 + nu) % 1.0 for nu in ORIGIN_NUDGE)
    base = sg.f // 2  # pixel of the (nudged) centre inside its cell
    di, dj, t = _stencils(fx, fy, np.asarray(angles, dtype=np.float64), max_range, res)
    reach = np.isfinite(t)
    n_steps = int(reach.sum(axis=1).max())
    di, dj, t = di[:, :n_steps], dj[:, :n_steps], t[:, :n_steps]
    pad = int(max(np.abs(di).max(), np.abs(dj).max())) + 1
    h, w = grid.height, grid.width
    # occupancy table covering every pixel a stencil can reach from the lattice
    top = pad + max(0, -(sg.j0 + base))
    left = pad + max(0, -(sg.i0 + base))
    th = top + max(h, sg.j0 + base + sg.f * sg.ny) + pad
    tw = left + max(w, sg.i0 + base + sg.f * sg.nx) + pad
    table = np.zeros((th, tw), dtype=bool)
    table[top:top + h, left:left + w] = grid.data >= OCCUPIED
    t_ext = np.concatenate([t, np.full((t.shape[0], 1), np.inf)], axis=1).astype(np.float32)
    out = np.empty((angles.size, sg.ny, sg.nx), np.float32)
    first = np.empty((sg.ny, sg.nx), np.int32)
    f, ny, nx = sg.f, sg.ny, sg.nx
    r_base, c_base = top + sg.j0 + base, left + sg.i0 + base
    for d in range(angles.size):  # per direction: all lattice centres at once
        first.fill(n_steps)
        for s in np.flatnonzero(np.isfinite(t[d]))[::-1]:  # nearest hit is written last
            r0, c0 = r_base + dj[d, s], c_base + di[d, s]
            first[table[r0:r0 + f * ny:f, c0:c0 + f * nx:f]] = s
        out[d] = t_ext[d][first]
    return out


def fan_origins(sg: StateGrid, grid: OccupancyGrid) -> tuple[np.ndarray, np.ndarray]:
    """World coordinates (xs (nx,), ys (ny,)) of the (nudged) fan origins."""
    res = grid.resolution
    ox, oy = ((sg.f / 2.0 + nu) * res for nu in ORIGIN_NUDGE)
    return (grid.origin[0] + (sg.i0 + sg.f * np.arange(sg.nx)) * res + ox,
            grid.origin[1] + (sg.j0 + sg.f * np.arange(sg.ny)) * res + oy)


# ---------------------------------------------------------------------------- scan geometry
@dataclass(frozen=True)
class ScanGeometry:
    """What the tables need to know about the laser: its beams and its mounting."""

    angle_min: float
    angle_increment: float
    beams: int
    range_max: float
    laser_x: float = 0.0
    laser_y: float = 0.0
    laser_yaw: float = 0.0

    @property
    def fov(self) -> float:
        return (self.beams - 1) * self.angle_increment

    def key(self) -> tuple:
        return tuple(round(v, 9) for v in (self.angle_min, self.angle_increment, self.beams, self.range_max,
                                           self.laser_x, self.laser_y, self.laser_yaw))


@dataclass(frozen=True)
class FanLayout:
    """How a fan is cut into heading blocks and which blocks a scan at heading k sees."""

    rays_per_block: int  # m: rays per heading step
    phi0: float  # world angle of fan ray 0 [rad]
    block_offset: int  # the scan at base heading k starts at block k + block_offset
    window_blocks: int  # blocks the scan covers


def fan_layout(sg: StateGrid, geo: ScanGeometry) -> FanLayout:
    step = sg.step
    m = max(1, int(round(step / geo.angle_increment)))
    first = geo.laser_yaw + geo.angle_min  # angle of the first beam at base heading 0
    phi0 = first - step * math.floor(first / step + 1e-9)
    offset = int(round((first - phi0) / step))
    blocks = min(sg.n_theta, max(1, int(round(geo.fov / step))))
    return FanLayout(m, phi0, offset, blocks)


def fan_angles(sg: StateGrid, layout: FanLayout) -> np.ndarray:
    n = sg.n_theta * layout.rays_per_block
    return layout.phi0 + np.arange(n) * (sg.step / layout.rays_per_block)


# ---------------------------------------------------------------------------- fan pieces
def fan_pieces(ranges: np.ndarray, angles: np.ndarray, jump_distance: float):
    """Difference vectors between consecutive fan rays (circular): vx, vy and a validity
    mask, each (n_dir, ...) float32/bool; piece s joins ray s and ray s+1."""
    shape = (-1,) + (1,) * (ranges.ndim - 1)
    c = np.cos(angles).astype(np.float32).reshape(shape)
    s = np.sin(angles).astype(np.float32).reshape(shape)
    finite = np.isfinite(ranges) & (ranges > 0)
    r = np.where(finite, ranges, 0).astype(np.float32)
    px, py = r * c, r * s
    vx = np.roll(px, -1, axis=0) - px
    vy = np.roll(py, -1, axis=0) - py
    ok = finite & np.roll(finite, -1, axis=0) & (vx * vx + vy * vy <= jump_distance ** 2)
    return vx, vy, ok


def fan_pieces_filtered(ranges: np.ndarray, angles: np.ndarray, jump_distance: float, half_window: int):
    """As `fan_pieces`, between low-pass-filtered fan points: each point is the mean of
    the points within +-half_window rays of it in its run of linked rays (the window
    shrinking symmetrically at a run's ends), the filter `stack.grid.histogram` applies to the
    observed scan, so the reference's corners are rounded as the observation's are."""
    vx, vy, ok = fan_pieces(ranges, angles, jump_distance)
    if half_window <= 0:
        return vx, vy, ok
    shape = (-1,) + (1,) * (ranges.ndim - 1)
    c = np.cos(angles).astype(np.float32).reshape(shape)
    s = np.sin(angles).astype(np.float32).reshape(shape)
    r = np.where(np.isfinite(ranges) & (ranges > 0), ranges, 0).astype(np.float32)
    px, py = r * c, r * s
    # linked neighbours on each side, up to half_window (ok[s]: ray s linked to ray s+1)
    back = np.zeros(ranges.shape, np.int8)
    fwd = np.zeros(ranges.shape, np.int8)
    alive_b = np.ones(ranges.shape, bool)
    alive_f = np.ones(ranges.shape, bool)
    for t in range(1, half_window + 1):  # window offsets, not beams
        alive_b &= np.roll(ok, t, axis=0)  # link between rays s-t and s-t+1
        alive_f &= np.roll(ok, -(t - 1), axis=0)  # link between rays s+t-1 and s+t
        back += alive_b
        fwd += alive_f
    reach = np.minimum(back, fwd)
    fx = np.zeros_like(px)
    fy = np.zeros_like(py)
    sx, sy = px.copy(), py.copy()  # running symmetric sums for reach r
    for rr in range(half_window + 1):
        if rr:
            sx += np.roll(px, rr, axis=0) + np.roll(px, -rr, axis=0)
            sy += np.roll(py, rr, axis=0) + np.roll(py, -rr, axis=0)
        sel = reach == rr
        fx[sel] = sx[sel] / (2 * rr + 1)
        fy[sel] = sy[sel] / (2 * rr + 1)
    return np.roll(fx, -1, axis=0) - fx, np.roll(fy, -1, axis=0) - fy, ok


def block_sum(a: np.ndarray, m: int) -> np.ndarray:
    return a.reshape((a.shape[0] // m, m) + a.shape[1:]).sum(axis=1)


def window_sums(blocks: np.ndarray, layout: FanLayout) -> np.ndarray:
    """W[k] = sum of blocks k + offset .. k + offset + window - 1 (circular), axis 0."""
    n = blocks.shape[0]
    c = np.concatenate([np.zeros((1,) + blocks.shape[1:]), np.cumsum(np.concatenate([blocks, blocks]), axis=0)])
    start = (np.arange(n) + layout.block_offset) % n
    return c[start + layout.window_blocks] - c[start]


def window_min(blocks: np.ndarray, layout: FanLayout) -> np.ndarray:
    """M[k] = min of blocks k + offset .. k + offset + window - 1 (circular), axis 0,
    by a sparse table of minima over power-of-two runs."""
    n, length = blocks.shape[0], layout.window_blocks
    level = np.concatenate([blocks, blocks, blocks])
    span = 1
    while 2 * span <= length:
        level = np.minimum(level[:-span], level[span:])
        span *= 2
    start = (np.arange(n) + layout.block_offset) % n
    return np.minimum(level[start], level[start + length - span])


def block_min_ranges(ranges: np.ndarray, m: int, range_max: float) -> np.ndarray:
    """Smallest range of rays b*m .. (b+1)*m (inclusive: the block's pieces' end points);
    no return counts as range_max."""
    r = np.where(np.isfinite(ranges), ranges, np.float32(range_max))
    own = r.reshape((r.shape[0] // m, m) + r.shape[1:]).min(axis=1)
    return np.minimum(own, np.roll(r[::m], -1, axis=0))


# ---------------------------------------------------------------------------- the laser's mount
def laser_shift(sg: StateGrid, geo: ScanGeometry) -> np.ndarray:
    """(n_theta, 2) laser position relative to the base, per heading, in cells (x, y)."""
    return np.column_stack(rotate(sg.headings, geo.laser_x, geo.laser_y)) / sg.cell


def state_validity(sg: StateGrid, geo: ScanGeometry) -> np.ndarray:
    """(n_theta, ny * nx) bool: states where the base cell is free and the laser (at the
    mounting offset) is not inside an obstacle (its nearest lattice centre is not)."""
    shift = laser_shift(sg, geo)
    jj, ii = np.meshgrid(np.arange(sg.ny), np.arange(sg.nx), indexing="ij")
    xi = np.rint(ii[None] + shift[:, 0, None, None]).astype(np.int64)
    yi = np.rint(jj[None] + shift[:, 1, None, None]).astype(np.int64)
    inside = (xi >= 0) & (xi < sg.nx) & (yi >= 0) & (yi < sg.ny)
    ok = sg.laser_ok[np.clip(yi, 0, sg.ny - 1), np.clip(xi, 0, sg.nx - 1)] & inside
    return (ok & sg.free[None]).reshape(sg.n_theta, -1)
