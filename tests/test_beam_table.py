"""The beam model's range table (stack/maps/expected_ranges.py's stencil build,
stack/maps/range_lookup.py, stack/amcl/beam_model.py) against exact ray casting.

The maps are test_amcl's room (6 x 4 m, 5 cm cells); its table (720 directions, 6 m) is
built once by stencil in about a second and shared through the memory cache.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from test_amcl import make_scan, room, run_tracking

from harness.cli import main
from stack.amcl.beam_model import TABLE_DIRECTIONS, TABLE_RANGE_RESOLUTION, BeamModel
from stack.amcl.scan import scan_beams
from stack.maps import OccupancyGrid, cast_rays
from stack.maps import expected_ranges
from stack.maps.expected_ranges import TableTooLarge, expected_range_table, table_bytes_estimate
from stack.maps import range_lookup
from stack.maps.range_lookup import RangeLookup
from stack.registry import create_localizer

RANGE_MAX = 6.0
NAV2 = dict(z_hit=0.5, z_short=0.05, z_max=0.05, z_rand=0.5, sigma_hit=0.2, lambda_short=0.1)


@pytest.fixture(scope="module")
def grid():
    return room()


@pytest.fixture(scope="module")
def table(grid):
    return expected_range_table(grid, grid.resolution, TABLE_DIRECTIONS, RANGE_MAX, TABLE_RANGE_RESOLUTION)


def quantised(table, r: np.ndarray) -> np.ndarray:
    """cast_rays ranges -> the table's codes."""
    return np.where(np.isfinite(r), np.minimum(np.rint(np.nan_to_num(r, posinf=0.0) / table.range_resolution),
                                               table.max_range_code), table.no_hit_code).astype(np.int64)


