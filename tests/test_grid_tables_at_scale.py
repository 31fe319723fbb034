"""Paper 000's grid methods on any map at their own resolution (issue 14 part 10): the map
coarsened on load (stack/grid/map_resolution.py), the memory estimated and bounded before
anything is built (stack/grid/memory.py, max_memory_mb), and the tables cached on disk by
default (stack/maps/disk_cache.py: hit, miss, corrupt file, unwritable folder)."""

from __future__ import annotations

import math
import os
import warnings
from pathlib import Path

import numpy as np
import pytest

import stack.grid.angle_histogram as angle_histogram
import stack.maps.expected_ranges as expected_ranges
from stack.grid import table_cache
from stack.grid.map_resolution import coarsen, method_resolution
from stack.grid.memory import MIB, sfml_estimate
from stack.localizer import StackConfigError
from stack.maps import OccupancyGrid, cast_rays
from stack.maps.disk_cache import CACHE_ENV, CacheWarning, cache_dir, default_cache_dir
from stack.maps.occupancy_grid import FREE, OCCUPIED, UNKNOWN
from stack.msgs import Header, LaserScan, Time
from stack.registry import create_localizer

DEG = math.pi / 180


def room(res: float = 0.05) -> OccupancyGrid:
    """A 6 m x 4 m room with a cabinet and a pillar, 0.3 m of unknown around it."""
    w, h = int(round(6.6 / res)), int(round(4.6 / res))
    occ = np.zeros((h, w), bool)

    def box(x0, y0, x1, y1):
        occ[int(round((y0 + 0.3) / res)):int(round((y1 + 0.3) / res)),
            int(round((x0 + 0.3) / res)):int(round((x1 + 0.3) / res))] = True

    for b in ((-0.2, -0.2, 6.2, 0.0), (-0.2, 4.0, 6.2, 4.2), (-0.2, -0.2, 0.0, 4.2), (6.0, -0.2, 6.2, 4.2),
              (1.0, 3.4, 2.6, 4.0), (4.0, 1.5, 4.3, 1.8)):
        box(*b)
    free = np.zeros_like(occ)
    free[int(round(0.3 / res)):int(round(4.3 / res)), int(round(0.3 / res)):int(round(6.3 / res))] = True
    return OccupancyGrid.from_occupied(occ, free & ~occ, res, (-0.3, -0.3, 0.0))


def sick_scan(grid, pose, stamp=0.0) -> LaserScan:
    angles = -90 * DEG + 0.5 * DEG * np.arange(361)
    r = cast_rays(grid, np.array([pose], float), angles, 4.0)[0].astype(np.float32)
    return LaserScan(Header(Time.from_seconds(stamp), "laser_link"), -90 * DEG, 90 * DEG, 0.5 * DEG, 0.0, 0.1, 0.1,
                     4.0, r)


@pytest.fixture(autouse=True)
def fresh_memory_caches():
    table_cache.clear_memory_cache()
    expected_ranges.clear_memory_cache()
    yield
    table_cache.clear_memory_cache()
    expected_ranges.clear_memory_cache()


# ---------------------------------------------------------------------------- coarsening
def coarse_oracle(grid: OccupancyGrid, res: float) -> np.ndarray:
    """Cell by cell: the map cells each coarse cell overlaps (by area), and the rule."""
    r = grid.resolution
    ny, nx = math.ceil(grid.height * r / res - 1e-6), math.ceil(grid.width * r / res - 1e-6)
    out = np.empty((ny, nx), np.int8)
    for j in range(ny):
        for i in range(nx):
            i0, i1 = math.floor(i * res / r + 1e-6), math.ceil((i + 1) * res / r - 1e-6)
            j0, j1 = math.floor(j * res / r + 1e-6), math.ceil((j + 1) * res / r - 1e-6)
            block = grid.data[j0:j1, i0:i1]
            beyond = i1 > grid.width or j1 > grid.height
            if (block >= OCCUPIED).any():
                out[j, i] = OCCUPIED
            elif (block == FREE).all() and not beyond:
                out[j, i] = FREE
            else:
                out[j, i] = UNKNOWN
    return out


