"""Worlds built from a nav2 occupancy map (docs/worlds.md, "Map worlds"): occupied cells
merged into few boxes, the lidar sees the map's walls where the map says, the stack gets
the same map, and bad map files and poses off the map's free floor are refused naming the
file and field."""

from __future__ import annotations

import math
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from harness.scenario.loader import ScenarioError, load_scenario
from stack.maps import OccupancyGrid, cast_rays
from twin.geometry import floor_geometry
from twin.map_export import floor_map
from twin.map_world import MAX_MAP_RUNS, map_cells, merge_rectangles
from twin.presets import map_world
from twin.robots import robot_profile
from twin.world_spec import WorldSpecError, load_world_spec

ROOT = Path(__file__).resolve().parents[1]
OFFICE = ROOT / "scenarios" / "maps" / "office" / "map.yaml"
WAREHOUSE = ROOT / "scenarios" / "maps" / "warehouse" / "map.yaml"
MAP_META = ("resolution: 0.05\norigin: [0.0, 0.0, 0.0]\nnegate: 0\noccupied_thresh: 0.65\n"
            "free_thresh: 0.196\nmode: trinary\n")


def slam_like_map(size: int = 400, seed: int = 3) -> np.ndarray:
    """A 20 m x 20 m floor (400 x 400 at 5 cm) as SLAM draws one: rooms, a wall at 30 deg
    (a staircase of cells), round pillars and 0.2 % speckle. Occupied mask, row 0 = smallest y."""
    rng = np.random.default_rng(seed)
    occ = np.zeros((size, size), dtype=bool)
    occ[:4], occ[-4:], occ[:, :4], occ[:, -4:] = True, True, True, True
    for k in range(1, 5):
        occ[k * 80:k * 80 + 3, :] = True  # room walls
        occ[k * 80:k * 80 + 3, 40 + k * 50:58 + k * 50] = False  # doorways
    jj, ii = np.mgrid[0:size, 0:size]
    occ |= np.abs((jj - 30) - np.tan(math.radians(30)) * (ii - 200)) < 2.0
    for cx, cy in ((100, 120), (300, 200), (250, 330)):
        occ |= (ii - cx) ** 2 + (jj - cy) ** 2 < 36
    occ |= rng.random((size, size)) < 0.002
    return occ


def save_mask(occ: np.ndarray, directory: Path) -> Path:
    grid = OccupancyGrid.from_occupied(occ, None, 0.05)
    path = directory / "map.yaml"
    grid.save(path)
    return path


def test_rectangles_cover_exactly_the_occupied_cells_and_stay_few(tmp_path):
    occ = slam_like_map()
    t0 = time.perf_counter()
    rects = merge_rectangles(occ)
    seconds = time.perf_counter() - t0
    covered = np.zeros(occ.shape, dtype=int)
    for i0, j0, i1, j1 in rects:
        covered[j0:j1, i0:i1] += 1
    assert (covered == occ).all()  # every occupied cell once, nothing else
    # goal: hundreds of bodies for a 400 x 400 map, not one per occupied cell
    assert len(rects) <= 1500, len(rects)
    assert len(rects) * 5 <= occ.sum(), (len(rects), int(occ.sum()))
    assert seconds < 2.0


def test_office_world_lidar_agrees_with_its_own_map():
    """What the twin builds from the map is what the map says: the noise-free lidar and a
    ray cast in the same map agree within one cell (as tests/test_map_agrees_with_lidar.py)."""
    from twin.sim import Simulation

    world = map_world(str(OFFICE))
    grid = floor_map(world, world.floors[0])
    assert (grid.data == OccupancyGrid.load(OFFICE).data).all()  # the stack's map is the map
    kobuki = robot_profile("kobuki")
    exact = replace(kobuki, lidar=replace(kobuki.lidar, noise_sigma_near=0.0, noise_sigma_rel=0.0))
    agree = total = 0
    for pose in ((1.0, 5.925, 0.0), (6.9, 6.2, 1.3), (12.0, 5.5, 3.0), (20.5, 9.5, -1.0), (3.0, 5.1, -1.57)):
        with Simulation(world, exact, pose, seed=1) as sim:
            scans = []
            while len(scans) < 2:
                scans += sim.step(0.0, 0.0).scans
            pos, orn = sim.robot.link_pose(exact.lidar.frame_id)
        yaw = math.atan2(2 * (orn[3] * orn[2] + orn[0] * orn[1]), 1 - 2 * (orn[1] ** 2 + orn[2] ** 2))
        scan = scans[-1]
        expected = cast_rays(grid, np.array([[pos[0], pos[1], yaw]]), scan.angles(), scan.range_max)[0]
        measured = scan.ranges.astype(float)
        with np.errstate(invalid="ignore"):
            ok = (np.isinf(expected) & np.isinf(measured)) | (np.abs(measured - expected) <= grid.resolution)
        agree += int(ok.sum())
        total += len(ok)
    assert agree / total >= 0.95, f"{agree / total:.1%}"


