"""Map export: the nav2 map written for a world, loaded back from disk, shows the measured
geometry of paper 001's corridor (width, door recesses, spacing) and paper 000's outlines,
the files are in nav2's format, and every landmark sits on its door's face."""

from __future__ import annotations

import math

import numpy as np
import pytest
import yaml

from stack.maps import OccupancyGrid
from harness.cli import main
from twin.map_export import export_map
from twin.presets import preset

RES = 0.05


@pytest.fixture(scope="module")
def corridor_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("paper001")
    export_map(preset("paper001_corridor"), out, resolution=RES)
    return out


@pytest.fixture(scope="module")
def grid(corridor_dir):
    return OccupancyGrid.load(corridor_dir / "map.yaml")


def cell(g: OccupancyGrid, x: float, y: float) -> np.ndarray:
    return g.world_to_cell([x, y])


def value_at(g: OccupancyGrid, x: float, y: float) -> int:
    i, j = cell(g, x, y)
    return int(g.data[j, i])


def runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """(first, last) index of every run of True in a 1-D mask."""
    edges = np.diff(np.concatenate([[0], mask.astype(np.int8), [0]]))
    return list(zip(np.nonzero(edges == 1)[0], np.nonzero(edges == -1)[0] - 1, strict=True))


def recess_runs(g: OccupancyGrid) -> list[tuple[int, int]]:
    """Runs of free cells in the row just beyond the door-side wall face (y in 1.85..2.0)."""
    j = cell(g, 0.0, 1.925)[1]
    return runs(g.free_mask[j])


def free_depth_beyond_face(g: OccupancyGrid, i: int) -> float:
    """Free length in column i above the corridor's door-side face (y = 1.85, FACTS)."""
    j_face = cell(g, 0.0, 1.875)[1]
    return g.free_mask[j_face:, i].sum() * g.resolution


def centre_x(g: OccupancyGrid, run: tuple[int, int]) -> float:
    return float(g.cell_to_world([(run[0] + run[1]) / 2, 0])[0])


# ---------------------------------------------------------------------- paper 001 geometry
def test_corridor_width(grid):
    first, second = recess_runs(grid)[:2]
    i_between = (first[1] + second[0]) // 2
    width = grid.free_mask[:, i_between].sum() * grid.resolution
    assert width == pytest.approx(1.85, abs=grid.resolution)  # FACTS: corridor width 1.85 m


