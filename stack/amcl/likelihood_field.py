"""The likelihood-field laser model, as nav2_amcl's LikelihoodFieldModel and
LikelihoodFieldModelProb compute it, vectorised over particles x beams.

Per map, once: the distance from every cell to the nearest occupied cell (cell centre to
cell centre, OpenCV's exact Euclidean distance transform), capped at
`laser_likelihood_max_dist` (nav2's `map_update_cspace`); off the map the distance is the
cap. Per update, for every particle and every usable beam (range < range_max, not NaN) the
beam's end point is looked up in the field:

    pz = z_hit * exp(-d^2 / (2 sigma_hit^2)) + z_rand / range_max

and nav2's two ways to combine beams are kept as they are:

* `likelihood_field`: p = 1 + sum(pz^3), an ad-hoc combination that keeps one bad
  beam from zeroing a particle;
* `likelihood_field_prob`: p = exp(sum(log pz)), with nav2's optional beam skipping
  (`do_beamskip`, only once the filter has converged): beams whose end point is within
  `beam_skip_distance` of an obstacle for at most `beam_skip_threshold` of the particles are
  left out, unless that leaves out at least `beam_skip_error_threshold` of all beams.

The lookup is a table per cell of pz^3 (or of the distance) read with cv2.remap
(nearest cell), so an update costs two small matrix products and one gather per
particle x beam.

The distance field and the per-cell tables are pure functions of the map, the parameters
and this module's code: kept in memory per process, and, for maps of DISK_CACHE_MIN_CELLS
cells or more (a 70 m corridor at subdivision 5: 1.9 M cells, ~0.1 s to build, ~0.02 s to
read), in the table cache on disk (`stack.maps.disk_cache`: $LOC_TWIN_CACHE_DIR, else
~/.cache/loc_twin; `LOC_TWIN_CACHE_DIR=off` keeps them in memory only).
"""

from __future__ import annotations

import hashlib
import math
from collections import OrderedDict
from pathlib import Path

import cv2
import numpy as np

from stack.maps import OccupancyGrid
from stack.maps.disk_cache import cache_dir, code_version, discard, load_arrays, save_arrays
from stack.amcl.scan import ScanBeams

REMAP_ROWS = 16384  # cv2.remap takes at most SHRT_MAX rows
BLOCK_ELEMENTS = 65536  # particles x beams per block: the block's intermediates stay in cache
FIELD_CACHE_SIZE = 4  # distance fields kept per process: a sweep worker builds a filter on the same map every run
TABLE_CACHE_BYTES = 256 * 2 ** 20  # per-cell tables kept per process (the least recently used dropped past this)
DISK_CACHE_MIN_CELLS = 250_000  # fields (and their tables) this large are also kept on disk
_FIELDS: OrderedDict[tuple, np.ndarray] = OrderedDict()
_TABLES: OrderedDict[tuple, tuple[np.ndarray, float]] = OrderedDict()  # (field, table, dtype) -> table, outside
_CODE: list[str] = []  # this module's code version, once


def _disk_path(key) -> Path | None:
    """The table cache file of `key` (a tuple of the map's digest and parameters), or None
    when the disk cache is off."""
    folder = cache_dir(None)
    if folder is None:
        return None
    if not _CODE:
        _CODE.append(code_version(__file__))
    # the builders' code and libraries are part of the key: a changed one never reads an old file
    digest = hashlib.blake2b(repr((key, _CODE[0], cv2.__version__, np.__version__)).encode(),
                             digest_size=16).hexdigest()
    return folder / f"likelihood_field_{digest}.npz"


def _on_disk(key, shape: tuple[int, int], dtype, build) -> np.ndarray:
    """build() (an array of `shape` and `dtype`), read from the disk cache when it holds it
    for `key`, else built and written there."""
    path = _disk_path(key)
    arrays = None if path is None else load_arrays(path, ("table",))
    if arrays is not None:
        table = arrays["table"]
        if table.shape == shape and table.dtype == np.dtype(dtype):
            return table
        discard(path, f"not a {np.dtype(dtype)} table of shape {shape}")
    table = build()
    if path is not None:
        save_arrays(path, {"table": table})
    return table


