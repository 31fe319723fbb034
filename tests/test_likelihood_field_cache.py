"""The likelihood field's disk cache (stack/amcl/likelihood_field.py, docs/amcl_speed.md
fourth pass): a large field and its per-cell tables are built once, written to the table
cache, read back bit for bit equal to what is built, rebuilt with a warning when a file is
damaged, and never written with the cache off."""

from __future__ import annotations

import numpy as np

from stack.maps import FREE, OCCUPIED, OccupancyGrid


def _bits_equal(a, b) -> bool:
    a, b = np.asarray(a), np.asarray(b)
    return a.dtype == b.dtype and a.shape == b.shape and a.tobytes() == b.tobytes()


def test_a_large_field_and_its_tables_come_back_from_disk_bit_for_bit(tmp_path, monkeypatch):
    """The disk cache of stack/amcl/likelihood_field.py: a large field (DISK_CACHE_MIN_CELLS)
    and its log-pz table are written once, read back equal to what is built, rebuilt with a
    warning when the file is damaged, and never written with the cache off."""
    import warnings

    import stack.amcl.likelihood_field as lf
    from stack.maps.disk_cache import CACHE_ENV, CacheWarning

    monkeypatch.setenv(CACHE_ENV, str(tmp_path))
    data = np.full((120, 500), FREE, dtype=np.int8)
    data[[0, -1], :] = data[:, [0, -1]] = OCCUPIED
    data[40:60, 100:130] = OCCUPIED
    grid = OccupancyGrid(data, 0.05, (-1.0, 2.0, 0.0))
    assert grid.width * grid.height * 9 >= lf.DISK_CACHE_MIN_CELLS
    model = lambda f: lf.LikelihoodFieldProbModel(f, 0.5, 0.5, 0.1)  # noqa: E731
    key = ("log_pz", 0.5, 0.5, 0.1, 8.0)
    fn = lambda d: np.log(model(None).pz(np.asarray(d, dtype=np.float64), 8.0))  # noqa: E731
    built = lf.edge_distance_field(grid, 2.0, 3)
    lf._FIELDS.clear(), lf._TABLES.clear()
    first = lf.LikelihoodField(grid, 2.0, 3)
    table = first.table(key, fn, dtype=np.float64)[0]
    files = sorted(tmp_path.glob("likelihood_field_*.npz"))
    assert len(files) == 2 and _bits_equal(first.distance, built) and _bits_equal(table, fn(built))
    lf._FIELDS.clear(), lf._TABLES.clear()
    again = lf.LikelihoodField(grid, 2.0, 3)  # from disk
    assert _bits_equal(again.distance, built) and _bits_equal(again.table(key, fn, dtype=np.float64)[0], table)
    for f in files:
        f.write_bytes(f.read_bytes()[:100])
    lf._FIELDS.clear(), lf._TABLES.clear()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        third = lf.LikelihoodField(grid, 2.0, 3)
        assert _bits_equal(third.distance, built) and _bits_equal(third.table(key, fn, dtype=np.float64)[0], table)
    assert sum(issubclass(w.category, CacheWarning) for w in caught) == 2
    monkeypatch.setenv(CACHE_ENV, "off")
    for f in tmp_path.glob("*.npz"):
        f.unlink()
    lf._FIELDS.clear(), lf._TABLES.clear()
    lf.LikelihoodField(grid, 2.0, 3).table(key, fn, dtype=np.float64)
    assert not list(tmp_path.glob("*.npz"))
    lf._FIELDS.clear(), lf._TABLES.clear()


def test_tables_are_made_once_per_process_and_read_only(monkeypatch):
    """A filter built again on the same map (a sweep worker's next run) takes the tables the
    last one made, without building or reading them again; they cannot be written to; the
    memo keeps at most TABLE_CACHE_BYTES (the least recently used dropped)."""
    import stack.amcl.likelihood_field as lf
    from stack.maps.disk_cache import CACHE_ENV

    monkeypatch.setenv(CACHE_ENV, "off")
    data = np.full((40, 60), FREE, dtype=np.int8)
    data[[0, -1], :] = data[:, [0, -1]] = OCCUPIED
    grid = OccupancyGrid(data, 0.05)
    lf._TABLES.clear()
    calls = []

    def fn(d):
        calls.append(1)
        return np.asarray(d, dtype=np.float64) * 2.0

    first, outside = lf.LikelihoodField(grid, 2.0, 1).table(("twice",), fn)
    again, outside_again = lf.LikelihoodField(grid, 2.0, 1).table(("twice",), fn)
    assert again is first and outside_again == outside == 4.0 and len(calls) == 2  # the table, and its value off the map
    assert not first.flags.writeable
    other = lf.LikelihoodField(grid, 1.0, 1).table(("twice",), fn)[0]  # another field: its own table
    assert other is not first and len(calls) == 4
    monkeypatch.setattr(lf, "TABLE_CACHE_BYTES", first.nbytes)
    lf.LikelihoodField(grid, 0.5, 1).table(("twice",), fn)
    assert len(lf._TABLES) == 1
    lf._TABLES.clear()
