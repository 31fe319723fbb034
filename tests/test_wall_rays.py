"""twin/wall_rays.py casts as pybullet.rayTestBatch does, fraction for fraction: on every
shipped world, on rays that graze box corners inside and outside Bullet's edge tolerance
(where its quantized BVH decides), and on random yawed boxes (hypothesis)."""

import glob
import math

import numpy as np
import pybullet as p
import pytest
from hypothesis import given, settings, strategies as st

from harness.scenario.loader import load_scenario
from twin.collision import RAY_MASK, RAY_TARGET_GROUP, RAY_TARGET_MASK
from twin.geometry import Box
from twin.wall_rays import NO_HIT, WallRays, WallRaysError
from twin.world_builder import _HORIZONTAL, _box_triangles, build_world

# beams passing a corner at these distances: on it, inside the edge tolerance (1e-4 x a
# triangle's size: 0.05-0.5 mm here) and past it, to either side
CORNER_OFFSETS = (0.0, 1e-9, -1e-9, 1e-6, -1e-6, 5e-5, -5e-5, 2e-4, -2e-4, 5e-4, -5e-4, 2e-3, -2e-3)


def _theirs(client, origins, ends):
    hits = p.rayTestBatch(origins, ends, numThreads=1, collisionFilterMask=RAY_MASK, physicsClientId=client)
    return [h[2] if h[0] >= 0 else NO_HIT for h in hits]


def _rays(rng, boxes, z, n_random=1500, n_corners=300):
    """Random level-ish rays over the boxes' extent and rays aimed past their corners."""
    corners = np.array([c for b in boxes for c in b.corners_xy()])
    lo, hi = corners.min(axis=0) - 1.0, corners.max(axis=0) + 1.0
    a = rng.uniform(-np.pi, np.pi, n_random)
    origins = [np.column_stack([rng.uniform(lo[0], hi[0], n_random), rng.uniform(lo[1], hi[1], n_random),
                                np.full(n_random, z)])]
    ends = [origins[0] + np.column_stack([8 * np.cos(a), 8 * np.sin(a), rng.uniform(-0.01, 0.01, n_random)])]
    offsets = np.array(CORNER_OFFSETS)[:, None]
    for cx, cy in corners[rng.choice(len(corners), min(len(corners), n_corners), replace=False)]:
        heading = rng.uniform(-np.pi, np.pi)
        d = np.array([math.cos(heading), math.sin(heading)])
        start = np.array([cx, cy]) + np.array([-d[1], d[0]]) * offsets - d * rng.uniform(0.1, 5.0)
        origins.append(np.column_stack([start, np.full(len(offsets), z)]))
        ends.append(np.column_stack([start + d * 8.0, np.full(len(offsets), z)]))
    return np.concatenate(origins), np.concatenate(ends)


def _shipped_worlds():
    worlds, seen = [], set()
    for path in sorted(glob.glob("scenarios/*.yaml") + glob.glob("scenarios/examples/*.yaml")):
        try:
            spec = load_scenario(path).world.build()
        except Exception:  # the bad-input examples: their worlds are refused on purpose
            continue
        if repr(spec) not in seen:
            seen.add(repr(spec))
            worlds.append(pytest.param(spec, id=path.split("/")[-1]))
    return worlds


@pytest.mark.parametrize("spec", _shipped_worlds())
def test_every_shipped_world_casts_as_pybullet(spec):
    client = p.connect(p.DIRECT)
    try:
        built = build_world(client, spec, with_plates=False)
        assert built.ray_world is not None  # the build's own check passed
        rng = np.random.default_rng(7)
        compared = 0
        for floor, geometry in built.floors.items():
            boxes = [b for b in geometry.boxes if b.kind != "slab"]
            origins, ends = _rays(rng, boxes, spec.floor_z(floor) + 0.2, n_random=800, n_corners=150)
            ours = built.ray_world.fractions(origins, ends)
            if ours is None:  # a box top at the lidar's height: such scans go to pybullet anyway
                continue
            theirs = _theirs(client, origins, ends)
            assert ours.tolist() == theirs
            assert 0.3 * len(theirs) < sum(f < NO_HIT for f in theirs)
            compared += len(theirs)
        assert compared > 0
    finally:
        p.disconnect(client)