def distance_field(grid: OccupancyGrid, max_dist: float) -> np.ndarray:
    """(height, width) float32: metres from each cell's centre to the nearest occupied
    cell's centre, at most `max_dist` (0 in occupied cells). nav2's `occ_dist`."""
    occupied = grid.occupied_mask
    if not occupied.any():
        return np.full(occupied.shape, max_dist, dtype=np.float32)
    cells = cv2.distanceTransform(np.where(occupied, 0, 255).astype(np.uint8), cv2.DIST_L2, cv2.DIST_MASK_PRECISE)
    return np.minimum(cells * np.float32(grid.resolution), np.float32(max_dist)).astype(np.float32)


def edge_distance_field(grid: OccupancyGrid, max_dist: float, subdivision: int) -> np.ndarray:
    """(height * k, width * k) float32, k = `subdivision`: metres from each sub-cell's
    centre to the nearest edge between an occupied and a not-occupied cell (from either
    side, so inside a wall too), at most `max_dist`. Not nav2: see LikelihoodField."""
    k = int(subdivision)
    occupied = np.kron(grid.occupied_mask, np.ones((k, k), dtype=bool))
    if not occupied.any():
        return np.full(occupied.shape, max_dist, dtype=np.float32)
    outside = cv2.distanceTransform(np.where(occupied, 0, 255).astype(np.uint8), cv2.DIST_L2, cv2.DIST_MASK_PRECISE)
    inside = cv2.distanceTransform(np.where(occupied, 255, 0).astype(np.uint8), cv2.DIST_L2, cv2.DIST_MASK_PRECISE)
    sub = np.where(occupied, inside, outside) - 0.5  # centre to centre -> centre to the shared edge
    return np.minimum(np.maximum(sub, 0.0) * np.float32(grid.resolution / k), np.float32(max_dist)).astype(np.float32)


def _field_key(grid: OccupancyGrid, max_dist: float, subdivision: int) -> tuple:
    return grid.digest(), max_dist, subdivision


def _cached_field(grid: OccupancyGrid, max_dist: float, subdivision: int, key: tuple) -> np.ndarray:
    """The (read-only) distance field of `grid`, computed once per map content and parameters
    (`key`, their _field_key) in this process (the last FIELD_CACHE_SIZE), and kept on disk when
    large (module docstring): a pure function of them."""
    field = _FIELDS.get(key)
    if field is None:
        def build():
            return (distance_field(grid, max_dist) if subdivision == 1
                    else edge_distance_field(grid, max_dist, subdivision))
        shape = (grid.height * subdivision, grid.width * subdivision)
        field = (_on_disk(("distance", key), shape, np.float32, build) if shape[0] * shape[1] >= DISK_CACHE_MIN_CELLS
                 else build())
        field.setflags(write=False)
        _FIELDS[key] = field
        while len(_FIELDS) > FIELD_CACHE_SIZE:
            _FIELDS.popitem(last=False)
    _FIELDS.move_to_end(key)
    return field


def _cached_table(key: tuple, distance: np.ndarray, max_dist: float, fn, dtype) -> tuple[np.ndarray, float]:
    """(fn(distance) as `dtype`, read-only; fn's value off the map) for `key` (the field's key,
    the table's, the dtype): made once per process (the last TABLE_CACHE_BYTES of them), and
    kept on disk for a large field (module docstring)."""
    kept = _TABLES.get(key)
    if kept is None:
        def build():
            return fn(distance).astype(dtype)
        table = _on_disk(("table", *key[:2], key[2]), distance.shape, dtype, build) \
            if distance.size >= DISK_CACHE_MIN_CELLS else build()
        table.setflags(write=False)
        kept = (table, float(fn(np.float32(max_dist))))
        _TABLES[key] = kept
        while len(_TABLES) > 1 and sum(t.nbytes for t, _ in _TABLES.values()) > TABLE_CACHE_BYTES:
            _TABLES.popitem(last=False)
    _TABLES.move_to_end(key)
    return kept


