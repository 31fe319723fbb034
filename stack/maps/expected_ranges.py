"""Precomputed expected ranges of a grid localizer's states, cached per map and parameters.

Grid methods (full Markov localization, and any method that compares a scan with what
each state would see) need the range a beam would measure from every free state cell in
every direction. Casting those rays once per update would dominate the cost, so they are
cast once per map and parameters and kept in a table:

* The **state lattice** (:class:`StateLattice`) is the method's own (x, y) grid: square
  cells of ``cell_size`` aligned with the map's origin, over the map's extent. A lattice
  cell is a state cell when the map cell holding its centre is FREE.
* The **table** (:class:`ExpectedRangeTable`) holds, for every state cell ``c`` and every
  ABSOLUTE direction ``d * direction_step`` (d = 0 .. n_directions - 1, counter-clockwise
  from +x), the range ``cast_rays`` gives from the cell centre, to ``range_max``,
  quantised to ``range_resolution`` (uint16 codes; ``no_hit_code`` = no obstacle within
  ``range_max``, i.e. inf).

Indexing by absolute direction is what makes the table small: a state with heading index
h (heading ``h * heading_step``) and a beam at angle ``a`` from it looks in the absolute
direction ``h * heading_step + a``. When the direction step divides both the heading step
and the beam angles (``heading_step = k * direction_step``, every ``a`` a multiple of
``direction_step``), the expected range of (cell, heading, beam) is
``codes[h * k + a / direction_step (mod n_directions), cell]``: the table is
n_directions x cells instead of headings x beams x cells (for KARA's SICK, 0.5 degree
beams and 4 degree headings: 720 directions against 90 x 361 = 32,490 heading-beam pairs).
:func:`direction_subdivision` picks k from a scan's beam angles.

Tables are cached in memory (the last few, keyed by a hash of the map's content, the
parameters and the builder's code) and, when a ``cache_dir`` is given, on disk as ``.npz``
files under the same key, written atomically; an unreadable file is rebuilt and an
unwritable folder keeps the table in memory, each with a warning (`stack.maps.disk_cache`).
:meth:`ExpectedRangeTable.memory_bytes` reports a table's size;
:func:`table_bytes_estimate` gives it before anything is built, and ``max_bytes``
makes :func:`expected_range_table` refuse (:class:`TableTooLarge`) a table above a bound
before casting a ray.
"""

from __future__ import annotations

import functools
import hashlib
import math
from collections import OrderedDict
from dataclasses import dataclass
from os import PathLike
from pathlib import Path

import numpy as np

from .disk_cache import code_version, discard, load_arrays, save_arrays
from .occupancy_grid import OCCUPIED, OccupancyGrid
from .raycast import cast_rays

TABLE_FORMAT = 2  # bump when the table's layout or meaning changes (invalidates disk caches)
MAX_CODE = np.iinfo(np.uint16).max  # the largest code a uint16 table can hold
RAYS_PER_CHUNK = 400_000  # rays cast per cast_rays call while building (bounds its memory)
MEMORY_CACHE_SIZE = 4  # tables kept in memory
MAX_SUBDIVISION = 3600  # directions per heading step beyond which no table is built


# ---------------------------------------------------------------------- state lattice
@dataclass(frozen=True)
class StateLattice:
    """The (x, y) cells of a grid method. ``free`` is (ny, nx), indexed like a map
    (row j = y index, column i = x index); ``cells`` lists the free cells' (i, j) in
    row-major order, and a state cell's index is its row in ``cells``."""

    origin: tuple[float, float]  # world position of the lower-left corner of cell (0, 0)
    cell_size: float
    nx: int
    ny: int
    free: np.ndarray  # (ny, nx) bool
    cells: np.ndarray  # (C, 2) int64 (i, j)

    @property
    def n_cells(self) -> int:
        return int(self.cells.shape[0])

    def centres(self) -> np.ndarray:
        """(C, 2) world (x, y) of the state cells' centres."""
        return np.asarray(self.origin) + (self.cells + 0.5) * self.cell_size

    def x_centres(self) -> np.ndarray:
        return self.origin[0] + (np.arange(self.nx) + 0.5) * self.cell_size

    def y_centres(self) -> np.ndarray:
        return self.origin[1] + (np.arange(self.ny) + 0.5) * self.cell_size

    def cell_of(self, xy) -> np.ndarray:
        """(..., 2) world points -> (..., 2) lattice indices (i, j) (may be off the lattice)."""
        xy = np.asarray(xy, dtype=np.float64)
        return np.floor((xy - np.asarray(self.origin)) / self.cell_size).astype(np.int64)


