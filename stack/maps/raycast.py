"""Exact, vectorised ray casting in an :class:`OccupancyGrid`.

A ray starts at a pose's (x, y) and points at ``yaw + beam_angle`` (radians, counter-
clockwise from +x). Its range is the distance from the pose to the point where it ENTERS
the first occupied cell, i.e. where it crosses that cell's boundary (0.0 if the pose
itself lies in an occupied cell), or ``inf`` if no occupied cell is entered at a distance
<= max_range. Free and unknown cells, and space off the map, let the ray pass; a pose
off the map may still see the map. Cells are half-open, [i, i+1) x [j, j+1) in grid
units, like :meth:`OccupancyGrid.world_to_cell`.

Degenerate rays, which pass exactly through a cell corner or run exactly along a grid
line, are decided by floating-point rounding: of the two cells a ray touches only at a
corner, the one the rounded direction reaches first is tested (exact ties step in y
first, the Amanatides-Woo rule), and e.g. cos(3*pi/2) = -1.8e-16 leans a "straight
down" ray on a vertical grid line into the column to its left. Such contacts have zero
length and probability zero for generic poses, but round-number test inputs hit them.
"""

from __future__ import annotations

import itertools
import math

import numpy as np

from .occupancy_grid import OCCUPIED, OccupancyGrid

# Codes of the lookup table the traversal reads: the map padded with a ring of STOP cells.
PASS, HIT, STOP = 0, 1, 2
PAD = 1  # width of the STOP ring, in cells
COMPACT_BELOW = 0.75  # drop finished rays once fewer than this fraction are active


def cast_rays(grid: OccupancyGrid, poses, beam_angles, max_range: float) -> np.ndarray:
    """Ranges (P, B) of beams ``beam_angles`` (B,) (relative to each pose's heading)
    cast from ``poses`` (P, 3) = (x, y, yaw); see the module docstring for the model.

    All P * B rays advance together one cell per iteration (a vectorised Amanatides-Woo
    grid traversal); rays that hit, leave the map or pass max_range are dropped from the
    working arrays, so the cost is about proportional to the number of cells crossed.
    Rays starting off the map are first advanced to where they enter it.
    """
    poses, beams, max_range = _checked_inputs(poses, beam_angles, max_range)
    n_beams = beams.size
    ranges = np.full(poses.shape[0] * n_beams, np.inf)
    # Poses in an occupied cell see 0 in every direction.
    in_occupied = np.repeat(grid.is_occupied(grid.world_to_cell(poses[:, :2])), n_beams)
    ranges[in_occupied] = 0.0
    live, rays = _rays_into_map(grid, poses, beams, max_range, in_occupied)
    t = rays[-1]  # where each ray enters the map; the traversal advances it in place
    table, cell, crossing = _traversal_start(grid, *rays)
    _traverse(table, live.astype(np.intp), cell, t, crossing, max_range, grid.resolution, ranges)
    return ranges.reshape(poses.shape[0], n_beams)


def _checked_inputs(poses, beam_angles, max_range) -> tuple[np.ndarray, np.ndarray, float]:
    """poses (P, 3) and beam angles (B,) as float64 arrays and max_range as a float, or a
    ValueError saying what is wrong with them."""
    poses = np.asarray(poses, dtype=np.float64)
    beams = np.asarray(beam_angles, dtype=np.float64)
    if poses.ndim != 2 or poses.shape[1] != 3:
        raise ValueError(f"poses must have shape (P, 3), got {poses.shape}")
    if beams.ndim != 1:
        raise ValueError(f"beam_angles must have shape (B,), got {beams.shape}")
    if not (np.isfinite(poses).all() and np.isfinite(beams).all()):
        raise ValueError("poses and beam_angles must be finite")
    max_range = float(max_range)
    if not (math.isfinite(max_range) and max_range > 0.0):
        raise ValueError(f"max_range must be a positive finite number, got {max_range}")
    return poses, beams, max_range


