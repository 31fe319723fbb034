"""Tests of stack.maps: nav2 map file I/O, grid geometry and exact ray casting."""

from __future__ import annotations


import cv2
import numpy as np
import pytest
import yaml

from stack.maps import (FREE, OCCUPIED, UNKNOWN, MapFormatError, OccupancyGrid, cast_rays,
                        cast_rays_reference)
from stack.maps.occupancy_grid import SAVE_FREE_THRESH

EXACT = 1e-9  # cast_rays vs the (exact) reference: both are exact up to rounding


# ---------------------------------------------------------------------- helpers
def random_grid(rng, shape=(50, 60), resolution=0.1, origin=(-2.3, 1.7, 0.0),
                p_occupied=0.1, p_unknown=0.1) -> OccupancyGrid:
    draw = rng.random(shape)
    data = np.full(shape, FREE, dtype=np.int8)
    data[draw < p_occupied + p_unknown] = UNKNOWN
    data[draw < p_occupied] = OCCUPIED
    return OccupancyGrid(data, resolution, origin)


def write_pgm(path, rows, maxval=255):
    """Binary PGM from image rows (top row first)."""
    rows = np.asarray(rows)
    dtype = np.uint8 if maxval <= 255 else np.dtype(">u2")
    header = f"P5\n# hand-made\n{rows.shape[1]} {rows.shape[0]}\n{maxval}\n".encode()
    path.write_bytes(header + rows.astype(dtype).tobytes())


def write_map_yaml(tmp_path, name="map.yaml", **overrides):
    """A valid map YAML (image map.pgm) with `overrides`; a value of None drops the key."""
    fields = {"image": "map.pgm", "mode": "trinary", "resolution": 0.05,
              "origin": [0.0, 0.0, 0.0], "negate": 0, "occupied_thresh": 0.65,
              "free_thresh": 0.25}
    fields.update(overrides)
    fields = {k: v for k, v in fields.items() if v is not None}
    path = tmp_path / name
    path.write_text(yaml.safe_dump(fields, sort_keys=False))
    return path


def read_pgm(path):
    """Parse the P5 PGM written by save() by hand: (header fields, pixel rows)."""
    raw = path.read_bytes()
    magic, width, height, maxval, pixels = raw.split(maxsplit=4)
    assert magic == b"P5"
    width, height = int(width), int(height)
    assert len(pixels) == width * height
    return int(maxval), np.frombuffer(pixels, np.uint8).reshape(height, width)


# ---------------------------------------------------------------------- save / load
def test_round_trip_preserves_data_resolution_origin(tmp_path):
    grid = random_grid(np.random.default_rng(1), shape=(37, 53), resolution=0.05,
                       origin=(-12.35, 4.2, 0.0))
    grid.save(tmp_path / "site.yaml")
    loaded = OccupancyGrid.load(tmp_path / "site.yaml")
    np.testing.assert_array_equal(loaded.data, grid.data)
    assert loaded.data.dtype == np.int8
    assert loaded.resolution == grid.resolution
    assert loaded.origin == grid.origin


def test_saved_files_follow_map_saver(tmp_path):
    # 4 x 3 cells of 0.5 m from (1, -2); one occupied cell containing (2.3, -0.6), i.e.
    # column 2, row 2 = the top row; one unknown cell at column 0, row 0 (bottom-left).
    mask_occ = np.zeros((3, 4), bool)
    mask_free = np.ones((3, 4), bool)
    grid = OccupancyGrid.from_occupied(mask_occ, mask_free, 0.5, (1.0, -2.0, 0.0))
    i, j = grid.world_to_cell([2.3, -0.6])
    assert (i, j) == (2, 2)
    grid.data[j, i] = OCCUPIED
    grid.data[0, 0] = UNKNOWN
    image_path = grid.save(tmp_path / "office.yaml")

    assert image_path == tmp_path / "office.pgm"
    maxval, pixels = read_pgm(image_path)
    assert maxval == 255
    expected = np.full((3, 4), 254)
    expected[0, 2] = 0  # top image row = largest y
    expected[2, 0] = 205  # bottom image row = smallest y
    np.testing.assert_array_equal(pixels, expected)

    meta = yaml.safe_load((tmp_path / "office.yaml").read_text())
    assert meta == {"image": "office.pgm", "mode": "trinary", "resolution": 0.5,
                    "origin": [1.0, -2.0, 0.0], "negate": 0, "occupied_thresh": 0.65,
                    "free_thresh": SAVE_FREE_THRESH}