@pytest.mark.parametrize("res", [0.1, 0.15, 0.07, 0.2])
def test_coarsening_keeps_every_wall_and_frees_only_all_free_cells(res):
    rng = np.random.default_rng(1)
    data = rng.choice(np.array([FREE, OCCUPIED, UNKNOWN, 50], np.int8), size=(37, 53), p=[0.8, 0.08, 0.1, 0.02])
    grid = OccupancyGrid(data, 0.05, (1.0, -2.0, 0.0))
    coarse = coarsen(grid, res)
    assert coarse.resolution == res and coarse.origin == grid.origin
    assert np.array_equal(coarse.data, coarse_oracle(grid, res))


def test_a_coarsened_map_blocks_every_ray_the_map_blocks():
    grid = room()
    coarse = coarsen(grid, 0.15)
    poses = np.array([[1.0, 1.0, 0.0], [3.0, 2.0, 1.0], [5.0, 3.0, -2.0]])
    angles = np.linspace(-math.pi, math.pi, 90, endpoint=False)
    fine, thick = cast_rays(grid, poses, angles, 8.0), cast_rays(coarse, poses, angles, 8.0)
    assert np.all(np.isfinite(thick)) and np.all(thick <= fine + 0.15 * math.sqrt(2) + 1e-9)


def test_the_method_resolution_divides_the_cell_size():
    grid = room(0.05)
    assert method_resolution(grid, 0.1, None) == 0.05  # a whole multiple: the map as it is
    assert method_resolution(grid, 0.12, None) == pytest.approx(0.06)
    assert method_resolution(room(0.03), 0.1, None) == pytest.approx(0.1 / 3)
    assert method_resolution(grid, 0.2, 0.1) == 0.1
    for wanted, match in ((0.025, "finer than the map"), (0.07, "not a whole multiple")):
        with pytest.raises(ValueError, match=match):
            method_resolution(grid, 0.2, wanted)


def test_sfml_and_markov_work_from_a_map_of_any_resolution():
    grid = room(0.03)  # 10 cm cells are no whole multiple of 3 cm
    scan = sick_scan(grid, (2.0, 1.5, 0.3))
    sfml = create_localizer("sfml", grid, {"table_cache_dir": "off"}, np.random.default_rng(0))
    assert sfml.grid.resolution == pytest.approx(0.1 / 3)
    assert sfml.on_scan(scan) is not None
    markov = create_localizer("markov", grid, {"map_resolution": 0.1, "table_cache_dir": "off"},
                              np.random.default_rng(0))
    assert markov.grid.resolution == 0.1 and markov.on_scan(scan) is not None


# ---------------------------------------------------------------------------- memory
def test_the_estimate_is_the_tables_and_belief_actually_held():
    grid = room()
    loc = create_localizer("sfml", grid, {"table_cache_dir": "off"}, np.random.default_rng(0))
    loc.prepare(sick_scan(grid, (2.0, 1.5, 0.3)).counter_clockwise())
    sg, est = loc.sg, loc.memory
    assert est.table == loc.table_bytes + loc.table.nbytes  # the update's copy + the table
    assert est.belief >= loc.belief.p.nbytes
    # rays per heading step: 4 deg / 0.5 deg = 8; the fans are 8 x 90 directions of float32
    assert est == sfml_estimate(90, sg.nx * sg.ny, 4 * 5, 8)
    assert est.build >= 4 * 8 * 90 * sg.nx * sg.ny


