"""A grid method's own map resolution: the occupancy grid it builds its tables from,
coarsened on load from whatever resolution the map comes in.

`coarsen(grid, resolution)` resamples onto cells of ``resolution`` (at least the map's)
with the same origin, conservatively: a coarse cell is OCCUPIED when any map cell it
overlaps is occupied, FREE when every map cell it overlaps is free, UNKNOWN otherwise
(also where it reaches past the map's edge). A wall never thins or opens, so a ray cannot
pass where it could not in the map. Vectorised: per axis, the few map cells a coarse cell
overlaps are OR-ed (occupied) and AND-ed (free) as shifted index arrays.

`method_resolution(grid, cell_size, wanted)` picks the resolution: ``wanted`` (a method's
``map_resolution`` parameter) when given, else the map's own when the cell size is a
whole multiple of it, else the finest resolution coarser than the map's that divides the
cell size (cell_size / floor(cell_size / map resolution)).
"""

from __future__ import annotations

import math

import numpy as np

from stack.maps import OccupancyGrid
from stack.maps.occupancy_grid import FREE, OCCUPIED, UNKNOWN

RATIO_TOLERANCE = 1e-6  # cell / resolution this close to a whole number counts as whole


def _overlaps(n_fine: int, fine: float, coarse: float) -> tuple[np.ndarray, np.ndarray, int]:
    """Per coarse cell along one axis: the first overlapped fine index, the last (both
    unclipped), and the coarse cell count covering the fine extent."""
    n_coarse = int(math.ceil(n_fine * fine / coarse - RATIO_TOLERANCE))
    edges = np.arange(n_coarse + 1) * (coarse / fine)  # coarse edges in fine cells
    lo = np.floor(edges[:-1] + RATIO_TOLERANCE).astype(np.int64)
    hi = np.ceil(edges[1:] - RATIO_TOLERANCE).astype(np.int64) - 1
    return lo, hi, n_coarse


def _reduce_axis(occ: np.ndarray, free: np.ndarray, axis: int, lo: np.ndarray, hi: np.ndarray):
    """OR of `occ` and AND of `free` over fine indices lo..hi along `axis`; indices past
    the array count as not occupied and not free (unknown)."""
    n = occ.shape[axis]
    span = int((hi - lo).max()) + 1
    occ_out = np.zeros(occ.shape[:axis] + (lo.size,) + occ.shape[axis + 1:], bool)
    free_out = np.ones_like(occ_out)
    for k in range(span):  # the few fine cells a coarse cell overlaps (span <= ratio + 1)
        idx = np.minimum(lo + k, hi)
        inside = idx < n
        safe = np.where(inside, idx, 0)
        o = np.take(occ, safe, axis=axis)
        f = np.take(free, safe, axis=axis)
        shape = [1] * occ.ndim
        shape[axis] = lo.size
        inside = inside.reshape(shape)
        occ_out |= o & inside
        free_out &= f & inside
    return occ_out, free_out


def coarsen(grid: OccupancyGrid, resolution: float) -> OccupancyGrid:
    """`grid` resampled onto cells of `resolution` m (>= grid.resolution), same origin;
    see the module docstring for the rule. The map itself when the resolutions are equal."""
    resolution = float(resolution)
    if not (math.isfinite(resolution) and resolution > 0):
        raise ValueError(f"a map resolution must be a positive number, got {resolution}")
    if resolution < grid.resolution * (1 - RATIO_TOLERANCE):
        raise ValueError(f"{resolution:g} m is finer than the map's {grid.resolution:g} m: a map is only coarsened")
    if abs(resolution / grid.resolution - 1.0) <= RATIO_TOLERANCE:
        return grid
    occ, free = grid.occupied_mask, grid.free_mask
    lo_x, hi_x, _ = _overlaps(grid.width, grid.resolution, resolution)
    lo_y, hi_y, _ = _overlaps(grid.height, grid.resolution, resolution)
    occ, free = _reduce_axis(occ, free, 1, lo_x, hi_x)
    occ, free = _reduce_axis(occ, free, 0, lo_y, hi_y)
    data = np.full(occ.shape, UNKNOWN, dtype=grid.data.dtype)
    data[free] = FREE
    data[occ] = OCCUPIED
    return OccupancyGrid(data, resolution, grid.origin)


def method_resolution(grid: OccupancyGrid, cell_size: float, wanted: float | None) -> float:
    """The resolution a lattice of `cell_size` builds its tables at (see the module
    docstring). Raises ValueError, saying why, for a `wanted` finer than the map or not
    dividing the cell size."""
    res = grid.resolution
    if wanted is not None:
        ratio = cell_size / wanted
        if abs(ratio - round(ratio)) > RATIO_TOLERANCE * max(1.0, ratio) or round(ratio) < 1:
            raise ValueError(f"cell_size {cell_size:g} m is not a whole multiple of {wanted:g} m")
        if wanted < res * (1 - RATIO_TOLERANCE):
            raise ValueError(f"{wanted:g} m is finer than the map's {res:g} m: a map is only coarsened")
        return float(wanted)
    ratio = cell_size / res
    if ratio < 1 - RATIO_TOLERANCE:
        raise ValueError(f"cell_size {cell_size:g} m is smaller than the map's cells ({res:g} m)")
    if abs(ratio - round(ratio)) <= RATIO_TOLERANCE * max(1.0, ratio):
        return res
    return cell_size / math.floor(ratio)
