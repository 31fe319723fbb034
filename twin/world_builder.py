"""PyBullet bodies from a world spec: every floor's solids, and its textured doorplates.

Each floor becomes a handful of static bodies, not one per box, because Bullet pays for
every body on every step (measured in the corridor: 73 us per step with a body per box,
6 us with these):
- compounds of boxes that the robot collides with (no visual);
- one triangle mesh that only the lidar's rays hit (see twin/collision.py), built in the
  world's client, and again its vertical faces alone (`BuiltWorld.ray_world`, a
  twin/wall_rays.py WallRays), where the lidar casts while nothing moves and its rays keep
  between the boxes' tops and bottoms: Bullet's triangle test on a grid of our own, the same
  hits (checked on every build, `_check_ray_world`) at about a third of pybullet's cost
  (docs/timing.md);
- one visual-only mesh per colour (walls, doors, elevator, furniture, each kind of clutter, slabs) for
  the camera;
- one visual-only quad per doorplate (twin/doorplate.py).
"""

from __future__ import annotations

import math
import os
import tempfile
import warnings
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
from twin.bullet import pybullet as p

from twin.wall_rays import WallRays, WallRaysError

from twin.collision import RAY_MASK, RAY_TARGET_GROUP, RAY_TARGET_MASK, SOLID_GROUP, SOLID_MASK
from twin.doorplate import add_plate
from twin.geometry import Box, FloorGeometry, TextRegion, floor_geometry, wall_rgba
from twin.world_spec import WorldSpec

COMPOUND_MAX_SHAPES = 16  # pybullet's createCollisionShapeArray silently keeps only the first 16
FLOOR_FRICTION = 1.0
HIDDEN_VISUAL_RADIUS = 1e-4  # rubber wheels on a hard floor; walls share it (one compound per floor)

# Triangles of a box from its 8 corners (4 bottom, then 4 top, counter-clockwise from above),
# wound so that each face's normal points out of the box.
_BOX_FACES = ((0, 2, 1), (0, 3, 2), (4, 5, 6), (4, 6, 7), (0, 1, 5), (0, 5, 4),
              (1, 2, 6), (1, 6, 5), (2, 3, 7), (2, 7, 6), (3, 0, 4), (3, 4, 7))
_HORIZONTAL = np.array([True] * 4 + [False] * 8)  # of _BOX_FACES: the bottom's and the top's triangles
_BOX_QUADS = ((0, 3, 2, 1), (4, 5, 6, 7), (0, 1, 5, 4), (1, 2, 6, 5), (2, 3, 7, 6), (3, 0, 4, 7))  # _BOX_FACES in pairs
# The camera's meshes are cut into tiles at most this long: TinyRenderer clips a triangle that
# crosses the near plane and then tests every pixel of the clipped triangle's bounding box on
# screen, so a slab's floor-long face behind the door a robot faces cost a fifth of a capture
# (tiles give the same pixels: docs/sweeps.md).
VISUAL_TILE_EDGE = 4.0  # m


def default_asset_cache() -> Path:
    """Where generated doorplate textures go; shared by runs, written atomically."""
    root = os.environ.get("TWIN_CACHE_DIR") or os.path.join(tempfile.gettempdir(), "twin-assets")
    path = Path(root)
    path.mkdir(parents=True, exist_ok=True)
    return path


@dataclass
class BuiltWorld:
    spec: WorldSpec
    client: int
    floors: dict[int, FloorGeometry]
    body_ids: list[int]
    plate_ids: dict[tuple[int, str], int]  # (floor, text) -> body
    ray_world: WallRays | None = None  # the floors' walls for the lidar's rays (None: pybullet casts them)

    def disconnect(self) -> None:
        """Disconnect the world's client."""
        if p.isConnected(self.client):
            p.disconnect(self.client)

    def texts(self) -> list[tuple[TextRegion, float]]:
        """Every text region with its floor's z offset."""
        return [(t, self.spec.floor_z(f)) for f, g in self.floors.items() for t in g.texts]


def build_world(client: int, spec: WorldSpec, *, with_plates: bool = True,
                asset_cache: Path | None = None, swinging: frozenset = frozenset()) -> BuiltWorld:
    """`swinging`: (floor, door index) of doors whose leaves move during the run
    (twin/door_bodies.py makes them bodies of their own); the static solids keep a wall
    where each such leaf stands closed, since the room behind is not modelled."""
    bodies: list[int] = []
    plates: dict[tuple[int, str], int] = {}
    floors = {}
    cache = asset_cache or default_asset_cache()
    ray_world = _build_floors(client, WallRays(), spec, with_plates, cache, swinging, bodies, plates, floors)
    ray_world = _checked(ray_world, client, spec)
    return BuiltWorld(spec=spec, client=client, floors=floors, body_ids=bodies, plate_ids=plates,
                      ray_world=ray_world)


