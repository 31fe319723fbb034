"""The cache of the angle-histogram reference tables (`stack.grid.histogram_tables`): in
memory per (map, parameters, scan geometry) and on disk (`stack.maps.disk_cache`: by
default ``$XDG_CACHE_HOME/loc_twin`` or ``~/.cache/loc_twin``; ``LOC_TWIN_CACHE_DIR`` or
the method's ``table_cache_dir`` name another folder, ``off`` keeps tables in memory). A
change to the code that makes the tables changes the key, so stale disk caches are
ignored; an unreadable file is rebuilt and an unwritable folder only costs the rebuild,
each with a warning (`stack.maps.disk_cache`)."""

from __future__ import annotations

import functools
import hashlib
from collections import OrderedDict
from os import PathLike

import numpy as np

from stack.grid.histogram_tables import BasicTable, SfmlTable
from stack.grid.lattice_fans import ScanGeometry, StateGrid
from stack.maps import OccupancyGrid
from stack.maps.disk_cache import cache_dir, code_version, discard, load_arrays, save_arrays

TABLE_VERSION = 2  # bump when the table maths change: stale disk caches are then ignored
MEMORY_CACHE_SIZE = 4  # tables kept in memory per process

_MEMORY: OrderedDict[str, object] = OrderedDict()
_ARRAYS = {"sfml": ("features", "alpha", "seconds"), "basic": ("bins", "lengths", "alpha", "seconds")}


@functools.lru_cache(maxsize=1)
def _code_digest() -> str:
    """Digest of the modules whose code makes (and stores) the tables: a change invalidates
    disk caches."""
    import stack.grid.histogram as hist_module
    import stack.grid.histogram_tables as tables_module
    import stack.grid.lattice_fans as fans_module
    import stack.maps.raycast as raycast_module
    return code_version(__file__, tables_module.__file__, fans_module.__file__, hist_module.__file__,
                        raycast_module.__file__)


def table_key(kind: str, grid: OccupancyGrid, sg: StateGrid, geo: ScanGeometry, params: tuple) -> str:
    text = repr((TABLE_VERSION, _code_digest(), kind, grid.digest(), sg.key(), geo.key(), params))
    return hashlib.sha1(text.encode()).hexdigest()


def cached_table(kind: str, grid: OccupancyGrid, sg: StateGrid, geo: ScanGeometry, params: tuple, build,
                 cache_setting: str | PathLike | None = "") -> tuple[object, str]:
    """The table `build()` makes, cached in memory and on disk (`cache_setting`: the
    method's table_cache_dir, see `stack.maps.disk_cache.cache_dir`) under the map's
    digest, the lattice, the scan geometry, `params` and the builder's code. Returns
    (table, where it came from, as a phrase for the run's notes)."""
    key = table_key(kind, grid, sg, geo, params)
    if key in _MEMORY:
        _MEMORY.move_to_end(key)
        return _MEMORY[key], "from memory"
    folder = cache_dir(cache_setting)
    path = folder / f"{kind}_{key}.npz" if folder is not None else None
    table, source = None, ""
    if path is not None:
        arrays = load_arrays(path, _ARRAYS[kind])
        if arrays is not None:
            table = _from_arrays(kind, arrays, sg)
            if table is None:
                discard(path, "not a table of this lattice")
            else:
                source = f"loaded from {path}"
    if table is None:
        table = build()
        saved = path is not None and save_arrays(path, _to_arrays(table))
        source = f"built in {table.build_seconds:.1f} s, " + (f"cached in {path}" if saved else "in memory only")
    _MEMORY[key] = table
    while len(_MEMORY) > MEMORY_CACHE_SIZE:
        _MEMORY.popitem(last=False)
    return table, source


def _to_arrays(table) -> dict[str, np.ndarray]:
    if isinstance(table, SfmlTable):
        return {"features": table.features, "alpha": np.array(table.alpha), "seconds": np.array(table.build_seconds)}
    return {"bins": table.bins, "lengths": table.lengths, "alpha": np.array(table.alpha),
            "seconds": np.array(table.build_seconds)}


def _from_arrays(kind: str, z: dict[str, np.ndarray], sg: StateGrid):
    """The table from a cache file's arrays, or None when their shapes or types are not
    this lattice's (a file that is whole but not what the key promises)."""
    states = (sg.n_theta, sg.nx * sg.ny)
    if kind == "sfml":
        f = z["features"]
        if f.dtype != np.float32 or f.shape[:2] != states or f.ndim != 3:
            return None
        return SfmlTable(f, float(z["alpha"]), float(z["seconds"]))
    b, L = z["bins"], z["lengths"]
    if b.dtype != np.int16 or L.dtype != np.float32 or b.shape != L.shape or b.shape[:2] != states:
        return None
    return BasicTable(b, L, float(z["alpha"]), float(z["seconds"]))


def clear_memory_cache() -> None:
    _MEMORY.clear()
