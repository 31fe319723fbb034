"""The camera's meshes in tiles (twin/world_builder.py VISUAL_TILE_EDGE): the tiles cover each
box face exactly, wound and shaded as the face, and the twin renders the same pixels as with
one pair of triangles a face (what it did before; tiles only spare TinyRenderer the near-plane
clipping of a floor-long triangle)."""

import math

import numpy as np
import pytest

import twin.world_builder as world_builder
from twin.presets import preset
from twin.robots import robot_profile
from twin.sim import Simulation
from twin.world_builder import _tiles


@pytest.mark.parametrize("quad", [
    [(0, 0, 0), (10, 0, 0), (10, 0, 2.5), (0, 0, 2.5)],           # a wall's face, 10 m long
    [(0, 0, 0), (0, 3, 0), (52, 3, 0), (52, 0, 0)],               # a slab, wound the other way
    [(1, 1, 1), (1.3, 1.4, 1), (1.3, 1.4, 2), (1, 1, 2)],         # smaller than a tile: as before
    [(0, 0, 0), (8 * 0.6, 8 * 0.8, 0), (8 * 0.6 - 3 * 0.8, 8 * 0.8 + 3 * 0.6, 0), (-3 * 0.8, 3 * 0.6, 0)],  # turned
])
def test_tiles_cover_the_face_wound_as_it(quad):
    quad = np.asarray(quad, dtype=float)
    edge = 4.0
    tris = _tiles(quad, edge)
    a, b, c, d = quad
    normal = np.cross(b - a, c - a)
    area = np.linalg.norm(normal)  # a rectangle's: twice its first triangle's
    cross = np.cross(tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0])
    assert np.all(cross @ normal > 0)  # every tile faces where the face does (back-face culling keeps them)
    assert np.isclose(np.linalg.norm(cross, axis=1).sum() / 2, area)
    sides = np.linalg.norm(tris - np.roll(tris, 1, axis=1), axis=2)
    assert sides.max() <= edge * math.sqrt(2) + 1e-9  # a tile's diagonal at most
    corners = {tuple(v) for v in tris.reshape(-1, 3)}
    assert all(tuple(q) in corners for q in quad)  # the face's own corners, bit for bit
    if np.linalg.norm(b - a) <= edge and np.linalg.norm(d - a) <= edge:
        assert np.array_equal(tris, np.array([[a, b, c], [a, c, d]]))


def _renders(poses):
    world = preset("paper001_corridor")
    images = []
    for x, y, yaw in poses:
        with Simulation(world, robot_profile("kobuki"), (x, y, yaw), seed=3) as sim:
            sim.step(0.0, 0.0)
            images.append(sim.capture_image()[0].data.copy())
    return images


def test_tiled_meshes_render_the_untiled_pixels(monkeypatch):
    door = preset("paper001_corridor").corridor.doors[2].position
    poses = [(door, 0.925, math.pi / 2), (door + 0.1, 0.9, math.pi / 2 - math.radians(3.2)),
             (door - 0.2, 0.95, math.pi / 2 + math.radians(4.0)), (3.0, 0.925, 0.0)]
    tiled = _renders(poses)
    monkeypatch.setattr(world_builder, "VISUAL_TILE_EDGE", math.inf)  # one pair of triangles a face
    untiled = _renders(poses)
    for a, b in zip(tiled, untiled, strict=True):
        assert np.ptp(a) > 100  # a scene, not a blank frame that any mesh would match
        assert np.array_equal(a, b)


def test_box_quads_are_the_box_faces_in_pairs():
    """The camera's quads and the ray mesh's triangles name the same faces, wound the same."""
    from twin.world_builder import _BOX_FACES, _BOX_QUADS

    def turned(tri):  # a triangle up to where its winding starts
        i = tri.index(min(tri))
        return tri[i:] + tri[:i]

    from_quads = {turned(t) for a, b, c, d in _BOX_QUADS for t in ((a, b, c), (a, c, d))}
    assert len(from_quads) == 12 and from_quads == {turned(tuple(t)) for t in _BOX_FACES}
