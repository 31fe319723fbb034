"""The cache of the angle-histogram reference tables (`stack.grid.histogram_tables`): in
memory per (map, parameters, scan geometry) and, when the environment variable
``LOC_TWIN_CACHE_DIR`` names a folder, on disk there. A change to the code that makes
the tables changes the key, so stale disk caches are ignored."""

from __future__ import annotations

import hashlib
import os
from collections import OrderedDict
from pathlib import Path

import numpy as np

from stack.grid.histogram_tables import BasicTable, SfmlTable
from stack.grid.lattice_fans import ScanGeometry, StateGrid
from stack.maps import OccupancyGrid

TABLE_VERSION = 1  # bump when the table maths change: stale disk caches are then ignored
MEMORY_CACHE_SIZE = 4  # tables kept in memory per process
CACHE_ENV = "LOC_TWIN_CACHE_DIR"

_MEMORY: OrderedDict[str, object] = OrderedDict()


def grid_digest(grid: OccupancyGrid) -> str:
    h = hashlib.sha1()
    h.update(np.ascontiguousarray(grid.data).tobytes())
    h.update(repr((grid.data.shape, round(grid.resolution, 12), tuple(round(v, 12) for v in grid.origin))).encode())
    return h.hexdigest()


def _code_digest() -> str:
    """Digest of the modules whose code makes (and stores) the tables: a change invalidates
    disk caches."""
    import stack.grid.histogram as hist_module
    import stack.grid.histogram_tables as tables_module
    import stack.grid.lattice_fans as fans_module
    h = hashlib.sha1()
    for module_file in (__file__, tables_module.__file__, fans_module.__file__, hist_module.__file__):
        h.update(Path(module_file).read_bytes())
    return h.hexdigest()[:16]


def cached_table(kind: str, grid: OccupancyGrid, sg: StateGrid, geo: ScanGeometry, params: tuple, build):
    """The table `build()` makes, cached in memory (and on disk when LOC_TWIN_CACHE_DIR is
    set) under the map's digest, the lattice, the scan geometry and `params`."""
    key_text = repr((TABLE_VERSION, _code_digest(), kind, grid_digest(grid), sg.key(), geo.key(), params))
    key = hashlib.sha1(key_text.encode()).hexdigest()
    if key in _MEMORY:
        _MEMORY.move_to_end(key)
        return _MEMORY[key]
    folder = os.environ.get(CACHE_ENV, "")
    path = Path(folder) / f"{kind}_{key}.npz" if folder else None
    table = None
    if path is not None and path.exists():
        try:
            table = _load(kind, path)
        except (OSError, ValueError, KeyError):
            table = None
    if table is None:
        table = build()
        if path is not None:
            try:
                path.parent.mkdir(parents=True, exist_ok=True)
                _save(table, path)
            except OSError:
                pass  # a read-only cache folder only costs the rebuild next time
    _MEMORY[key] = table
    while len(_MEMORY) > MEMORY_CACHE_SIZE:
        _MEMORY.popitem(last=False)
    return table


def _save(table, path: Path) -> None:
    tmp = path.with_suffix(".tmp.npz")
    if isinstance(table, SfmlTable):
        np.savez(tmp, features=table.features, alpha=np.array(table.alpha), seconds=np.array(table.build_seconds))
    else:
        np.savez(tmp, bins=table.bins, lengths=table.lengths, alpha=np.array(table.alpha),
                 seconds=np.array(table.build_seconds))
    os.replace(tmp, path)


def _load(kind: str, path: Path):
    with np.load(path) as z:
        if kind == "sfml":
            return SfmlTable(z["features"], float(z["alpha"]), float(z["seconds"]))
        return BasicTable(z["bins"], z["lengths"], float(z["alpha"]), float(z["seconds"]))


def clear_memory_cache() -> None:
    _MEMORY.clear()