def test_saved_free_thresh_keeps_unknown_pixels_unknown():
    # map_server: p = 1 - 205/255 must not be < free_thresh, while 254 must be.
    assert not 1.0 - 205 / 255 < SAVE_FREE_THRESH
    assert 1.0 - 254 / 255 < SAVE_FREE_THRESH


def test_load_with_nav2_default_free_thresh_reads_205_as_free(tmp_path):
    # Exactly nav2's behaviour for a map_saver default YAML (free_thresh 0.25).
    write_pgm(tmp_path / "map.pgm", [[0, 205, 254]])
    grid = OccupancyGrid.load(write_map_yaml(tmp_path, free_thresh=0.25))
    np.testing.assert_array_equal(grid.data, [[OCCUPIED, FREE, FREE]])


def test_load_flips_rows_and_reads_relative_and_absolute_image(tmp_path):
    (tmp_path / "maps").mkdir()
    write_pgm(tmp_path / "maps" / "map.pgm", [[0, 254], [254, 205]])
    grid = OccupancyGrid.load(write_map_yaml(tmp_path / "maps", origin=[1.5, -2, 0],
                                             free_thresh=0.196))
    np.testing.assert_array_equal(grid.data, [[FREE, UNKNOWN], [OCCUPIED, FREE]])
    assert grid.origin == (1.5, -2.0, 0.0)
    absolute = write_map_yaml(tmp_path, image=str(tmp_path / "maps" / "map.pgm"),
                              free_thresh=0.196)
    np.testing.assert_array_equal(OccupancyGrid.load(absolute).data, grid.data)


def test_load_negate(tmp_path):
    # negate 1: p = value / 255. 0 -> 0 free, 254 -> occupied, 205 (p 0.80) occupied,
    # 100 (p 0.39) unknown.
    write_pgm(tmp_path / "map.pgm", [[0, 254, 205, 100]])
    grid = OccupancyGrid.load(write_map_yaml(tmp_path, negate=1))
    np.testing.assert_array_equal(grid.data, [[FREE, OCCUPIED, OCCUPIED, UNKNOWN]])


def test_load_thresholds_compare_like_nav2(tmp_path):
    # nav2 computes p = 1.0 - value / 255: for 204 that is 0.19999999999999996 < 0.2.
    write_pgm(tmp_path / "map.pgm", [[204]])
    grid = OccupancyGrid.load(write_map_yaml(tmp_path, free_thresh=0.2))
    assert grid.data[0, 0] == FREE


def test_load_scale(tmp_path):
    # p = 1 - v/255: 0 -> 1 occupied, 255 -> 0 free, 128 -> 0.498 ->
    # rint((0.498 - 0.25) / 0.4 * 100) = 62, 166 (p 0.349) -> 25, 77 (p 0.698) occupied.
    write_pgm(tmp_path / "map.pgm", [[0, 255, 128, 166, 77]])
    grid = OccupancyGrid.load(write_map_yaml(tmp_path, mode="scale"))
    np.testing.assert_array_equal(grid.data, [[100, 0, 62, 25, 100]])


def test_load_scale_png_alpha_is_unknown(tmp_path):
    bgra = np.array([[[0, 0, 0, 255], [0, 0, 0, 254], [255, 255, 255, 0],
                      [128, 128, 128, 255]]], np.uint8)
    assert cv2.imwrite(str(tmp_path / "map.png"), bgra)
    grid = OccupancyGrid.load(write_map_yaml(tmp_path, image="map.png", mode="scale"))
    np.testing.assert_array_equal(grid.data, [[OCCUPIED, UNKNOWN, UNKNOWN, 62]])


def test_load_trinary_png_averages_alpha(tmp_path):
    # nav2 averages alpha in: opaque white is free, transparent white has mean 191.25,
    # p = 0.25, which is not below free_thresh 0.25 -> unknown; colour is averaged.
    bgra = np.array([[[255, 255, 255, 255], [255, 255, 255, 0], [0, 0, 255, 255]]],
                    np.uint8)
    assert cv2.imwrite(str(tmp_path / "map.png"), bgra)
    grid = OccupancyGrid.load(write_map_yaml(tmp_path, image="map.png"))
    # [0, 0, 255] opaque: mean of B, G, R, A = 127.5 -> p = 0.5 -> unknown.
    np.testing.assert_array_equal(grid.data, [[FREE, UNKNOWN, UNKNOWN]])