def diagonal(direction_index: np.ndarray) -> np.ndarray:
    """Directions at an odd multiple of 45 deg: from a cell centre such a ray passes exactly
    through cell corners, where which of two cells it tests is decided by rounding."""
    return np.mod(direction_index, TABLE_DIRECTIONS // 8) == 0


def test_stencil_build_equals_casting_from_every_cell_centre(grid, table):
    cells = np.arange(0, table.lattice.n_cells, 17)
    centres = table.lattice.centres()[cells]
    directions = np.arange(TABLE_DIRECTIONS) * table.direction_step
    cast = quantised(table, cast_rays(grid, np.column_stack([centres, np.zeros(len(cells))]), directions, RANGE_MAX))
    diff = np.abs(table.codes[:, cells].T.astype(np.int64) - cast)  # (cells, directions)
    assert diff[:, ~diagonal(np.arange(TABLE_DIRECTIONS))].max() <= 1  # the entry distance's rounding to 1 cm
    assert np.mean(diff > 1) < 1e-3  # corner contacts on the diagonals only


def test_lookup_reads_the_entry_at_a_centre_and_corrects_an_offset_along_the_ray(grid, table):
    lookup = RangeLookup(grid, table)
    rng = np.random.default_rng(3)
    cells = rng.integers(0, table.lattice.n_cells, 300)
    d = rng.integers(0, TABLE_DIRECTIONS, 300)
    d = d[~diagonal(d)]
    cells = cells[: len(d)]
    centres = table.lattice.centres()[cells]
    angle = d * table.direction_step
    at_centre = lookup.codes(centres[:, 0], centres[:, 1], 0.0, angle)
    assert np.array_equal(at_centre, table.codes[d, cells])
    # moved 2 cm along the ray, forward or back: still in the cell, on the table's ray
    shift = rng.choice([-0.02, 0.02], len(d))
    x, y = centres[:, 0] + shift * np.cos(angle), centres[:, 1] + shift * np.sin(angle)
    got = lookup.codes(x, y, angle, 0.0)
    cast = quantised(table, np.array([cast_rays(grid, [[xi, yi, a]], [0.0], RANGE_MAX)[0, 0]
                                      for xi, yi, a in zip(x, y, angle, strict=True)]))
    assert np.abs(got - cast).max() <= 1
    assert lookup.last_cast == 0


def test_error_against_casting_from_random_poses_is_within_a_cell(grid, table):
    """What nearest cell and direction leave: the offset across the ray (at most half a cell
    diagonal, 3.5 cm) and the direction's rounding (0.25 deg: 2.6 cm at 6 m) move the ray
    sideways, which changes its range little on a wall it meets squarely and a lot where it
    passes a wall's end. Bounds: the median within half a cell, 90 % within a diagonal."""
    lookup = RangeLookup(grid, table)
    rng = np.random.default_rng(5)
    cells = table.lattice.cells[rng.integers(0, table.lattice.n_cells, 200)]
    xy = np.asarray(table.lattice.origin) + (cells + rng.random(cells.shape)) * grid.resolution
    heading = rng.uniform(-math.pi, math.pi, (200, 1))
    relative = rng.uniform(-math.pi, math.pi, 50)
    got = np.minimum(lookup.codes(xy[:, 0:1], xy[:, 1:2], heading, relative) * table.range_resolution, RANGE_MAX)
    cast = np.stack([cast_rays(grid, [[x, y, h[0]]], relative, RANGE_MAX)[0] for (x, y), h in
                     zip(xy, heading, strict=True)])
    err = np.abs(got - np.where(np.isfinite(cast), cast, RANGE_MAX))
    assert np.median(err) <= grid.resolution / 2
    assert np.percentile(err, 90) <= grid.resolution * math.sqrt(2)


def test_rays_from_cells_the_table_does_not_hold_are_cast():
    occ = np.zeros((40, 60), dtype=bool)
    occ[:2, :] = occ[-2:, :] = occ[:, :2] = occ[:, -2:] = True
    free = ~occ
    free[10:20, 30:40] = False  # unknown
    grid = OccupancyGrid.from_occupied(occ, free, 0.05)
    table = expected_range_table(grid, grid.resolution, 72, 2.0, TABLE_RANGE_RESOLUTION)
    lookup = RangeLookup(grid, table)
    origins = np.array([[0.03, 1.0], [1.75, 0.75], [-0.5, 1.0], [4.0, 1.0], [1.0, 1.0]])  # wall, unknown, off, off, free
    angles = np.linspace(-math.pi, math.pi, 16, endpoint=False)
    got = lookup.codes(origins[:, 0:1], origins[:, 1:2], 0.0, angles)
    assert lookup.last_cast == 4 * len(angles)
    cast = quantised(table, cast_rays(grid, np.column_stack([origins, np.zeros(5)]), angles, 2.0))
    assert np.array_equal(got[:4], cast[:4])
    assert np.all(got[0] == 0)  # inside a wall: 0, as cast_rays
    walls = OccupancyGrid.from_occupied(np.ones((10, 10), dtype=bool), None, 0.05)  # no free cell at all
    none = RangeLookup(walls, expected_range_table(walls, walls.resolution, 72, 2.0, TABLE_RANGE_RESOLUTION))
    assert np.array_equal(none.codes(origins[:, 0:1], origins[:, 1:2], 0.0, angles),
                          quantised(table, cast_rays(walls, np.column_stack([origins, np.zeros(5)]), angles, 2.0)))


def nav2_beam_factor(observed: np.ndarray, expected: np.ndarray, range_max: float) -> np.ndarray:
    """nav2's BeamModel sum, written out: (P, B) expected -> (P,)."""
    z = observed - expected
    pz = NAV2["z_hit"] * np.exp(-z * z / (2 * NAV2["sigma_hit"] ** 2))
    pz = pz + np.where(z < 0, NAV2["z_short"] * NAV2["lambda_short"] * np.exp(-NAV2["lambda_short"] * observed), 0)
    pz = pz + np.where(observed == range_max, NAV2["z_max"], 0) + np.where(observed < range_max,
                                                                           NAV2["z_rand"] / range_max, 0)
    return 1.0 + (pz ** 3).sum(axis=1)


@pytest.mark.parametrize("deskew", [False, True])
def test_beam_model_with_the_table_is_nav2s_sum_over_looked_up_ranges(grid, table, deskew):
    model = BeamModel(grid, **NAV2)
    scan = make_scan(grid, (3.0, 2.0, 1.0), 0.0, beams=90, range_max=RANGE_MAX)
    idx = np.arange(0, 90, 3)
    offsets = np.column_stack([np.linspace(-0.05, 0.0, len(idx)), np.zeros(len(idx)),
                               np.linspace(-0.1, 0.0, len(idx))]) if deskew else None
    beams = scan_beams(scan, idx, (0.05, 0.01, 0.1), RANGE_MAX, 0.05, offsets)
    assert beams.same_origin is not deskew
    rng = np.random.default_rng(2)
    particles = np.column_stack([rng.normal(3.0, 0.2, 50), rng.normal(2.0, 0.2, 50), rng.normal(1.0, 0.2, 50)])
    got = model.likelihoods(particles, beams)
    c, s = np.cos(particles[:, 2:3]), np.sin(particles[:, 2:3])
    ox, oy = beams.origins[:, 0], beams.origins[:, 1]
    codes = RangeLookup(grid, table).codes(particles[:, 0:1] + c * ox - s * oy, particles[:, 1:2] + s * ox + c * oy,
                                           particles[:, 2:3], beams.directions)
    expected = np.minimum(codes * table.range_resolution, RANGE_MAX)  # no hit reads range_max
    # rel: the model tabulates pz^3 in float32
    assert got == pytest.approx(nav2_beam_factor(beams.ranges[None, :], expected, RANGE_MAX), rel=1e-6)
    cast = BeamModel(grid, **NAV2, range_table=False).likelihoods(particles, beams)
    assert np.argmax(got) == np.argmax(cast)
    assert np.corrcoef(np.log(got), np.log(cast))[0, 1] > 0.99


def test_amcl_tracks_with_the_table_as_with_casting(grid):
    params = {"laser_model_type": "beam", "update_min_d": 0.1, "update_min_a": 0.1, "min_particles": 200,
              "max_particles": 1000, "sigma_hit": 0.1, "alpha1": 0.05, "alpha2": 0.05, "alpha3": 0.05, "alpha4": 0.05}
    table_errors, amcl = run_tracking(grid, params)
    assert amcl.sensor.lookup(RANGE_MAX) is not None  # the run read the table
    cast_errors, cast_amcl = run_tracking(grid, {**params, "beam_range_table": False})
    assert cast_amcl.sensor.lookup(RANGE_MAX) is None
    assert len(table_errors) == len(cast_errors) >= 15
    for errors in (table_errors, cast_errors):  # test_amcl's bounds for the tracking run
        assert errors[:, 0].max() < 0.1 and np.degrees(errors[:, 1]).max() < 3.0


def test_a_table_above_the_bound_is_not_built_and_the_model_casts(grid, monkeypatch):
    monkeypatch.setattr(expected_ranges, "_build_codes", lambda *a: pytest.fail("the table was built"))
    expected_ranges.clear_memory_cache()
    model = BeamModel(grid, **NAV2, max_table_bytes=2**20)
    scan = make_scan(grid, (3.0, 2.0, 1.0), 0.0, beams=40, range_max=4.0)
    beams = scan_beams(scan, np.arange(40), (0.05, 0.0, 0.0), 4.0, 0.05)
    particles = np.array([[3.0, 2.0, 1.0], [3.2, 1.9, 1.1]])
    with pytest.warns(UserWarning, match=r"MiB, above the bound of 0.5 MiB; casting every ray instead"):
        got = model.likelihoods(particles, beams)
    assert "720 directions x" in model.table_note and model.table_bytes > 2**20
    assert np.array_equal(got, BeamModel(grid, **NAV2, range_table=False).likelihoods(particles, beams))
    need = table_bytes_estimate(grid, grid.resolution, TABLE_DIRECTIONS)
    assert need > 2**19
    with pytest.raises(TableTooLarge, match="above the bound"):
        expected_range_table(grid, grid.resolution, TABLE_DIRECTIONS, 4.0, max_bytes=need - 1)


def test_the_table_is_cached_on_disk(grid, tmp_path, monkeypatch):
    expected_ranges.clear_memory_cache()
    model = BeamModel(grid, **NAV2, cache_dir=tmp_path)
    first = model.lookup(5.0).table
    assert len(list(tmp_path.glob("expected_ranges_*.npz"))) == 1
    assert BeamModel(grid, **NAV2).lookup(5.0).table is first  # the same process: from memory
    expected_ranges.clear_memory_cache()
    range_lookup.clear_cache()
    monkeypatch.setattr(expected_ranges, "_build_codes", lambda *a: pytest.fail("rebuilt, not loaded"))
    again = BeamModel(grid, **NAV2, cache_dir=tmp_path).lookup(5.0).table
    assert again is not first and np.array_equal(again.codes, first.codes)


def beam_amcl(grid, **params):
    return create_localizer("amcl", grid, {"laser_model_type": "beam", "max_beams": 60, **params},
                            np.random.default_rng(0))


def test_the_amcl_parameter_switches_table_and_exact_casting_with_the_same_likelihoods(grid):
    """`beam_range_table: false` casts every ray (nav2's sum over cast ranges, exactly);
    the default reads the table. Their likelihoods differ only by what the table's ranges
    differ by: per particle at most the sum over its beams of 3 pz_max^2 (z_hit |dr| /
    (sigma sqrt(e)) + z_short lambda_short) -- the slope of the hit term's cube, and the
    short term switching on where a range moved -- and the ranges differ as
    docs/amcl_beam_table.md measures (median under a centimetre)."""
    exact, tabled = beam_amcl(grid, beam_range_table=False), beam_amcl(grid)
    assert exact.sensor.lookup(RANGE_MAX) is None and tabled.sensor.lookup(RANGE_MAX) is not None
    scan = make_scan(grid, (3.0, 2.0, 1.0), 0.0, beams=180, range_max=RANGE_MAX)
    rng = np.random.default_rng(4)
    particles = np.column_stack([rng.normal(3.0, 0.3, 400), rng.normal(2.0, 0.3, 400), rng.normal(1.0, 0.3, 400)])
    got_exact, got_table = exact.scan_likelihoods(particles, scan), tabled.scan_likelihoods(particles, scan)
    beams = exact._beams(scan, None, 0.0)
    observed = beams.ranges[None, :]
    c, s = np.cos(particles[:, 2:3]), np.sin(particles[:, 2:3])
    ox, oy = beams.origins[:, 0], beams.origins[:, 1]
    x, y = particles[:, 0:1] + c * ox - s * oy, particles[:, 1:2] + s * ox + c * oy
    cast = np.stack([cast_rays(grid, np.column_stack([x[:, b], y[:, b], particles[:, 2]]), beams.directions[b:b + 1],
                               RANGE_MAX)[:, 0] for b in range(len(beams.directions))], axis=1)
    cast = np.where(np.isfinite(cast), cast, RANGE_MAX)
    assert got_exact == pytest.approx(nav2_beam_factor(observed, cast, RANGE_MAX), rel=1e-12)
    looked_up = tabled.sensor.lookup(RANGE_MAX)
    table_ranges = np.minimum(looked_up.codes(x, y, particles[:, 2:3], beams.directions)
                              * looked_up.table.range_resolution, RANGE_MAX)
    dr = np.abs(table_ranges - cast)
    assert np.median(dr) <= 0.01 and np.percentile(dr, 99) <= 0.25  # the documented 0.7-0.8 cm / 19-21 cm
    p = NAV2
    pz_max = p["z_hit"] + p["z_short"] * p["lambda_short"] + p["z_max"] + p["z_rand"] / RANGE_MAX
    per_beam = 3 * pz_max ** 2 * (p["z_hit"] * dr / (p["sigma_hit"] * math.sqrt(math.e))
                                  + p["z_short"] * p["lambda_short"] * (dr > 0))
    assert np.all(np.abs(got_table - got_exact) <= per_beam.sum(axis=1) + 1e-6 * got_exact)  # float32 pz^3
    assert np.median(np.abs(got_table / got_exact - 1)) < 0.05
    assert np.argmax(got_table) == np.argmax(got_exact)


BEAM_SCENARIO = """\
name: beam_switch
world: {preset: paper001_corridor}
robot: {name: kobuki}
stack:
  method: amcl
  params:
    laser_model_type: beam
    VALUE
start: {pose: {x: 2.0, y: 0.925, yaw_deg: 0}, initial_pose_known: true}
script:
  - drive: {distance: 0.5, speed: 0.5}
expect:
  run:
    - {metric: final_position_error, "<=": 0.1, unit: m, source: "goal"}
"""


@pytest.mark.parametrize("value, field, problem", [
    ("beam_range_table: 'false'", "beam_range_table", "must be true or false, got 'false'"),
    ("beam_range_table: 0", "beam_range_table", "must be true or false, got 0"),
    ("beam_table_cache_dir: [tables]", "beam_table_cache_dir", "must be a file path, got ['tables']"),
    ("beam_range_tabel: false", "beam_range_tabel", "unknown parameter for method 'amcl' (did you mean "
                                                    "'beam_range_table'?)"),
])
def test_a_bad_beam_table_value_is_refused_naming_the_file_and_field(tmp_path, capsys, value, field, problem):
    path = tmp_path / "beam.yaml"
    path.write_text(BEAM_SCENARIO.replace("VALUE", value))
    assert main(["run", str(path)]) == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err and f"{path}:8: field 'stack.params.{field}': {problem}" in err, err