def state_lattice(grid: OccupancyGrid, cell_size: float) -> StateLattice:
    """The lattice of ``cell_size`` cells over ``grid``'s extent, aligned with its origin
    (a partial cell at the top / right edge is dropped); free where the map cell holding
    the lattice cell's centre is free."""
    cell_size = float(cell_size)
    if not (math.isfinite(cell_size) and cell_size > 0):
        raise ValueError(f"cell_size must be a positive number, got {cell_size}")
    extent_x, extent_y = grid.width * grid.resolution, grid.height * grid.resolution
    nx = int(math.floor(extent_x / cell_size + 1e-9))
    ny = int(math.floor(extent_y / cell_size + 1e-9))
    if nx < 1 or ny < 1:
        raise ValueError(f"cell_size {cell_size} m is larger than the map ({extent_x} x {extent_y} m)")
    origin = (grid.origin[0], grid.origin[1])
    cx = origin[0] + (np.arange(nx) + 0.5) * cell_size
    cy = origin[1] + (np.arange(ny) + 0.5) * cell_size
    ij = np.stack(np.broadcast_arrays(cx[None, :], cy[:, None]), axis=-1)  # (ny, nx, 2) world
    free = grid.is_free(grid.world_to_cell(ij))
    jj, ii = np.nonzero(free)
    return StateLattice(origin, cell_size, nx, ny, free, np.column_stack([ii, jj]).astype(np.int64))


# ---------------------------------------------------------------------- directions
def direction_subdivision(relative_angles, heading_step: float, tolerance: float) -> int:
    """The smallest k >= 1 such that every angle of ``relative_angles`` (beam angles
    relative to the state's heading, radians) lies within ``tolerance`` (radians) of a
    multiple of ``heading_step / k``. Exact alignment (KARA: 0.5 degree beams from -90
    degrees, 4 degree headings -> k = 8) gives an exact table; otherwise each beam is read
    in the nearest table direction, at most ``tolerance`` off."""
    a = np.asarray(relative_angles, dtype=np.float64)
    if not (heading_step > 0 and tolerance > 0):
        raise ValueError("heading_step and tolerance must be positive")
    for k in range(1, MAX_SUBDIVISION + 1):
        step = heading_step / k
        if a.size == 0 or np.max(np.abs(a / step - np.round(a / step))) * step <= tolerance + 1e-12:
            return k
    raise ValueError(f"no table direction step down to {math.degrees(heading_step / MAX_SUBDIVISION)} "
                     f"deg fits the beam angles within {math.degrees(tolerance)} deg")


def beam_direction_offsets(relative_angles, direction_step: float) -> np.ndarray:
    """Beam angles (relative to the heading) -> the nearest whole number of table
    direction steps (int64; may be negative)."""
    return np.round(np.asarray(relative_angles, dtype=np.float64) / direction_step).astype(np.int64)