@pytest.mark.parametrize("negate", [0, 1])
def test_load_raw(tmp_path, negate):
    write_pgm(tmp_path / "map.pgm", [[0, 50, 100, 101, 255]])
    grid = OccupancyGrid.load(write_map_yaml(tmp_path, mode="raw", negate=negate))
    np.testing.assert_array_equal(grid.data, [[0, 50, 100, UNKNOWN, UNKNOWN]])


def test_load_pgm_uses_maxval(tmp_path):
    write_pgm(tmp_path / "map.pgm", [[0, 1000, 800]], maxval=1000)
    grid = OccupancyGrid.load(write_map_yaml(tmp_path))
    np.testing.assert_array_equal(grid.data, [[OCCUPIED, FREE, FREE]])


def test_load_accepts_exponent_floats(tmp_path):
    write_pgm(tmp_path / "map.pgm", [[0]])
    path = tmp_path / "map.yaml"
    path.write_text("image: map.pgm\nresolution: 5e-2\norigin: [0, 0, 0]\nnegate: false\n"
                    "occupied_thresh: 0.65\nfree_thresh: 0.25\n")
    assert OccupancyGrid.load(path).resolution == 0.05


@pytest.mark.parametrize("overrides, field, detail", [
    ({"resolution": None}, "resolution", "missing"),
    ({"resolution": -1}, "resolution", "must be a positive number, got -1"),
    ({"resolution": "fine"}, "resolution", "got 'fine'"),
    ({"image": "nowhere.pgm"}, "image", "nowhere.pgm"),
    ({"image": None}, "image", "missing"),
    ({"origin": [0.0, 0.0]}, "origin", "3 numbers"),
    ({"origin": [0.0, 0.0, 0.5]}, "origin", "yaw must be 0"),
    ({"negate": 2}, "negate", "got 2"),
    ({"negate": None}, "negate", "missing"),
    ({"occupied_thresh": 1.5}, "occupied_thresh", "[0, 1], got 1.5"),
    ({"free_thresh": -0.1}, "free_thresh", "[0, 1], got -0.1"),
    ({"free_thresh": 0.7}, "free_thresh", "below occupied_thresh"),
    ({"mode": "fancy"}, "mode", "got 'fancy'"),
])
def test_load_errors_name_file_and_field(tmp_path, overrides, field, detail):
    write_pgm(tmp_path / "map.pgm", [[0, 254]])
    path = write_map_yaml(tmp_path, **overrides)
    with pytest.raises(MapFormatError) as info:
        OccupancyGrid.load(path)
    message = str(info.value)
    assert message.startswith(f"{path}: field '{field}': ")
    assert detail in message
    assert isinstance(info.value, ValueError)


def test_load_errors_for_bad_files(tmp_path):
    with pytest.raises(MapFormatError, match="missing.yaml"):
        OccupancyGrid.load(tmp_path / "missing.yaml")
    (tmp_path / "map.pgm").write_bytes(b"not an image")
    with pytest.raises(MapFormatError, match="field 'image': cannot decode"):
        OccupancyGrid.load(write_map_yaml(tmp_path))
    (tmp_path / "map.pgm").write_bytes(b"P5\n4 4\n255\n\x00")
    with pytest.raises(MapFormatError, match="field 'image': .*truncated"):
        OccupancyGrid.load(write_map_yaml(tmp_path))
    list_yaml = tmp_path / "list.yaml"
    list_yaml.write_text("- 1\n- 2\n")
    with pytest.raises(MapFormatError, match="list.yaml: must be a YAML mapping"):
        OccupancyGrid.load(list_yaml)


# ---------------------------------------------------------------------- geometry
def test_constructor_validation():
    with pytest.raises(ValueError, match="yaw must be 0"):
        OccupancyGrid(np.zeros((2, 2), np.int8), 0.1, (0.0, 0.0, 0.1))
    with pytest.raises(ValueError, match="resolution"):
        OccupancyGrid(np.zeros((2, 2), np.int8), 0.0)
    with pytest.raises(ValueError, match="data values"):
        OccupancyGrid(np.full((2, 2), 101), 0.1)
    with pytest.raises(ValueError, match="both occupied and free"):
        OccupancyGrid.from_occupied(np.ones((2, 2), bool), np.ones((2, 2), bool), 0.1)