def test_map_world_fields_and_clutter_in_the_stacks_map():
    world = map_world(str(WAREHOUSE), {"wall_height": 3.0, "wall_colour": [0.2, 0.3, 0.4],
                                       "clutter": [{"kind": "box", "centre": [3.0, 3.8]},
                                                   {"kind": "bin", "centre": [3.0, 7.2], "in_map": False}]})
    g = floor_geometry(world, 1)
    walls = [b for b in g.boxes if b.kind == "wall"]
    assert len(walls) == len(map_cells(WAREHOUSE).walls)
    assert all(b.half_extents[2] == 1.5 and b.rgba == (0.2, 0.3, 0.4, 1.0) for b in walls)
    grid, plain = floor_map(world, 1), OccupancyGrid.load(WAREHOUSE)
    changed = grid.data != plain.data
    ij = grid.world_to_cell([[3.0, 3.8], [3.0, 7.2]])
    assert grid.is_occupied(ij).tolist() == [True, False]  # the box is in the map, the bin is not
    assert changed.sum() == 100  # 0.5 m x 0.5 m at 5 cm
    assert world.name == "warehouse" and world.floors == (1,)


def write_map(tmp_path: Path, meta: str, image: bytes | None, image_name: str = "m.pgm") -> Path:
    if image is not None:
        (tmp_path / image_name).write_bytes(image)
    path = tmp_path / "bad.yaml"
    path.write_text(f"image: {image_name}\n" + meta)
    return path


GOOD_PGM = b"P5\n4 4\n255\n" + bytes([0, 0, 0, 0, 0, 254, 254, 0, 0, 254, 254, 0, 0, 0, 0, 0])


@pytest.mark.parametrize("meta, image, field", [
    (MAP_META, None, "image"),  # missing image
    (MAP_META.replace("0.05", "-0.05"), GOOD_PGM, "resolution"),
    (MAP_META.replace("0.05", "0"), GOOD_PGM, "resolution"),
    (MAP_META, b"P5\n6000 6000\n255\n", "image"),  # 36 M cells: beyond MAX_CELLS, refused from the header
    (MAP_META, b"P5\n4 4\n255\n\x00\x01", "image"),  # truncated
    (MAP_META, b"P5\nfour 4\n255\n", "image"),  # unreadable header
    (MAP_META, b"P5\n4 4\n255\n" + bytes([254] * 16), "image"),  # no walls at all
    (MAP_META.replace("[0.0, 0.0, 0.0]", "[2000.0, 0.0, 0.0]"), GOOD_PGM, "origin"),  # beyond MAX_WORLD_EXTENT
])
def test_bad_map_files_are_refused_naming_file_and_field(tmp_path, meta, image, field):
    path = write_map(tmp_path, meta, image)
    with pytest.raises(WorldSpecError) as err:
        map_world(str(path))
    text = str(err.value)
    assert "field 'map.file'" in text and f"{path}: field '{field}'" in text, text


def test_too_fragmented_map_is_refused(tmp_path):
    side = int(math.sqrt(2 * MAX_MAP_RUNS)) + 40
    checker = (np.add.outer(np.arange(side), np.arange(side)) % 2).astype(bool)
    with pytest.raises(WorldSpecError, match=r"field 'image'.*MAX_MAP_RUNS"):
        map_world(str(save_mask(checker, tmp_path)))


