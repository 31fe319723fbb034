"""Doors on both walls of a corridor (doors[i].side), open doors swung into the corridor,
and clutter objects: where they are in the geometry, the exported map, the lidar and the
camera (docs/worlds.md)."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest

from twin.geometry import floor_geometry
from twin.map_export import landmarks, rasterise
from twin.presets import preset
from twin.world_spec import WorldSpecError, world_spec_from_dict

CORRIDOR = {"name": "both", "floors": [2], "corridor": {
    "length": 12.0, "width": 2.0, "door_side": "left",
    "doors": [{"position": 3.0}, {"position": 3.0, "side": "right"}, {"position": 8.0, "side": "right", "depth": 0.3}],
    "elevator": {"position": 10.5, "side": "right"}}}


def spec(**corridor) -> dict:
    data = {**CORRIDOR, "corridor": {**CORRIDOR["corridor"], **corridor}}
    return data


def cell(grid, x, y):
    return int(grid.data[grid.world_to_cell([x, y])[1], grid.world_to_cell([x, y])[0]])


def test_doors_on_both_walls_are_recessed_each_in_its_wall():
    world = world_spec_from_dict(CORRIDOR)
    g = floor_geometry(world, 2)
    plates = {t.text: t for t in g.texts}
    assert set(plates) == {"201", "202", "203", "2F"}
    assert plates["201"].centre[1] > 2.0 and plates["201"].facing_yaw == pytest.approx(-math.pi / 2)
    assert plates["202"].centre[1] < 0.0 and plates["202"].facing_yaw == pytest.approx(math.pi / 2)
    assert plates["203"].centre[1] == pytest.approx(-0.3 + 0.002)
    grid = rasterise(g, 0.05)
    for x, y in ((3.0, 2.1), (3.0, -0.1), (8.0, -0.25), (10.5, -0.25)):  # inside each recess: free floor
        assert cell(grid, x, y) == 0, (x, y)
    for x, y in ((5.5, 2.1), (5.5, -0.1), (8.0, -0.32)):  # plain wall, and the deep door's leaf
        assert cell(grid, x, y) == 100, (x, y)
    assert [lm["text"] for lm in landmarks(world)] == ["201", "202", "203", "2F"]


def test_doors_may_face_each_other_but_not_overlap_in_one_wall():
    data = spec(doors=[{"position": 3.0}, {"position": 3.5, "side": "left"}])
    with pytest.raises(WorldSpecError, match=r"corridor.doors\[1\].position': overlaps corridor.doors\[0\].*left wall"):
        world_spec_from_dict(data)
    with pytest.raises(WorldSpecError, match=r"corridor.doors\[0\].side': 'left' or 'right'"):
        world_spec_from_dict(spec(doors=[{"position": 3.0, "side": "both"}]))
    with pytest.raises(WorldSpecError, match=r"corridor.door_side': must be 'left' or 'right'"):
        world_spec_from_dict(spec(door_side="both"))


def test_a_door_without_side_keeps_the_corridors_geometry():
    """doors[i].side equal to the default changes nothing (presets give identical maps)."""
    base = preset("paper001_corridor")
    same = preset("paper001_corridor", {"corridor": {"doors": [{"position": d.position, "depth": d.depth, "side": "left"}
                                                               for d in base.corridor.doors]}})
    assert floor_geometry(same, 5).boxes == floor_geometry(base, 5).boxes
    assert (rasterise(floor_geometry(same, 5)).data == rasterise(floor_geometry(base, 5)).data).all()


def test_open_door_leaf_swings_into_the_corridor_with_its_plate():
    data = spec(doors=[{"position": 3.0, "open_deg": 90}, {"position": 6.0, "open_deg": 90, "leaf_in_map": False}])
    world = world_spec_from_dict(data)
    g = floor_geometry(world, 2)
    leaves = [b for b in g.boxes if b.kind == "door"]
    assert len(leaves) == 2 and all(abs(abs(b.yaw) - math.pi / 2) < 1e-9 for b in leaves)
    grid = rasterise(g, 0.05)
    # hinge at the start jamb (x = 2.55), the 0.9 m leaf now across the corridor from the left wall
    assert cell(grid, 2.57, 1.6) == 100 and cell(grid, 2.57, 1.3) == 100
    assert cell(grid, 5.57, 1.6) == 0  # mapped with that door closed
    assert cell(grid, 3.0, 2.1) == 0  # the recess stays, closed behind by a wall
    plate = next(t for t in g.texts if t.text == "201")
    assert plate.facing_yaw == pytest.approx(-math.pi)  # turned with the leaf: faces back along the corridor
    assert plate.centre[0] < 2.55
    with pytest.raises(WorldSpecError, match=r"doors\[0\].open_deg': from 0"):
        world_spec_from_dict(spec(doors=[{"position": 3.0, "open_deg": 200}]))


CLUTTER = [{"kind": "box", "centre": [4.0, 1.0], "yaw_deg": 30}, {"kind": "bench", "centre": [7.0, 0.3]},
           {"kind": "bin", "centre": [9.0, 1.0], "in_map": False},
           {"kind": "door", "centre": [11.0, 1.0], "size": [0.8, 0.05], "height": 2.0}]


def test_clutter_is_solid_and_in_the_map_unless_stated():
    world = world_spec_from_dict({**spec(), "clutter": CLUTTER})
    boxes = [b for b in floor_geometry(world, 2).boxes if b.kind == "clutter"]
    assert [b.half_extents for b in boxes] == [(0.25, 0.25, 0.25), (0.75, 0.2, 0.225), (0.29, 0.365, 0.535),
                                               (0.4, 0.025, 1.0)]
    grid = rasterise(floor_geometry(world, 2), 0.05)
    assert cell(grid, 4.0, 1.0) == 100 and cell(grid, 7.0, 0.3) == 100 and cell(grid, 11.0, 1.0) == 100
    assert cell(grid, 9.0, 1.0) == 0  # in_map: false
    outline = world_spec_from_dict({"name": "room", "outline": [5.0, 4.0], "clutter": CLUTTER[:1]})
    assert any(b.kind == "clutter" for b in floor_geometry(outline, 1).boxes)


@pytest.mark.parametrize("item, field", [
    ({"kind": "sofa", "centre": [1.0, 1.0]}, "clutter[0].kind"),
    ({"kind": "box", "centre": [1.0, 1.0], "size": [0.0, 1.0]}, "clutter[0].size[0]"),
    ({"kind": "box", "centre": [1.0]}, "clutter[0].centre"),
    ({"kind": "box", "centre": [1.0, 1.0], "in_map": "no"}, "clutter[0].in_map"),
    ({"kind": "box", "centre": [1.0, 1.0], "colour": "red"}, "clutter[0].colour"),
])
def test_bad_clutter_is_refused_naming_the_field(item, field):
    with pytest.raises(WorldSpecError, match=re.escape(f"field '{field}'")):
        world_spec_from_dict({**spec(), "clutter": [item]})


def test_lidar_and_camera_see_clutter():
    from twin.robots import robot_profile
    from twin.sim import Simulation

    bin_ahead = {"kind": "bin", "centre": [4.0, 1.0], "in_map": False}
    plain, cluttered = world_spec_from_dict(spec()), world_spec_from_dict({**spec(), "clutter": [bin_ahead]})
    kobuki = robot_profile("kobuki")
    seen = []
    for world in (plain, cluttered):
        with Simulation(world, kobuki, (2.5, 1.0, 0.0), floor=2, seed=1) as sim:
            scans = []
            while not scans:
                scans += sim.step(0.0, 0.0).scans
            image, _ = sim.capture_image()
            laser_x = sim.robot.link_pose(kobuki.lidar.frame_id)[0][0]
        scan = scans[0]
        ahead = np.abs(np.arctan2(np.sin(scan.angles()), np.cos(scan.angles()))) < math.radians(2)
        seen.append((float(np.median(scan.ranges[ahead])), np.frombuffer(bytes(image.data), np.uint8)))
    (far, plain_image), (near, bin_image) = seen
    assert far > 8.0  # down the corridor to the end wall (or no return)
    assert near == pytest.approx(4.0 - 0.29 - laser_x, abs=0.02)  # the bin's face
    assert np.mean(plain_image != bin_image) > 0.05  # the camera sees it too


def test_walls_and_furniture_in_a_corridor_world_are_refused_not_ignored():
    for name, item in (("walls", {"start": [1.0, 0.0], "end": [1.0, 1.0]}),
                       ("furniture", {"centre": [1.0, 1.0], "size": [0.5, 0.5], "height": 1.0})):
        with pytest.raises(WorldSpecError, match=f"field '{name}': only an outline world"):
            world_spec_from_dict({**spec(), name: [item]})