boxes_strategy = st.lists(
    st.tuples(st.floats(-6, 6), st.floats(-6, 6),                  # centre
              st.floats(0.005, 3.0), st.floats(0.005, 3.0),        # half extents x, y
              st.sampled_from([0.0, math.pi / 2, math.pi]) | st.floats(-math.pi, math.pi),  # yaw
              st.floats(0.3, 1.5)),                                # half height (centred at it)
    min_size=1, max_size=12)


@settings(max_examples=40, deadline=None, derandomize=True, database=None)
@given(boxes_strategy, st.integers(0, 2 ** 31))
def test_random_yawed_boxes_cast_as_pybullet(raw, seed):
    boxes = [Box(centre=(x, y, hz), half_extents=(hx, hy, hz), yaw=yaw) for x, y, hx, hy, yaw, hz in raw]
    vertices, indices = _box_triangles(boxes, 0.0)
    client = p.connect(p.DIRECT)
    try:
        col = p.createCollisionShape(p.GEOM_MESH, vertices=vertices, indices=indices,
                                     flags=p.GEOM_FORCE_CONCAVE_TRIMESH, physicsClientId=client)
        body = p.createMultiBody(baseMass=0.0, baseCollisionShapeIndex=col, physicsClientId=client)
        p.setCollisionFilterGroupMask(body, -1, RAY_TARGET_GROUP, RAY_TARGET_MASK, physicsClientId=client)
        rays = WallRays()
        rays.add_boxes(vertices, indices, np.tile(_HORIZONTAL, len(boxes)))
        z = 0.5 * min(2 * b.half_extents[2] for b in boxes)  # below every top
        origins, ends = _rays(np.random.default_rng(seed), boxes, z, n_random=300, n_corners=40)
        assert rays.fractions(origins, ends).tolist() == _theirs(client, origins, ends)
    finally:
        p.disconnect(client)


def test_rays_it_does_not_take_and_triangles_it_refuses():
    rays = WallRays()
    box = Box(centre=(0.0, 0.0, 1.0), half_extents=(1.0, 0.1, 1.0))
    vertices, indices = _box_triangles([box], 0.0)
    rays.add_boxes(vertices, indices, np.tile(_HORIZONTAL, 1))
    assert rays.planes.tolist() == [0.0, 2.0]
    level = (np.array([[0.0, -3.0, 0.5]]), np.array([[0.0, 3.0, 0.5]]))
    assert rays.fractions(*level).tolist() == [(3.0 - 0.1) / 6.0]
    assert rays.ranges(*level, 6.0).tolist() == [pytest.approx(2.9, abs=1e-12)]
    assert rays.fractions(np.array([[0.0, -3.0, 0.5]]), np.array([[0.0, 3.0, 2.5]])) is None  # through a top
    assert rays.fractions(np.array([[np.nan, -3.0, 0.5]]), level[1]) is None  # pybullet decides
    assert rays.fractions(np.array([[5.0, 5.0, 0.5]]), np.array([[6.0, 5.0, 0.5]])).tolist() == [NO_HIT]
    with pytest.raises(ValueError, match="must both be"):
        rays.fractions(np.zeros((2, 3)), np.zeros((3, 3)))
    tilted = np.array(vertices, dtype=float)
    tilted[4:, 0] += 0.3  # the top pushed sideways: faces no longer vertical
    with pytest.raises(WallRaysError, match="not vertical"):
        WallRays().add_boxes(tilted, indices, np.tile(_HORIZONTAL, 1))
    bent = np.array(vertices, dtype=float)
    bent[4, 2] += 0.1  # a top corner raised: the top's triangles are not flat
    with pytest.raises(WallRaysError, match="different heights"):
        WallRays().add_boxes(bent, indices, np.tile(_HORIZONTAL, 1))