_RAY_WORLD_WARNED = False


def _without_ray_world(reason: WallRaysError) -> None:
    """The lidar then casts in the world's client, as pybullet.rayTestBatch (same ranges, slower)."""
    global _RAY_WORLD_WARNED
    if not _RAY_WORLD_WARNED:
        _RAY_WORLD_WARNED = True
        warnings.warn(f"twin: lidar rays cast through pybullet.rayTestBatch, not the faster ray world: {reason}",
                      RuntimeWarning, stacklevel=3)
    return None


def _checked(ray_world: WallRays | None, client: int, spec: WorldSpec) -> WallRays | None:
    if ray_world is None:
        return None
    try:
        _check_ray_world(ray_world, client, spec)
    except WallRaysError as e:
        return _without_ray_world(e)
    return ray_world


def _build_floors(client, ray_world, spec, with_plates, cache, swinging, bodies, plates, floors) -> WallRays | None:
    """Returns the ray world, or None once it refused the floors' walls."""
    for floor in spec.floors:
        geom = floor_geometry(spec, floor)
        floors[floor] = geom
        z0 = spec.floor_z(floor)
        static = [replace(b, kind="wall", rgba=wall_rgba(spec), door=None) if (floor, b.door) in swinging else b
                  for b in geom.boxes]
        # PyBullet's compounds hold at most 16 shapes; neighbours along x share one, so
        # each compound's bounding box stays local and few of them touch the robot.
        by_x = sorted(static, key=lambda b: (b.centre[0], b.centre[1], b.centre[2]))
        for i in range(0, len(by_x), COMPOUND_MAX_SHAPES):
            bodies.append(_add_collision_compound(client, by_x[i:i + COMPOUND_MAX_SHAPES], z0))
        ray_boxes = [b for b in static if b.kind != "slab"]
        bodies.append(_add_ray_mesh(client, ray_boxes, z0))
        vertices, indices = _box_triangles(ray_boxes, z0)
        if ray_world is not None:
            try:
                ray_world.add_boxes(vertices, indices, np.tile(_HORIZONTAL, len(ray_boxes)))
            except WallRaysError as e:
                ray_world = _without_ray_world(e)
        for rgba in sorted({b.rgba for b in static}):
            bodies.append(_add_visual_mesh(client, [b for b in static if b.rgba == rgba], z0, rgba))
        if with_plates:
            for text in geom.texts:
                cx, cy, cz = text.centre
                plates[(floor, text.text)] = add_plate(
                    client, text.text, center_xyz=(cx, cy, cz + z0), facing_yaw=text.facing_yaw,
                    size_wh=text.size, cache_dir=cache, big=text.big)
    return ray_world


def _check_ray_world(ray_world: WallRays, client: int, spec: WorldSpec) -> None:
    """Rays fanned out level from five places on each floor, 0.3 m up (between the planes of
    the boxes' tops and bottoms), must hit the ray world exactly as pybullet casts them in the
    world's client (WallRaysError if not)."""
    directions = np.array([(np.cos(a), np.sin(a), 0.0) for a in np.linspace(0.0, 2 * np.pi, 96, endpoint=False)])
    for floor in spec.floors:
        corners = np.array([c for b in floor_geometry(spec, floor).boxes for c in b.corners_xy()])
        if not len(corners):
            continue
        lo, hi = corners.min(axis=0), corners.max(axis=0)
        z = spec.floor_z(floor) + 0.3
        places = np.array([(lo[0] + fx * (hi[0] - lo[0]), lo[1] + fy * (hi[1] - lo[1]), z)
                           for fx, fy in ((0.5, 0.5), (0.25, 0.25), (0.75, 0.25), (0.25, 0.75), (0.75, 0.75))])
        origins = np.repeat(places, len(directions), axis=0)
        ends = origins + np.tile(directions, (len(places), 1)) * 10.0
        if ray_world.between(origins, ends):  # else (a box top or bottom at 0.3 m) no beam at that height is cast there
            ray_world.check_against(client, RAY_MASK, origins, ends)


def _box_triangles(boxes: list[Box], z0: float) -> tuple[list, list]:
    vertices, indices = [], []
    for box in boxes:
        cz, hz = box.centre[2] + z0, box.half_extents[2]
        base = len(vertices)
        vertices += [(x, y, z) for z in (cz - hz, cz + hz) for x, y in box.corners_xy()]
        indices += [base + i for face in _BOX_FACES for i in face]
    return vertices, indices


