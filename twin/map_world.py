"""A building from a nav2 occupancy map (the map a robot team already has).

The map is read by the stack's one reader (`stack.maps.OccupancyGrid.load`, nav2
map_server's rules and bounds: MAX_CELLS cells, the image checked from its header before
any pixel is decoded). Its occupied cells become the walls and its free cells the floor:
runs of occupied cells along each row are merged with identical runs in the rows above
into rectangles (`merge_rectangles`), so a map gives hundreds of boxes rather than one per
cell (Bullet pays per body and per shape). Unknown cells are neither: nothing is built
there, and the robot may not be placed there.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import numpy as np

from stack.maps.occupancy_grid import MapFormatError, OccupancyGrid

MAX_MAP_RUNS = 500_000  # row runs of occupied cells, counted before any merging (a 2000 x 2000 checkerboard: 2 M)
MAX_MAP_BOXES = 20_000  # wall boxes after merging: 1250 compound bodies of 16 (twin/world_builder.py)
PLATE_REACH_CELLS = 3  # a map plate needs an occupied cell within this many cells behind its face


class MapWorldError(ValueError):
    """A map that cannot be a world; the message names the map file and its field."""


@dataclass(frozen=True)
class MapCells:
    """A loaded map and its cells merged into rectangles [i0, j0, i1, j1) (columns, rows)."""

    path: str
    grid: OccupancyGrid
    walls: np.ndarray  # (n, 4) int64: occupied cells
    free: np.ndarray  # (m, 4) int64: free cells
    PLATE_REACH_CELLS = PLATE_REACH_CELLS

    def world_rects(self, rects: np.ndarray) -> np.ndarray:
        """(n, 4) [x0, y0, x1, y1] in metres of cell rectangles."""
        ox, oy = self.grid.origin[:2]
        return np.asarray(rects, dtype=float) * self.grid.resolution + np.array([ox, oy, ox, oy])

    def wall_behind(self, x: float, y: float, yaw: float) -> bool:
        """Whether an occupied cell lies within PLATE_REACH_CELLS cells behind a face at
        (x, y) pointing along yaw."""
        d = np.linspace(0.0, PLATE_REACH_CELLS * self.grid.resolution, 2 * PLATE_REACH_CELLS + 1)
        points = np.column_stack([x - d * math.cos(yaw), y - d * math.sin(yaw)])
        return bool(self.grid.is_occupied(self.grid.world_to_cell(points)).any())


def merge_rectangles(mask: np.ndarray) -> np.ndarray:
    """Cover the True cells of a (rows, cols) mask with disjoint rectangles [i0, j0, i1, j1)
    (i along columns, j along rows, ends exclusive): the runs of each row, each merged
    with the identical run of the row below it when that one ends a rectangle."""
    mask = np.asarray(mask, dtype=bool)
    rows, starts, ends = _row_runs(mask)
    rects: list[list[int]] = []
    open_rects: dict[tuple[int, int], int] = {}  # (i0, i1) -> index of the rectangle ending at the previous row
    for j, i0, i1 in zip(rows.tolist(), starts.tolist(), ends.tolist(), strict=True):
        k = open_rects.get((i0, i1))
        if k is not None and rects[k][3] == j:
            rects[k][3] = j + 1
        else:
            open_rects[(i0, i1)] = len(rects)
            rects.append([i0, j, i1, j + 1])
    return np.asarray(rects, dtype=np.int64).reshape(-1, 4)


def _row_runs(mask: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    padded = np.zeros((mask.shape[0], mask.shape[1] + 2), dtype=np.int8)
    padded[:, 1:-1] = mask
    step = np.diff(padded, axis=1)
    rows, starts = np.nonzero(step == 1)  # both in row-major order, so the k-th start pairs with the k-th end
    _, ends = np.nonzero(step == -1)
    return rows, starts, ends


def map_cells(path: str | Path) -> MapCells:
    """The map at `path`, loaded and merged (cached while the files are unchanged)."""
    path = str(path)
    try:
        stat = os.stat(path)
        key = (os.path.realpath(path), stat.st_mtime_ns, stat.st_size)
    except OSError as err:
        raise MapWorldError(f"{path}: cannot read map YAML: {err.strerror or err}") from None
    return _load(path, key)


@lru_cache(maxsize=8)
def _load(path: str, key: tuple) -> MapCells:
    from twin.world_spec import MAX_WORLD_EXTENT

    try:
        grid = OccupancyGrid.load(path)
    except MapFormatError as err:
        raise MapWorldError(str(err)) from None
    ox, oy = grid.origin[:2]
    far = max(abs(ox), abs(oy), abs(ox + grid.width * grid.resolution), abs(oy + grid.height * grid.resolution))
    if far > MAX_WORLD_EXTENT:
        raise MapWorldError(f"{path}: field 'origin': the map reaches {far:g} m from the origin; a world is within "
                            f"+-{MAX_WORLD_EXTENT:g} m (MAX_WORLD_EXTENT)")
    occupied, free = grid.occupied_mask, grid.free_mask
    if not occupied.any() or not free.any():
        raise MapWorldError(f"{path}: field 'image': the map has {'no occupied' if not occupied.any() else 'no free'} "
                            "cell; a world needs walls and floor")
    runs = int(np.count_nonzero(np.diff(occupied.astype(np.int8), axis=1, prepend=0) == 1))
    if runs > MAX_MAP_RUNS:
        raise MapWorldError(f"{path}: field 'image': {runs} runs of occupied cells along the rows; at most "
                            f"{MAX_MAP_RUNS} (MAX_MAP_RUNS): the map is too fragmented (noise?) to build")
    walls = merge_rectangles(occupied)
    if len(walls) > MAX_MAP_BOXES:
        raise MapWorldError(f"{path}: field 'image': its occupied cells make {len(walls)} wall boxes; at most "
                            f"{MAX_MAP_BOXES} (MAX_MAP_BOXES): clean the map's speckle first")
    return MapCells(path=path, grid=grid, walls=walls, free=merge_rectangles(free))