# ---------------------------------------------------------------------- the table
@dataclass(frozen=True)
class ExpectedRangeTable:
    lattice: StateLattice
    n_directions: int
    range_max: float
    range_resolution: float
    codes: np.ndarray  # (n_directions, C) uint16; see the module docstring
    key: str

    @property
    def direction_step(self) -> float:
        return 2.0 * math.pi / self.n_directions

    @property
    def max_range_code(self) -> int:
        """Code of the largest finite range (range_max)."""
        return int(round(self.range_max / self.range_resolution))

    @property
    def no_hit_code(self) -> int:
        """Code of 'no obstacle within range_max' (an expected range of inf)."""
        return self.max_range_code + 1

    @property
    def n_codes(self) -> int:
        """Number of distinct codes (0 .. no_hit_code): the length of a per-beam lookup table."""
        return self.no_hit_code + 1

    def code_ranges(self) -> np.ndarray:
        """(n_codes,) float64: the range each code stands for (inf for no_hit_code)."""
        r = np.arange(self.n_codes, dtype=np.float64) * self.range_resolution
        r[-1] = np.inf
        return r

    def ranges(self, cell_index, direction_index) -> np.ndarray:
        """Expected ranges [m] (inf = no hit within range_max) of state cells ``cell_index``
        in table directions ``direction_index`` (broadcast together; taken mod
        n_directions)."""
        codes = self.codes[np.mod(direction_index, self.n_directions), cell_index]
        return self.code_ranges()[codes]

    def memory_bytes(self) -> int:
        """Bytes held by the table's arrays (the codes and the lattice)."""
        return int(self.codes.nbytes + self.lattice.free.nbytes + self.lattice.cells.nbytes)


def table_memory_bytes(table: ExpectedRangeTable) -> int:
    """Bytes of a precomputed expected-range table (see ExpectedRangeTable.memory_bytes)."""
    return table.memory_bytes()


class TableTooLarge(ValueError):
    """The table asked for would need more memory than the caller's bound."""


def table_bytes_estimate(grid: OccupancyGrid, cell_size: float, n_directions: int) -> int:
    """Bytes the table of these parameters would hold (what memory_bytes() will report),
    from the state lattice alone: nothing is cast."""
    return _table_bytes(state_lattice(grid, cell_size), int(n_directions))


def _table_bytes(lattice: StateLattice, n_directions: int) -> int:
    return int(np.dtype(np.uint16).itemsize * n_directions * lattice.n_cells + lattice.free.nbytes
               + lattice.cells.nbytes)


def table_key(grid: OccupancyGrid, cell_size: float, n_directions: int, range_max: float,
              range_resolution: float) -> str:
    """Hash of the map's content (cells, resolution, origin) and the table's parameters."""
    h = hashlib.sha256()
    h.update(f"expected_ranges/{TABLE_FORMAT}/{_builder_version()}/{grid.digest()}/"
             f"{float(cell_size)!r}/{int(n_directions)}/{float(range_max)!r}/{float(range_resolution)!r}"
             .encode())
    return h.hexdigest()[:32]


@functools.lru_cache(maxsize=1)
def _builder_version() -> str:
    """Digest of the code that builds the tables (this module and the ray caster)."""
    from . import raycast
    return code_version(__file__, raycast.__file__)


_MEMORY: OrderedDict[str, ExpectedRangeTable] = OrderedDict()


def clear_memory_cache() -> None:
    _MEMORY.clear()