def test_a_lattice_above_the_memory_bound_is_refused_before_anything_is_allocated(monkeypatch):
    grid = room()
    monkeypatch.setattr(angle_histogram, "GridBelief", lambda sg: pytest.fail("the belief was allocated"))
    with pytest.raises(StackConfigError, match=r"max_memory_mb: sfml on \d+ x \d+ cells of 0.1 m x 90 headings "
                                               r"\(map at 0.05 m\) would need \d+ MiB \(belief"):
        create_localizer("sfml", grid, {"max_memory_mb": 1.0}, np.random.default_rng(0))
    import stack.grid.markov as markov
    monkeypatch.setattr(markov.GridMarkov, "_uniform", lambda self: pytest.fail("the belief was allocated"))
    with pytest.raises(StackConfigError, match="max_memory_mb: markov on .* would need"):
        create_localizer("markov", grid, {"max_memory_mb": 0.5}, np.random.default_rng(0))


def test_a_table_whose_build_is_above_the_bound_is_refused_before_it_is_built(monkeypatch):
    grid = room()
    # a bound between what the belief and tables need (over the map's 66 x 46 cells of 10 cm:
    # the check before the lattice exists) and what building the tables needs
    between = (sfml_estimate(90, 66 * 46, 4 * 5, None).peak + 1 * MIB) / MIB
    assert sfml_estimate(90, 66 * 46, 4 * 5, 8).peak > between * MIB
    monkeypatch.setattr(angle_histogram, "build_sfml_table", lambda *a, **k: pytest.fail("the table was built"))
    loc = create_localizer("sfml", grid, {"table_cache_dir": "off", "max_memory_mb": between},
                           np.random.default_rng(0))
    with pytest.raises(StackConfigError, match="max_memory_mb: .*building them"):
        loc.on_scan(sick_scan(grid, (2.0, 1.5, 0.3)))


# ---------------------------------------------------------------------------- the disk cache
def test_the_default_cache_folder_follows_the_environment(monkeypatch, tmp_path):
    monkeypatch.setenv(CACHE_ENV, str(tmp_path / "mine"))
    assert default_cache_dir() == tmp_path / "mine" and cache_dir("") == tmp_path / "mine"
    assert cache_dir(str(tmp_path / "param")) == tmp_path / "param"  # the parameter wins
    assert cache_dir("off") is None
    monkeypatch.setenv(CACHE_ENV, "off")
    assert default_cache_dir() is None
    monkeypatch.delenv(CACHE_ENV)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert default_cache_dir() == tmp_path / "xdg" / "loc_twin"
    monkeypatch.delenv("XDG_CACHE_HOME")
    assert default_cache_dir() == Path.home() / ".cache" / "loc_twin"


def test_this_test_session_never_caches_in_the_users_home():
    folder = default_cache_dir()
    assert os.environ.get(CACHE_ENV) and folder is not None
    assert not folder.resolve().is_relative_to((Path.home() / ".cache").resolve())


COARSE = {"cell_size": 0.2, "heading_step_deg": 8.0}  # small tables: the cache is under test, not SFML


def _sfml(grid, folder):
    return create_localizer("sfml", grid, {**COARSE, "table_cache_dir": str(folder)}, np.random.default_rng(0))


def test_tables_are_cached_on_disk_and_loaded_in_a_new_process(tmp_path, monkeypatch):
    grid, scan = room(), sick_scan(room(), (2.0, 1.5, 0.3)).counter_clockwise()
    first = _sfml(grid, tmp_path)
    first.prepare(scan)
    files = list(tmp_path.glob("sfml_*.npz"))
    assert len(files) == 1 and not list(tmp_path.glob("*.tmp"))  # written whole, no temporary left
    assert f"cached in {files[0]}" in first.take_notes()[0][1]
    table_cache.clear_memory_cache()  # as a new process would start
    monkeypatch.setattr(angle_histogram, "build_sfml_table", lambda *a, **k: pytest.fail("rebuilt, not loaded"))
    again = _sfml(grid, tmp_path)
    again.prepare(scan)
    note = again.take_notes()[0][1]
    assert f"loaded from {files[0]}" in note and "memory estimate" in note
    assert np.array_equal(again.table.features, first.table.features) and again.table.alpha == first.table.alpha
    # another map content, parameter or builder version: another key
    changed = OccupancyGrid(grid.data.copy(), grid.resolution, grid.origin)
    changed.data[30, 30] = OCCUPIED
    key = table_cache.table_key("sfml", grid, first.sg, first.geometry, (0.2, 1.0))
    assert key != table_cache.table_key("sfml", changed, first.sg, first.geometry, (0.2, 1.0))
    assert key != table_cache.table_key("sfml", grid, first.sg, first.geometry, (0.3, 1.0))
    monkeypatch.setattr(table_cache, "_code_digest", lambda: "another builder")
    assert key != table_cache.table_key("sfml", grid, first.sg, first.geometry, (0.2, 1.0))