def test_door_and_elevator_recesses(grid):
    found = recess_runs(grid)
    assert len(found) == 11  # ten doors and the elevator (paper 001: eleven text regions)
    depths = [free_depth_beyond_face(grid, (a + b) // 2) for a, b in found]
    doors = [r for r, d in zip(found, depths, strict=True) if d < 0.2]
    elevators = [r for r, d in zip(found, depths, strict=True) if d >= 0.2]
    assert len(doors) == 10 and len(elevators) == 1
    for d in depths:
        if d < 0.2:
            assert d == pytest.approx(0.15, abs=grid.resolution)  # FACTS: door recess 0.15 m
        else:
            assert d == pytest.approx(0.30, abs=grid.resolution)  # two recesses: eq. 5 of paper 001
    spacing = np.diff([centre_x(grid, r) for r in doors])
    np.testing.assert_allclose(spacing, 5.15, atol=grid.resolution)  # FACTS: doors 5.15 m apart


def test_corridor_ends_are_walls_and_outside_is_unknown(grid):
    j_mid = cell(grid, 0.0, 0.925)[1]
    (first, last), = runs(grid.free_mask[j_mid])
    length = (last - first + 1) * grid.resolution
    assert length == pytest.approx(53.20, abs=grid.resolution)  # FACTS: corridor 53.20 m long
    assert grid.occupied_mask[j_mid, first - 1] and grid.occupied_mask[j_mid, last + 1]
    assert grid.data[j_mid, 0] == -1 and grid.data[j_mid, -1] == -1  # beyond the end walls
    i_mid = (first + last) // 2
    assert grid.data[0, i_mid] == -1 and grid.data[-1, i_mid] == -1  # beyond the side walls


# ---------------------------------------------------------------------- file format
def test_map_yaml_has_nav2_keys(corridor_dir):
    meta = yaml.safe_load((corridor_dir / "map.yaml").read_text())
    assert set(meta) == {"image", "resolution", "origin", "negate", "occupied_thresh",
                         "free_thresh", "mode"}
    assert meta["mode"] == "trinary" and meta["resolution"] == RES


def test_pgm_is_binary_trinary(corridor_dir):
    raw = (corridor_dir / "map.pgm").read_bytes()
    magic, width, height, maxval = raw.split(maxsplit=4)[:4]
    assert magic == b"P5" and maxval == b"255"
    pixels = np.frombuffer(raw[-int(width) * int(height):], dtype=np.uint8)
    assert set(np.unique(pixels)) <= {0, 254, 205}
    assert {0, 254, 205} <= set(np.unique(pixels))


# ---------------------------------------------------------------------- landmarks
def load_landmarks(out_dir) -> list[dict]:
    return yaml.safe_load((out_dir / "landmarks.yaml").read_text())["landmarks"]


def test_landmarks_texts(corridor_dir):
    marks = load_landmarks(corridor_dir)
    assert len(marks) == 11
    assert {m["kind"] for m in marks} == {"door", "elevator"}
    # Paper 001: fifth floor, room numbers 5xx, floor sign "5F".
    assert sorted(m["text"] for m in marks if m["kind"] == "door") == [str(500 + k) for k in range(1, 11)]
    assert [m["text"] for m in marks if m["kind"] == "elevator"] == ["5F"]


def assert_on_door_face(g: OccupancyGrid, marks: list[dict]) -> None:
    for m in marks:
        x, y, yaw = m["pose"]["x"], m["pose"]["y"], math.radians(m["pose"]["yaw_deg"])
        front = (x + 0.10 * math.cos(yaw), y + 0.10 * math.sin(yaw))
        behind = (x - 0.05 * math.cos(yaw), y - 0.05 * math.sin(yaw))
        assert value_at(g, *front) == 0, f"{m['text']}: not free in front of the plate"
        assert value_at(g, *behind) == 100, f"{m['text']}: no door leaf behind the plate"


def test_landmarks_on_the_door_face(corridor_dir, grid):
    assert_on_door_face(grid, load_landmarks(corridor_dir))


def test_two_floors_via_cli(tmp_path):
    assert main(["world", "export", "paper001_corridor", "--floors", "4,5", "--out", str(tmp_path)]) == 0
    marks = load_landmarks(tmp_path)
    per_floor = {f: [m for m in marks if m["floor"] == f] for f in (4, 5)}
    assert len(per_floor[4]) == 11 and len(per_floor[5]) == 11
    assert {"4F", "5F"} <= {m["text"] for m in marks}
    assert_on_door_face(OccupancyGrid.load(tmp_path / "map.yaml"), marks)  # same layout on every floor


# ---------------------------------------------------------------------- paper 000 outlines
@pytest.mark.parametrize("name, size", [
    ("paper000_lab", (15.0, 15.0)),       # paper 000 sec. 5.1: 15 m x 15 m
    ("paper000_corridor", (25.0, 7.0)),   # paper 000 sec. 5.1: 25 m x 7 m
])
def test_outline_inner_size_and_furniture(tmp_path, name, size):
    spec = preset(name)
    export_map(spec, tmp_path, resolution=RES)
    g = OccupancyGrid.load(tmp_path / "map.yaml")
    rows, cols = np.nonzero(g.free_mask)
    measured = ((cols.max() - cols.min() + 1) * g.resolution, (rows.max() - rows.min() + 1) * g.resolution)
    assert measured == pytest.approx(size, abs=g.resolution)
    inside = g.occupied_mask[rows.min():rows.max() + 1, cols.min():cols.max() + 1]
    assert inside.sum() > 0  # interior walls and furniture
    assert all(value_at(g, *f.centre) == 100 for f in spec.furniture)  # each piece is an obstacle


def test_coarse_resolution_keeps_width(tmp_path):
    export_map(preset("paper001_corridor"), tmp_path, resolution=0.1)
    g = OccupancyGrid.load(tmp_path / "map.yaml")
    i = cell(g, 1.0, 0.0)[0]  # before the first door's recess
    assert not g.free_mask[cell(g, 1.0, 1.925)[1], i]
    assert g.free_mask[:, i].sum() * g.resolution == pytest.approx(1.85, abs=0.1)  # FACTS