def _rays_into_map(grid: OccupancyGrid, poses: np.ndarray, beams: np.ndarray, max_range: float,
                   in_occupied: np.ndarray) -> tuple[np.ndarray, tuple[np.ndarray, ...]]:
    """The rays (flattened pose-major) from poses not in an occupied cell that enter the
    map within max_range: their flat indices, and per ray its origin in grid units (gx,
    gy), unit direction (dx, dy), distance per grid unit (rdx, rdy; inf along an axis) and
    the distance t at which it enters the map (0 from a pose on the map)."""
    res, n_beams = grid.resolution, beams.size
    theta = (poses[:, 2:3] + beams[np.newaxis, :]).ravel()
    dx, dy = np.cos(theta), np.sin(theta)
    gx = np.repeat((poses[:, 0] - grid.origin[0]) / res, n_beams)
    gy = np.repeat((poses[:, 1] - grid.origin[1]) / res, n_beams)
    # Clip each other ray to the map rectangle; drop those never entering it within range.
    x_lo, x_hi, rdx = _slab(gx, dx, grid.width, res)
    y_lo, y_hi, rdy = _slab(gy, dy, grid.height, res)
    t_in = np.maximum(np.maximum(x_lo, y_lo), 0.0)
    enters = (t_in < np.minimum(x_hi, y_hi)) & (t_in <= max_range)
    live = np.flatnonzero(enters & ~in_occupied)
    return live, tuple(a[live] for a in (gx, gy, dx, dy, rdx, rdy, t_in))


def _traversal_start(grid: OccupancyGrid, gx, gy, dx, dy, rdx, rdy, t):
    """The lookup table, each ray's start cell (as a flat index into it) and its crossing
    state [t_next_x, t_next_y, t_delta_x, t_delta_y, step_x, step_y] for `_traverse`."""
    res = grid.resolution
    # Start cell (where the ray enters the map, or the pose's own cell).
    i = np.clip(np.floor(gx + t * dx / res), 0, grid.width - 1)
    j = np.clip(np.floor(gy + t * dy / res), 0, grid.height - 1)
    # Distance along the ray at which it crosses the next x (resp. y) cell boundary, and
    # the distance between successive such crossings; inf for a ray parallel to the axis.
    # (Clamped to the entry distance against rounding where a ray enters at a corner.)
    t_next_x = np.maximum(_first_crossing(i, gx, dx, rdx), t)
    t_next_y = np.maximum(_first_crossing(j, gy, dy, rdy), t)
    t_delta_x, t_delta_y = np.abs(rdx), np.abs(rdy)
    # Cells are addressed by their flat index in the padded table; a step in x moves it
    # by +-1, a step in y by +-padded_width.
    table, padded_width = _lookup_table(grid)
    cell = ((j + PAD) * padded_width + (i + PAD)).astype(np.intp)
    step_x = np.where(dx > 0, 1, -1).astype(np.intp)
    step_y = np.where(dy > 0, padded_width, -padded_width).astype(np.intp)
    return table, cell, [t_next_x, t_next_y, t_delta_x, t_delta_y, step_x, step_y]


def _traverse(table: np.ndarray, ray: np.ndarray, cell: np.ndarray, t: np.ndarray, crossing: list,
              max_range: float, res: float, ranges: np.ndarray) -> None:
    """Advance every ray cell by cell until it hits (its entry distance is written to
    ``ranges[ray]``), leaves the map or passes max_range; `t` (updated in place) is where
    each ray entered its `cell`."""
    t_next_x, t_next_y, t_delta_x, t_delta_y, step_x, step_y = crossing
    # Finished rays stay in the working arrays, frozen (step 0) and masked out by
    # `active`, until enough have finished to make compacting the arrays worthwhile.
    active = np.ones(ray.size, dtype=bool)
    max_iterations = math.ceil(2.0 * max_range / res) + 2  # > cells a ray can cross
    for _ in range(max_iterations):
        # `t` is where the ray entered `cell`.
        code = table[cell]
        finished = (code != PASS) | (t > max_range)
        finished &= active
        if finished.any():
            hit = finished & (code == HIT) & (t <= max_range)
            ranges[ray[hit]] = t[hit]
            active &= ~finished
            step_x[finished] = 0
            step_y[finished] = 0
            n_active = np.count_nonzero(active)
            if n_active == 0:
                break
            if n_active < COMPACT_BELOW * active.size:
                (ray, cell, t, t_next_x, t_next_y, t_delta_x, t_delta_y, step_x,
                 step_y) = (a[active] for a in (ray, cell, t, t_next_x, t_next_y,
                                                t_delta_x, t_delta_y, step_x, step_y))
                active = np.ones(n_active, dtype=bool)
        # Advance every ray into its next cell through the nearer boundary.
        along_x = t_next_x < t_next_y
        np.minimum(t_next_x, t_next_y, out=t)
        cell += np.where(along_x, step_x, step_y)
        np.add(t_next_x, t_delta_x, out=t_next_x, where=along_x)
        along_y = np.logical_not(along_x, out=along_x)
        np.add(t_next_y, t_delta_y, out=t_next_y, where=along_y)