def test_from_occupied_and_masks():
    occ = np.array([[True, False, False]])
    free = np.array([[False, True, False]])
    grid = OccupancyGrid.from_occupied(occ, free, 0.1, (0.0, 0.0, 0.0))
    np.testing.assert_array_equal(grid.data, [[OCCUPIED, FREE, UNKNOWN]])
    assert (grid.width, grid.height) == (3, 1)
    np.testing.assert_array_equal(grid.occupied_mask, occ)
    np.testing.assert_array_equal(grid.free_mask, free)
    np.testing.assert_array_equal(grid.unknown_mask, [[False, False, True]])
    np.testing.assert_array_equal(grid.is_occupied([[0, 0], [1, 0], [-1, 0], [0, 1]]),
                                  [True, False, False, False])
    np.testing.assert_array_equal(grid.is_free([[1, 0], [2, 0], [3, 0]]),
                                  [True, False, False])


def test_world_to_cell_and_back():
    rng = np.random.default_rng(2)
    grid = random_grid(rng, shape=(40, 70), resolution=0.05, origin=(-3.3, 7.1, 0.0))
    ij = np.stack([rng.integers(-5, 75, 500), rng.integers(-5, 45, 500)], axis=-1)
    centres = grid.cell_to_world(ij)
    np.testing.assert_array_equal(grid.world_to_cell(centres), ij)
    xy = rng.uniform([-4, 6], [1, 10], size=(20, 25, 2))
    cells = grid.world_to_cell(xy)
    assert cells.shape == (20, 25, 2) and np.issubdtype(cells.dtype, np.integer)
    assert np.all(np.abs(grid.cell_to_world(cells) - xy) <= grid.resolution / 2 + 1e-12)
    np.testing.assert_array_equal(grid.contains([[0, 0], [69, 39], [70, 0], [0, -1]]),
                                  [True, True, False, False])
    np.testing.assert_array_equal(grid.world_to_cell([-3.3, 7.1]), [0, 0])
    np.testing.assert_allclose(grid.cell_to_world([0, 0]), [-3.275, 7.125])


# ---------------------------------------------------------------------- ray casting
def test_cast_rays_matches_reference_on_random_map():
    rng = np.random.default_rng(3)
    grid = random_grid(rng)  # 60 x 50 cells of 0.1 m from (-2.3, 1.7)
    n_poses, max_range = 200, 4.0
    # Poses over the map and a 1 m margin around it (rays entering from outside).
    low = np.array([-2.3 - 1.0, 1.7 - 1.0])
    high = np.array([-2.3 + 6.0 + 1.0, 1.7 + 5.0 + 1.0])
    poses = np.column_stack([rng.uniform(low, high, size=(n_poses, 2)),
                             rng.uniform(-np.pi, np.pi, n_poses)])
    beams = np.linspace(-np.pi, np.pi, 36, endpoint=False)

    with np.errstate(all="raise"):
        ranges = cast_rays(grid, poses, beams, max_range)
    reference = np.array([cast_rays_reference(grid, p, beams, max_range) for p in poses])

    assert ranges.shape == (n_poses, 36) and ranges.dtype == np.float64
    np.testing.assert_array_equal(np.isinf(ranges), np.isinf(reference))
    finite = np.isfinite(reference)
    np.testing.assert_allclose(ranges[finite], reference[finite], rtol=0, atol=EXACT)
    # The case mix is meaningful: hits, misses, and poses inside occupied cells.
    assert 0.3 < finite.mean() < 0.9
    assert (reference == 0).any() and (reference > 1.0).any()
    assert ((ranges > 0) & finite).sum() > 2000


def wall_grid(wall_col=30, shape=(20, 40), resolution=0.25, origin=(-1.0, -2.0, 0.0)):
    """Free map with an occupied column `wall_col`; binary-exact numbers."""
    occ = np.zeros(shape, bool)
    occ[:, wall_col] = True
    return OccupancyGrid.from_occupied(occ, None, resolution, origin)


def test_wall_ahead_range_is_exact():
    grid = wall_grid()  # wall column 30: x in [6.5, 6.75)
    wall_x = -1.0 + 30 * 0.25
    x0, y0 = 0.125, 0.3
    with np.errstate(all="raise"):
        ranges = cast_rays(grid, [[x0, y0, 0.0]], [0.0], max_range=10.0)
    assert ranges[0, 0] == wall_x - x0  # 6.375, to the cell boundary, not its centre
    # The same wall seen along +x from a heading of pi/2 with a beam at -pi/2.
    ranges = cast_rays(grid, [[x0, y0, np.pi / 2]], [-np.pi / 2], max_range=10.0)
    assert ranges[0, 0] == pytest.approx(wall_x - x0, abs=1e-12)