class LikelihoodField:
    """The distance field of one map and the lookup of beam end points in it."""

    def __init__(self, grid: OccupancyGrid, max_dist: float, subdivision: int = 1):
        self.grid = grid
        self.max_dist = float(max_dist)
        self.subdivision = int(subdivision)
        self._key = _field_key(grid, self.max_dist, self.subdivision)
        self.distance = _cached_field(grid, self.max_dist, self.subdivision, self._key)
        self._scratch: tuple[np.ndarray, np.ndarray] | None = None

    def table(self, key, fn, dtype=np.float32) -> tuple[np.ndarray, float]:
        """A per-cell table fn(distance) (cached under `key`, which names fn and its parameters:
        also on disk for a large field) and its value off the map."""
        return _cached_table((self._key, key, np.dtype(dtype).str), self.distance, self.max_dist, fn, dtype)

    def lookup(self, table: np.ndarray, outside: float, particles: np.ndarray, ex: np.ndarray, ey: np.ndarray,
               row_sums: bool = False) -> np.ndarray:
        """`table` at the map cells of beam end points (ex, ey) (B,) (base frame) seen from
        each particle (P, 3), `outside` off the map: (P, B) float32, or with `row_sums` the
        (P,) float64 sum over the beams.

        Per block of particles, one float32 matrix product gives every end point's cell
        coordinates, interleaved (u, v) as cv2.remap takes them: rows [cos, sin, gx, gy] of
        the particles times columns [ex, -ey, 1, 0] (u) and [ey, ex, 0, 1] (v) of the beams.
        Blocks keep the intermediates in cache."""
        res = self.grid.resolution / self.subdivision
        ox, oy = self.grid.origin[0], self.grid.origin[1]
        n, b = len(particles), len(ex)
        rows = np.empty((n, 4), dtype=np.float32)
        rows[:, 0] = np.cos(particles[:, 2])
        rows[:, 1] = np.sin(particles[:, 2])
        # cell coordinates u = (x - ox) / res; remap's nearest pixel of u - 0.5 is floor(u)
        rows[:, 2] = (particles[:, 0] - ox) / res - 0.5
        rows[:, 3] = (particles[:, 1] - oy) / res - 0.5
        cols = np.zeros((4, 2 * b), dtype=np.float32)
        cols[0, 0::2], cols[1, 0::2], cols[2, 0::2] = ex / res, -ey / res, 1.0
        cols[0, 1::2], cols[1, 1::2], cols[3, 1::2] = ey / res, ex / res, 1.0
        out = np.empty(n, dtype=np.float64) if row_sums else np.empty((n, b), dtype=table.dtype)
        block = max(1, min(REMAP_ROWS, BLOCK_ELEMENTS // max(b, 1), n))
        uv_buf, val_buf = self._buffers(block, b, table.dtype)
        for lo in range(0, n, block):
            hi = min(lo + block, n)
            uv = np.matmul(rows[lo:hi], cols, out=uv_buf[:hi - lo])
            values = cv2.remap(table, uv.reshape(hi - lo, b, 2), None, cv2.INTER_NEAREST, dst=val_buf[:hi - lo],
                               borderMode=cv2.BORDER_CONSTANT, borderValue=outside)
            if row_sums:
                np.add.reduce(values, axis=1, out=out[lo:hi])  # values.sum(axis=1), without the wrapper
            else:
                out[lo:hi] = values
        return out

    def _buffers(self, rows: int, beams: int, dtype=np.float32) -> tuple[np.ndarray, np.ndarray]:
        """Scratch arrays reused between updates (fresh large arrays cost page faults)."""
        s = self._scratch
        if s is None or s[0].shape[0] < rows or s[1].shape[1] != beams or s[1].dtype != dtype:
            self._scratch = (np.empty((rows, 2 * beams), dtype=np.float32), np.empty((rows, beams), dtype=dtype))
        return self._scratch


def usable(beams: ScanBeams) -> np.ndarray:
    """nav2's likelihood models ignore max-range readings and NaN."""
    r = beams.ranges
    return np.isfinite(r) & (r < beams.range_max)


class LikelihoodFieldModel:
    """nav2's `likelihood_field`: p = 1 + sum over usable beams of pz^3."""

    def __init__(self, field: LikelihoodField, z_hit: float, z_rand: float, sigma_hit: float):
        self.field, self.z_hit, self.z_rand, self.sigma_hit = field, z_hit, z_rand, sigma_hit

    def pz(self, distance, range_max: float):
        return self.z_hit * np.exp(-(distance * distance) / (2.0 * self.sigma_hit ** 2)) + self.z_rand / range_max

    def likelihoods(self, particles: np.ndarray, beams: ScanBeams) -> np.ndarray:
        """(P,) float64: the factor each particle's weight is multiplied by."""
        keep = usable(beams)
        if not keep.any():
            return np.ones(len(particles))
        rm = beams.range_max
        table, outside = self.field.table(("pz3", self.z_hit, self.z_rand, self.sigma_hit, rm),
                                          lambda d: self.pz(d, rm) ** 3)
        ex, ey = beams.endpoints(keep)
        return 1.0 + self.field.lookup(table, outside, particles, ex, ey, row_sums=True)


class LikelihoodFieldProbModel(LikelihoodFieldModel):
    """nav2's `likelihood_field_prob`: p = exp(sum log pz), with optional beam skipping."""

    def __init__(self, field: LikelihoodField, z_hit: float, z_rand: float, sigma_hit: float,
                 do_beamskip: bool = False, beam_skip_distance: float = 0.5, beam_skip_threshold: float = 0.3,
                 beam_skip_error_threshold: float = 0.9):
        super().__init__(field, z_hit, z_rand, sigma_hit)
        self.do_beamskip = do_beamskip
        self.beam_skip_distance = beam_skip_distance
        self.beam_skip_threshold = beam_skip_threshold
        self.beam_skip_error_threshold = beam_skip_error_threshold
        self.last_skipped = 0  # beams left out by the last update (diagnostics)

    def likelihoods(self, particles: np.ndarray, beams: ScanBeams, converged: bool = False) -> np.ndarray:
        keep = usable(beams)
        if not keep.any():
            return np.ones(len(particles))
        rm = beams.range_max
        ex, ey = beams.endpoints(keep)
        self.last_skipped = 0
        if not (self.do_beamskip and converged):
            # log pz per cell (float64, from the float32 distance as below) summed over the beams in
            # the lookup: the same numbers as the per-beam path, without the (P, B) float64 passes
            table, outside = self.field.table(("log_pz", self.z_hit, self.z_rand, self.sigma_hit, rm),
                                              lambda d: np.log(self.pz(np.asarray(d, dtype=np.float64), rm)),
                                              dtype=np.float64)
            return np.exp(self.field.lookup(table, outside, particles, ex, ey, row_sums=True))
        table = self.field.distance
        d = self.field.lookup(table, self.field.max_dist, particles, ex, ey)
        inside = self._on_map(particles, ex, ey)
        log_pz = np.log(self.pz(d.astype(np.float64), rm))
        if self.do_beamskip and converged:
            # nav2 counts, per beam, the particles whose end point is near an obstacle (on the map)
            agree = ((d < self.beam_skip_distance) & inside).sum(axis=0) / len(particles)
            mask = agree > self.beam_skip_threshold
            skipped = int((~mask).sum())
            # nav2 compares against all max_beams slots; the slots of unusable beams count as skipped
            slots = len(beams.ranges)
            skipped_all = skipped + (slots - len(ex))
            if skipped_all < slots * self.beam_skip_error_threshold:
                log_pz = log_pz[:, mask]
                self.last_skipped = skipped
        return np.exp(log_pz.sum(axis=1))

    def _on_map(self, particles, ex, ey) -> np.ndarray:
        g = self.field.grid
        c, s = np.cos(particles[:, 2])[:, None], np.sin(particles[:, 2])[:, None]
        wx = particles[:, 0:1] + c * ex - s * ey
        wy = particles[:, 1:2] + s * ex + c * ey
        i = np.floor((wx - g.origin[0]) / g.resolution)
        j = np.floor((wy - g.origin[1]) / g.resolution)
        return (i >= 0) & (i < g.width) & (j >= 0) & (j < g.height)


def likelihood_factor_reference(field: LikelihoodField, model: LikelihoodFieldModel, pose, beams: ScanBeams) -> float:
    """Loop-based reference of LikelihoodFieldModel for one pose (tests only)."""
    x, y, yaw = pose
    g = field.grid
    p = 1.0
    for b in range(len(beams.ranges)):
        r = beams.ranges[b]
        if not math.isfinite(r) or r >= beams.range_max:
            continue
        bx = beams.origins[b, 0] + r * math.cos(beams.directions[b])
        by = beams.origins[b, 1] + r * math.sin(beams.directions[b])
        wx = x + math.cos(yaw) * bx - math.sin(yaw) * by
        wy = y + math.sin(yaw) * bx + math.cos(yaw) * by
        res = g.resolution / field.subdivision
        i, j = math.floor((wx - g.origin[0]) / res), math.floor((wy - g.origin[1]) / res)
        h, w = field.distance.shape
        d = float(field.distance[j, i]) if 0 <= i < w and 0 <= j < h else field.max_dist
        p += float(model.pz(d, beams.range_max)) ** 3
    return p