def expected_range_table(grid: OccupancyGrid, cell_size: float, n_directions: int, range_max: float,
                         range_resolution: float = 0.01, cache_dir: str | PathLike | None = None,
                         max_bytes: int | None = None) -> ExpectedRangeTable:
    """The table for ``grid`` and these parameters: from the memory cache, else from
    ``cache_dir`` (if given and it holds one), else built (and then stored in both).
    With ``max_bytes``, a table that would hold more raises TableTooLarge before it is
    loaded or built."""
    n_directions = int(n_directions)
    range_max, range_resolution = float(range_max), float(range_resolution)
    if n_directions < 1:
        raise ValueError(f"n_directions must be >= 1, got {n_directions}")
    if not (math.isfinite(range_max) and range_max > 0):
        raise ValueError(f"range_max must be a positive finite number, got {range_max}")
    if not (math.isfinite(range_resolution) and range_resolution > 0):
        raise ValueError(f"range_resolution must be positive, got {range_resolution}")
    if round(range_max / range_resolution) + 1 > MAX_CODE:
        raise ValueError(f"range_max / range_resolution = {range_max / range_resolution:.0f} does not fit "
                         f"a uint16 table (at most {MAX_CODE - 1}); use a coarser range_resolution")
    key = table_key(grid, cell_size, n_directions, range_max, range_resolution)
    if key in _MEMORY:
        _MEMORY.move_to_end(key)
        return _MEMORY[key]
    lattice = state_lattice(grid, cell_size)
    if max_bytes is not None:
        need = _table_bytes(lattice, n_directions)
        if need > max_bytes:
            raise TableTooLarge(f"the expected-range table would hold {n_directions} directions x "
                                f"{lattice.n_cells} cells = {need / 2**20:.0f} MiB, above the bound of "
                                f"{max_bytes / 2**20:.1f} MiB")
    table = None
    path = Path(cache_dir) / f"expected_ranges_{key}.npz" if cache_dir else None
    if path is not None:
        arrays = load_arrays(path, ("codes",))
        if arrays is not None:
            codes = arrays["codes"]
            if codes.shape == (n_directions, lattice.n_cells) and codes.dtype == np.uint16:
                table = ExpectedRangeTable(lattice, n_directions, range_max, range_resolution, codes, key)
            else:
                discard(path, f"a {codes.dtype} {codes.shape} table, not uint16 ({n_directions}, {lattice.n_cells})")
    if table is None:
        codes = _build_codes(grid, lattice, n_directions, range_max, range_resolution)
        table = ExpectedRangeTable(lattice, n_directions, range_max, range_resolution, codes, key)
        if path is not None:
            save_arrays(path, {"codes": codes})
    _MEMORY[key] = table
    while len(_MEMORY) > MEMORY_CACHE_SIZE:
        _MEMORY.popitem(last=False)
    return table