@pytest.mark.parametrize("damage", ["truncated", "garbage", "other arrays"])
def test_a_corrupt_cache_file_is_rebuilt_with_a_warning(tmp_path, damage):
    grid, scan = room(), sick_scan(room(), (2.0, 1.5, 0.3)).counter_clockwise()
    first = _sfml(grid, tmp_path)
    first.prepare(scan)
    (path,) = tmp_path.glob("sfml_*.npz")
    if damage == "truncated":
        path.write_bytes(path.read_bytes()[: path.stat().st_size // 2])
    elif damage == "garbage":
        raw = bytearray(path.read_bytes())
        raw[1000:1100] = bytes(100)  # inside the features' data: the member's CRC fails
        path.write_bytes(bytes(raw))
    else:
        np.savez(path.with_suffix(""), features=np.zeros((3, 4, 5), np.float32), alpha=0.0, seconds=0.0)
    table_cache.clear_memory_cache()
    again = _sfml(grid, tmp_path)
    with pytest.warns(CacheWarning, match=f"table cache file {path} is .*: rebuilding it"):
        again.prepare(scan)
    assert np.array_equal(again.table.features, first.table.features)
    table_cache.clear_memory_cache()
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # the rebuilt file is whole again
        third = _sfml(grid, tmp_path)
        third.prepare(scan)
    assert "loaded from" in third.take_notes()[0][1]


def test_an_unwritable_cache_folder_keeps_the_table_in_memory_with_a_warning(tmp_path):
    grid, scan = room(), sick_scan(room(), (2.0, 1.5, 0.3)).counter_clockwise()
    blocker = tmp_path / "a_file"
    blocker.write_text("not a folder")
    loc = _sfml(grid, blocker / "cache")
    with pytest.warns(CacheWarning, match="is not writable .*keeping tables in memory only"):
        loc.prepare(scan)
    assert "in memory only" in loc.take_notes()[0][1]
    assert loc.on_scan(sick_scan(grid, (2.0, 1.5, 0.3))) is not None


def test_the_expected_range_table_cache_rebuilds_a_corrupt_file(tmp_path):
    grid = room()
    a = expected_ranges.expected_range_table(grid, 0.1, 90, 4.0, 0.01, cache_dir=tmp_path)
    (path,) = tmp_path.glob("expected_ranges_*.npz")
    path.write_bytes(path.read_bytes()[:100])
    expected_ranges.clear_memory_cache()
    with pytest.warns(CacheWarning, match="rebuilding it"):
        b = expected_ranges.expected_range_table(grid, 0.1, 90, 4.0, 0.01, cache_dir=tmp_path)
    assert np.array_equal(a.codes, b.codes)
    expected_ranges.clear_memory_cache()
    c = expected_ranges.expected_range_table(grid, 0.1, 90, 4.0, 0.01, cache_dir=tmp_path)  # whole again
    assert np.array_equal(a.codes, c.codes)


def test_markov_caches_its_table_in_the_default_folder():
    grid = room()
    loc = create_localizer("markov", grid, COARSE, np.random.default_rng(0))
    loc.on_scan(sick_scan(grid, (2.0, 1.5, 0.3)))
    assert list(default_cache_dir().glob(f"expected_ranges_{loc.table.key}.npz"))
    assert "memory estimate" in loc.take_notes()[0][1]