def test_axis_rays_and_max_range():
    res = 0.05
    occ = np.zeros((80, 60), bool)
    occ[70, :] = True  # wall y in [-2 + 70 * res, ...) = [1.5, 1.55)
    occ[:, 5] = True  # wall x in [-1 + 5 * res, ...) = [-0.75, -0.7)
    grid = OccupancyGrid.from_occupied(occ, None, res, (-1.0, -2.0, 0.0))
    pose = [[0.2, 0.1, 0.0]]
    beams = [0.0, np.pi / 2, np.pi, -np.pi / 2]
    with np.errstate(all="raise"):
        ranges = cast_rays(grid, pose, beams, max_range=5.0)[0]
    # +x leaves the map at x = 2.0, -x hits the wall's right side x = -0.7,
    # +y hits y = 1.5, -y leaves the map at y = -2.
    np.testing.assert_allclose(ranges, [np.inf, 1.4, 0.9, np.inf], atol=1e-12)
    assert np.isinf(cast_rays(grid, pose, [np.pi / 2], max_range=1.3)[0, 0])
    assert cast_rays(grid, pose, [np.pi / 2], max_range=1.5)[0, 0] == pytest.approx(1.4)


def test_rays_that_hit_nothing_are_inf():
    free = OccupancyGrid.from_occupied(np.zeros((30, 30), bool), None, 0.1)
    rng = np.random.default_rng(4)
    poses = np.column_stack([rng.uniform(0, 3, (10, 2)), rng.uniform(-3, 3, 10)])
    beams = np.linspace(0, 2 * np.pi, 17)
    assert np.isinf(cast_rays(free, poses, beams, 10.0)).all()
    # Unknown cells let rays through: a wall of unknown cells does not stop them.
    data = np.zeros((30, 30), np.int8)
    data[:, 20] = UNKNOWN
    unknown_wall = OccupancyGrid(data, 0.1)
    assert np.isinf(cast_rays(unknown_wall, [[0.55, 1.55, 0.0]], [0.0], 10.0)).all()


def test_pose_inside_occupied_cell_gives_zero():
    grid = wall_grid()
    beams = np.linspace(-np.pi, np.pi, 12, endpoint=False)
    ranges = cast_rays(grid, [[6.6, 0.0, 0.3]], beams, 5.0)
    np.testing.assert_array_equal(ranges, 0.0)


def test_pose_off_map_sees_the_map():
    grid = wall_grid(wall_col=0)  # wall at the map's left edge x = -1
    ranges = cast_rays(grid, [[-2.0, 0.0, 0.0]], [0.0, np.pi, np.pi / 2], 5.0)[0]
    assert ranges[0] == 1.0
    assert np.isinf(ranges[1:]).all()  # looking away from / past the map
    assert np.isinf(cast_rays(grid, [[-2.0, 0.0, 0.0]], [0.0], 0.9)).all()


def test_cast_rays_input_validation():
    grid = wall_grid()
    with pytest.raises(ValueError, match="poses"):
        cast_rays(grid, [0.0, 0.0, 0.0], [0.0], 1.0)
    with pytest.raises(ValueError, match="max_range"):
        cast_rays(grid, [[0.0, 0.0, 0.0]], [0.0], np.inf)
    assert cast_rays(grid, np.zeros((0, 3)), [0.0, 1.0], 1.0).shape == (0, 2)


def test_digest_names_the_content():
    """The key of every table made from a map: the same cells, resolution and origin give the
    same digest whatever the array's layout; any of them changed gives another."""
    data = np.zeros((30, 40), dtype=np.int8)
    data[5, 7] = 100
    grid = OccupancyGrid(data, 0.05, (1.0, -2.0, 0.0))
    same = OccupancyGrid(np.asfortranarray(data.copy()), 0.05, (1.0, -2.0, 0.0))
    assert grid.digest() == same.digest()
    moved = data.copy()
    moved[5, 8] = 100
    others = [OccupancyGrid(moved, 0.05, (1.0, -2.0, 0.0)), OccupancyGrid(data, 0.1, (1.0, -2.0, 0.0)),
              OccupancyGrid(data, 0.05, (1.0, -2.05, 0.0)), OccupancyGrid(data.reshape(40, 30), 0.05, (1.0, -2.0, 0.0))]
    assert len({grid.digest()} | {g.digest() for g in others}) == 5