def _tiles(quad: np.ndarray, edge: float) -> np.ndarray:
    """The planar quad (a, b, c, d) (4, 3) as triangles (n, 3, 3) of a grid of tiles whose
    sides are at most `edge`, each wound as (a, b, c), (a, c, d); the quad's corners exact."""
    a, b, c, d = quad
    nu = max(1, math.ceil(float(np.linalg.norm(b - a)) / edge))
    nv = max(1, math.ceil(float(np.linalg.norm(d - a)) / edge))
    u = np.linspace(0.0, 1.0, nu + 1)[:, None, None]
    v = np.linspace(0.0, 1.0, nv + 1)[None, :, None]
    grid = a * ((1 - u) * (1 - v)) + b * (u * (1 - v)) + c * (u * v) + d * ((1 - u) * v)  # (nu + 1, nv + 1, 3)
    p00, p10, p11, p01 = grid[:-1, :-1], grid[1:, :-1], grid[1:, 1:], grid[:-1, 1:]
    return np.stack([np.stack([p00, p10, p11], axis=2), np.stack([p00, p11, p01], axis=2)], axis=2).reshape(-1, 3, 3)


def _hidden_visual(client: int) -> int:
    """A 0.1 mm sphere as the visual of a collision-only body: without a visual shape the
    TinyRenderer draws the collision shapes, which then z-fight with the coloured meshes."""
    return p.createVisualShape(p.GEOM_SPHERE, radius=HIDDEN_VISUAL_RADIUS, rgbaColor=(0, 0, 0, 0),
                               physicsClientId=client)


def _add_collision_compound(client: int, boxes: list[Box], z0: float) -> int:
    col = p.createCollisionShapeArray(
        [p.GEOM_BOX] * len(boxes),
        halfExtents=[b.half_extents for b in boxes],
        collisionFramePositions=[(b.centre[0], b.centre[1], b.centre[2] + z0) for b in boxes],
        collisionFrameOrientations=[p.getQuaternionFromEuler((0.0, 0.0, b.yaw)) for b in boxes],
        physicsClientId=client)
    body = p.createMultiBody(baseMass=0.0, baseCollisionShapeIndex=col,
                             baseVisualShapeIndex=_hidden_visual(client), physicsClientId=client)
    p.changeDynamics(body, -1, lateralFriction=FLOOR_FRICTION, physicsClientId=client)
    p.setCollisionFilterGroupMask(body, -1, SOLID_GROUP, SOLID_MASK, physicsClientId=client)
    return body


def _add_ray_mesh(client: int, boxes: list[Box], z0: float) -> int:
    """All walls, doors and furniture of a floor as one static triangle mesh that only the
    lidar's rays hit."""
    vertices, indices = _box_triangles(boxes, z0)
    col = p.createCollisionShape(p.GEOM_MESH, vertices=vertices, indices=indices,
                                 flags=p.GEOM_FORCE_CONCAVE_TRIMESH, physicsClientId=client)
    body = p.createMultiBody(baseMass=0.0, baseCollisionShapeIndex=col,
                             baseVisualShapeIndex=_hidden_visual(client), physicsClientId=client)
    p.setCollisionFilterGroupMask(body, -1, RAY_TARGET_GROUP, RAY_TARGET_MASK, physicsClientId=client)
    return body


def _add_visual_mesh(client: int, boxes: list[Box], z0: float, rgba) -> int:
    """Boxes of one colour as one visual mesh, each face with its own vertices and normal
    so the renderer shades faces flat, in tiles no longer than VISUAL_TILE_EDGE."""
    corners, _ = _box_triangles(boxes, z0)
    corners = np.asarray(corners).reshape(len(boxes), 8, 3)
    tris, normals = [], []
    for quad in corners[:, np.asarray(_BOX_QUADS)].reshape(-1, 4, 3):
        tiles = _tiles(quad, VISUAL_TILE_EDGE)
        normal = np.cross(quad[1] - quad[0], quad[2] - quad[0])
        tris.append(tiles)
        normals.append(np.broadcast_to(normal / np.linalg.norm(normal), (3 * len(tiles), 3)))
    vertices = np.concatenate(tris).reshape(-1, 3)
    vertex_normals = np.concatenate(normals)
    vis = p.createVisualShape(p.GEOM_MESH, vertices=vertices.tolist(), indices=list(range(len(vertices))),
                              normals=vertex_normals.tolist(), uvs=[(0.0, 0.0)] * len(vertices),
                              rgbaColor=rgba, physicsClientId=client)
    return p.createMultiBody(baseMass=0.0, baseCollisionShapeIndex=-1, baseVisualShapeIndex=vis,
                             physicsClientId=client)