def _build_codes(grid: OccupancyGrid, lattice: StateLattice, n_directions: int, range_max: float,
                 range_resolution: float) -> np.ndarray:
    """The table's codes: by stencil (`_build_codes_by_stencil`) when the lattice's cells
    are the map's, else cast_rays from every state cell centre in every table direction, in
    chunks of cells. (The stencil would serve any odd multiple of the map's cells too; an
    even multiple puts the centres on cell corners, where the two differ in which cell a
    ray touching a corner tests.)"""
    if abs(lattice.cell_size / grid.resolution - 1.0) < 1e-9:
        return _build_codes_by_stencil(grid, lattice, n_directions, range_max, range_resolution, 0.5)
    n_cells = lattice.n_cells
    codes = np.empty((n_directions, n_cells), dtype=np.uint16)
    if n_cells == 0:
        return codes
    directions = np.arange(n_directions) * (2.0 * math.pi / n_directions)
    centres = lattice.centres()
    no_hit = int(round(range_max / range_resolution)) + 1
    per_chunk = max(1, RAYS_PER_CHUNK // n_directions)
    for c0 in range(0, n_cells, per_chunk):
        c1 = min(n_cells, c0 + per_chunk)
        poses = np.column_stack([centres[c0:c1], np.zeros(c1 - c0)])
        r = cast_rays(grid, poses, directions, range_max)  # (cells, directions)
        q = np.full(r.shape, no_hit, dtype=np.uint16)
        finite = np.isfinite(r)
        q[finite] = np.minimum(np.round(r[finite] / range_resolution), no_hit - 1).astype(np.uint16)
        codes[:, c0:c1] = q.T
    return codes


def ray_stencil(direction: float, start: float, resolution: float, range_max: float):
    """The cells a ray from (start, start) in grid units of its own cell (0, 0) enters, in
    order, as cast_rays' traversal steps (exact ties step in y): their offsets (K, 2)
    (di, dj) and entry distances (K,) [m], up to range_max."""
    theta = np.array([direction])
    dx, dy = float(np.cos(theta)[0]), float(np.sin(theta)[0])
    inf = math.inf
    step_x, step_y = (1 if dx > 0 else -1), (1 if dy > 0 else -1)
    t_delta_x = resolution / abs(dx) if dx != 0.0 else inf
    t_delta_y = resolution / abs(dy) if dy != 0.0 else inf
    t_next_x = ((1.0 - start) if dx > 0 else start) * t_delta_x if dx != 0.0 else inf
    t_next_y = ((1.0 - start) if dy > 0 else start) * t_delta_y if dy != 0.0 else inf
    i = j = 0
    offsets, t = [], []
    while True:
        if t_next_x < t_next_y:
            entry, i = t_next_x, i + step_x
            t_next_x += t_delta_x
        else:
            entry, j = t_next_y, j + step_y
            t_next_y += t_delta_y
        if entry > range_max:
            break
        offsets.append((i, j))
        t.append(entry)
    return np.array(offsets, dtype=np.int64).reshape(-1, 2), np.array(t)


def _build_codes_by_stencil(grid: OccupancyGrid, lattice: StateLattice, n_directions: int, range_max: float,
                            range_resolution: float, start: float) -> np.ndarray:
    """The codes cast_rays would give, without casting a ray per cell: every state cell's
    centre sits at the same place (``start``, in grid units) in its map cell, so a ray in
    a given direction enters the same sequence of cells (offsets from its own) from every
    cell: `ray_stencil`. Its range from cell c is then the entry distance of the first
    offset k with c + offset_k occupied, which is computed the other way round: for each
    occupied cell o that a ray can enter (one with a non-occupied edge neighbour: a ray
    steps from cell to edge neighbour), and k from last to first, the cell o - offset_k is
    given step k's code, the smallest k written last. Off the map nothing is occupied, so
    a ray leaving it never hits, as in cast_rays. Cost per direction: the stencil's length
    x the map's wall cells, instead of every state cell x the cells its ray crosses."""
    n_cells = lattice.n_cells
    codes = np.empty((n_directions, n_cells), dtype=np.uint16)
    if n_cells == 0:
        return codes
    occupied = grid.data >= OCCUPIED
    padded = np.pad(occupied, 1, constant_values=True)
    open_edge = ~(padded[:-2, 1:-1] & padded[2:, 1:-1] & padded[1:-1, :-2] & padded[1:-1, 2:])
    wall_j, wall_i = np.nonzero(occupied & open_edge)
    pad = int(math.ceil(range_max / grid.resolution)) + 2  # > any stencil offset
    width = grid.width + 2 * pad
    walls = (wall_j + pad) * width + (wall_i + pad)
    cells = grid.world_to_cell(lattice.centres())
    states = (cells[:, 1] + pad) * width + (cells[:, 0] + pad)
    no_hit = int(round(range_max / range_resolution)) + 1
    ranges = np.empty((grid.height + 2 * pad) * width, dtype=np.uint16)
    for d in range(n_directions):
        offsets, t = ray_stencil(d * (2.0 * math.pi / n_directions), start, grid.resolution, range_max)
        q = np.minimum(np.round(t / range_resolution), no_hit - 1).astype(np.uint16)
        shifts = offsets[:, 1] * width + offsets[:, 0]
        ranges.fill(no_hit)
        for k in range(len(t) - 1, -1, -1):
            ranges[walls - shifts[k]] = q[k]
        codes[d] = ranges[states]
    return codes


__all__ = ["ExpectedRangeTable", "StateLattice", "TableTooLarge", "beam_direction_offsets", "clear_memory_cache",
           "direction_subdivision", "expected_range_table", "ray_stencil", "state_lattice", "table_bytes_estimate", "table_key",
           "table_memory_bytes"]