def _slab(g: np.ndarray, d: np.ndarray, n: int, res: float):
    """Interval [lo, hi] of ray distances over which grid coordinate g + t * d / res is
    on the map's extent [0, n] along this axis (for d == 0: all or nothing, by the
    half-open cell rule), and rd = res / d (inf where d == 0), distance per grid unit."""
    moving = d != 0.0
    rd = np.divide(res, d, out=np.full_like(d, np.inf), where=moving)
    rd_finite = np.where(moving, rd, 0.0)
    t0, tn = -g * rd_finite, (n - g) * rd_finite
    inside = (g >= 0.0) & (g < n)
    lo = np.where(moving, np.minimum(t0, tn), np.where(inside, -np.inf, np.inf))
    hi = np.where(moving, np.maximum(t0, tn), np.where(inside, np.inf, -np.inf))
    return lo, hi, rd


def _first_crossing(cell: np.ndarray, g: np.ndarray, d: np.ndarray, rd: np.ndarray):
    """Distance at which a ray in cell index ``cell`` (grid coordinate origin g,
    direction d) crosses that cell's next boundary; inf where d == 0."""
    boundary = cell + (d > 0.0)
    return np.where(d != 0.0, (boundary - g) * np.where(d != 0.0, rd, 0.0), np.inf)


def _lookup_table(grid: OccupancyGrid) -> tuple[np.ndarray, int]:
    """Flattened uint8 table of HIT / PASS per cell, padded with a ring of STOP cells,
    and the padded row length."""
    table = np.full((grid.height + 2 * PAD, grid.width + 2 * PAD), STOP, dtype=np.uint8)
    table[PAD:-PAD, PAD:-PAD] = np.where(grid.data >= OCCUPIED, HIT, PASS)
    return table.ravel(), table.shape[1]


def cast_rays_reference(grid: OccupancyGrid, pose, angles, max_range: float) -> np.ndarray:
    """Slow, loop-based reference for :func:`cast_rays` (tests only): ranges (B,) of
    beams ``angles`` relative to the heading of one ``pose`` (x, y, yaw).

    Independent of the traversal: 0 if the pose's own cell is occupied; otherwise it
    lists every distance in (0, max_range) at which the ray crosses a grid line, cuts the
    ray there and returns the start of the first piece whose midpoint lies in an occupied
    cell. Exact up to rounding, except that pieces of zero length (corner contacts, a
    cell entered exactly at max_range) are not tested.
    """
    x0, y0, yaw = (float(v) for v in pose)
    return np.array([_reference_ray(grid, x0, y0, yaw + float(a), float(max_range))
                     for a in angles])


def _reference_ray(grid: OccupancyGrid, x0: float, y0: float, theta: float,
                   max_range: float) -> float:
    res = grid.resolution
    ox, oy, _ = grid.origin
    if grid.is_occupied(grid.world_to_cell([x0, y0])):
        return 0.0
    dx, dy = math.cos(theta), math.sin(theta)
    cuts = [0.0, max_range]
    for start, d, offset, n_lines in ((x0, dx, ox, grid.width + 1),
                                      (y0, dy, oy, grid.height + 1)):
        if d == 0.0:
            continue
        end = start + max_range * d
        first = max(0, math.ceil((min(start, end) - offset) / res))
        last = min(n_lines - 1, math.floor((max(start, end) - offset) / res))
        for k in range(first, last + 1):
            t = (offset + k * res - start) / d
            if 0.0 < t < max_range:
                cuts.append(t)
    cuts.sort()
    for a, b in itertools.pairwise(cuts):
        if b > a:
            mid = 0.5 * (a + b)
            i = math.floor((x0 + mid * dx - ox) / res)
            j = math.floor((y0 + mid * dy - oy) / res)
            if 0 <= i < grid.width and 0 <= j < grid.height and grid.data[j, i] >= OCCUPIED:
                return a
    return math.inf