def test_world_spec_file_names_its_map_relative_to_itself(tmp_path):
    (tmp_path / "maps").mkdir()
    save_mask(slam_like_map(100), tmp_path / "maps")
    spec = tmp_path / "building.yaml"
    spec.write_text("name: b\nfloors: [3]\nmap:\n  file: maps/map.yaml\n  plates:\n"
                    "    - {text: '301', x: 2.0, y: 3.99, yaw_deg: -90}\n")
    world = load_world_spec(spec)
    assert Path(world.map.file) == tmp_path / "maps" / "map.yaml"
    (plate,) = floor_geometry(world, 3).texts
    assert (plate.text, plate.floor, plate.kind) == ("301", 3, "door")
    spec.write_text("name: b\nmap: {file: maps/map.yaml, plates: [{text: '301', x: 2.0, y: 2.5, yaw_deg: -90}]}\n")
    with pytest.raises(WorldSpecError, match=r"map.plates\[0\]': no wall behind the plate"):
        load_world_spec(spec)
    spec.write_text("name: b\nfloors: [1, 2]\nmap: maps/map.yaml\n")
    with pytest.raises(WorldSpecError, match="field 'floors': a map world is one floor"):
        load_world_spec(spec)


SCENARIO = """name: office
world:
  map: {map}
robot: {{name: kobuki}}
start:
  pose: {{x: {x}, y: {y}}}
script:
  - wait: {{duration: 1.0}}
expect:
  run:
    - {{metric: final_position_error, "<=": 0.1, unit: m, source: goal}}
"""


def test_scenario_map_is_relative_to_the_scenario_and_the_start_must_be_on_free_floor(tmp_path):
    rel = Path("..") / OFFICE.relative_to(ROOT)
    (tmp_path / "s").mkdir()
    scenario = tmp_path / "s" / "x.yaml"
    scenario.write_text(SCENARIO.format(map=OFFICE, x=1.0, y=5.925))
    assert load_scenario(scenario).world.build().map.file == str(OFFICE)
    for x, y, why in ((1.0, 3.0, "not on the free floor"),  # behind the corridor's south wall: unknown cells
                      (1.0, 5.05, "in a wall")):  # its rim in the south wall
        scenario.write_text(SCENARIO.format(map=OFFICE, x=x, y=y))
        with pytest.raises(ScenarioError, match=f"x.yaml:6: field 'start.pose': .*{why}"):
            load_scenario(scenario)
    scenario.write_text(SCENARIO.format(map=rel / "missing.yaml", x=1.0, y=5.925))
    with pytest.raises(ScenarioError, match=r"x.yaml:3: field 'world.map': .*missing.yaml: cannot read"):
        load_scenario(scenario)


def test_map_world_round_trips_and_overrides_are_located(tmp_path):
    from twin.world_spec import spec_to_dict, world_spec_from_dict

    world = load_world_spec(OFFICE.parent / "building.yaml")
    clutter = {"clutter": [{"kind": "bench", "centre": [5.0, 6.0], "in_map": False}]}
    assert world_spec_from_dict(spec_to_dict(world)) == world
    with_clutter = map_world(str(OFFICE), clutter)
    assert world_spec_from_dict(spec_to_dict(with_clutter)) == with_clutter
    scenario = tmp_path / "x.yaml"
    scenario.write_text(SCENARIO.format(map=OFFICE, x=1.0, y=5.925).replace(
        "robot:", "  overrides:\n    clutter:\n      - {kind: sofa, centre: [5.0, 6.0]}\nrobot:"))
    with pytest.raises(ScenarioError, match=r"x.yaml:6: field 'world.overrides.clutter\[0\].kind': one of box"):
        load_scenario(scenario)


def test_office_text_mcl_scenario_builds_the_office_of_building_yaml():
    """The scenario writes the office inline (a scenario names no world spec file): the same world."""
    scenario = load_scenario(ROOT / "scenarios" / "map_office_text_mcl_global.yaml")
    assert scenario.world.build() == load_world_spec(OFFICE.parent / "building.yaml")
