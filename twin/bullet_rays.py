"""A PyBullet physics server of static ray meshes, cast into through PyBullet's C API.

`pybullet.rayTestBatch` builds a Python tuple of five (two of them tuples) per ray and
parses its arguments row by row: on the corridor's 800-beam scans that was about 40 % of
the batch's cost, plus the work of freeing the tuples and reading the fractions back out of
them. `RayWorld` is a physics server of its own (`b3ConnectPhysicsDirect`, as
`pybullet.connect(pybullet.DIRECT)` makes one) that is driven through the C functions the
pybullet extension exports and calls itself (`b3CreateCollisionShapeAddConcaveMesh`,
`b3CreateMultiBodyBase`, `b3RaycastBatchAddRays`, `b3GetRaycastInformation`, ...): the same
server code builds the same mesh and casts the same rays, and a batch's hits are read as
one numpy array of the C structs. twin/world_builder.py checks every world it builds
against pybullet's own cast (`check_against`), and tests/test_twin_step_speed.py compares
whole drives, so a pybullet whose C API differs fails loudly instead of casting wrongly.
"""

from __future__ import annotations

import bisect
import ctypes

import numpy as np

from twin.bullet import pybullet as p

try:
    _LIB = ctypes.CDLL(p.__file__)
except OSError as e:  # an extension the loader cannot open as a library (e.g. a Windows .pyd)
    _LIB, _UNAVAILABLE = None, f"pybullet's extension is not loadable as a library: {e}"
else:
    _UNAVAILABLE = None
_H = ctypes.c_void_p  # client, command and status handles
_D = ctypes.POINTER(ctypes.c_double)
_I = ctypes.POINTER(ctypes.c_int)
_INT = ctypes.c_int

# status types of examples/SharedMemory/SharedMemoryPublic.h (EnumSharedMemoryServerStatus)
_SYNC_BODY_INFO_COMPLETED = 66
_CREATE_COLLISION_SHAPE_COMPLETED = 80
_CREATE_MULTI_BODY_COMPLETED = 84
_RAY_CAST_INTERSECTIONS_COMPLETED = 65
# pybullet.createCollisionShape refuses meshes past these (B3_MAX_NUM_VERTICES / _INDICES)
MAX_VERTICES, MAX_INDICES = 131072, 524288
# struct b3RayHitInfo: m_hitFraction, m_hitObjectUniqueId, m_hitObjectLinkIndex,
# m_hitPositionWorld[3], m_hitNormalWorld[3]
HIT = np.dtype([("fraction", "<f8"), ("uid", "<i4"), ("link", "<i4"), ("position", "<f8", 3),
                ("normal", "<f8", 3)])


class _RaycastInformation(ctypes.Structure):
    _fields_ = [("num_hits", ctypes.c_int), ("hits", ctypes.c_void_p)]


def _fn(name: str, restype, *argtypes):
    global _UNAVAILABLE
    f = getattr(_LIB, name, None)
    if f is None:
        _UNAVAILABLE = _UNAVAILABLE or f"pybullet's extension does not export {name}"
        return None
    f.restype, f.argtypes = restype, list(argtypes)
    return f


_connect = _fn("b3ConnectPhysicsDirect", _H)
_disconnect = _fn("b3DisconnectSharedMemory", None, _H)
_submit = _fn("b3SubmitClientCommandAndWaitStatus", _H, _H, _H)
_status_type = _fn("b3GetStatusType", _INT, _H)
_sync_body_info = _fn("b3InitSyncBodyInfoCommand", _H, _H)
_shape_init = _fn("b3CreateCollisionShapeCommandInit", _H, _H)
_add_concave_mesh = _fn("b3CreateCollisionShapeAddConcaveMesh", _INT, _H, _H, _D, _D, _INT, _I, _INT)
_set_shape_flags = _fn("b3CreateCollisionSetFlag", None, _H, _INT, _INT)
_shape_uid = _fn("b3GetStatusCollisionShapeUniqueId", _INT, _H)
_body_init = _fn("b3CreateMultiBodyCommandInit", _H, _H)
_body_base = _fn("b3CreateMultiBodyBase", _INT, _H, ctypes.c_double, _INT, _INT, _D, _D, _D, _D)
_body_index = _fn("b3GetStatusBodyIndex", _INT, _H)
_filter_init = _fn("b3CollisionFilterCommandInit", _H, _H)
_filter_group_mask = _fn("b3SetCollisionFilterGroupMask", None, _H, _INT, _INT, _INT, _INT)
_rays_init = _fn("b3CreateRaycastBatchCommandInit", _H, _H)
_rays_threads = _fn("b3RaycastBatchSetNumThreads", None, _H, _INT)
_rays_add = _fn("b3RaycastBatchAddRays", None, _H, _H, _D, _D, _INT)
_rays_mask = _fn("b3RaycastBatchSetCollisionFilterMask", None, _H, _INT)
_rays_info = _fn("b3GetRaycastInformation", None, _H, ctypes.POINTER(_RaycastInformation))


class RayWorldError(RuntimeError):
    """The C API did not do what pybullet's own functions do (a pybullet of another make)."""


def _doubles(values) -> tuple[np.ndarray, object]:
    a = np.ascontiguousarray(values, dtype=np.float64)
    return a, a.ctypes.data_as(_D)


class RayWorld:
    """Static triangle meshes in a physics server of their own; `ranges` casts a batch."""

    def __init__(self) -> None:
        if _UNAVAILABLE:
            raise RayWorldError(_UNAVAILABLE)
        self._client = _connect()
        if not self._client:
            raise RayWorldError("b3ConnectPhysicsDirect gave no client")
        self._expect(_submit(self._client, _sync_body_info(self._client)), _SYNC_BODY_INFO_COMPLETED, "sync")
        self._info = _RaycastInformation()
        self._identity = _doubles((0.0, 0.0, 0.0)), _doubles((0.0, 0.0, 0.0, 1.0))

    @property
    def connected(self) -> bool:
        return bool(self._client)

    def add_mesh(self, vertices, indices, group: int, mask: int) -> int:
        """A static body of one concave triangle mesh, as `pybullet.createCollisionShape(GEOM_MESH,
        vertices=, indices=, flags=GEOM_FORCE_CONCAVE_TRIMESH)` and `createMultiBody(baseMass=0)`
        make it, in collision filter `group` / `mask`; its body id."""
        verts, vp = _doubles(vertices)
        idx = np.ascontiguousarray(indices, dtype=np.intc)
        if len(verts) > MAX_VERTICES or len(idx) > MAX_INDICES:
            raise RayWorldError(f"a ray mesh of {len(verts)} vertices and {len(idx)} indices: PyBullet takes at "
                                f"most {MAX_VERTICES} and {MAX_INDICES}")
        c = self._client
        cmd = _shape_init(c)
        _, scale = _doubles((1.0, 1.0, 1.0))
        shape = _add_concave_mesh(c, cmd, scale, vp, len(verts), idx.ctypes.data_as(_I), len(idx))
        _set_shape_flags(cmd, shape, p.GEOM_FORCE_CONCAVE_TRIMESH)
        status = self._expect(_submit(c, cmd), _CREATE_COLLISION_SHAPE_COMPLETED, "createCollisionShape")
        uid = _shape_uid(status)
        cmd = _body_init(c)
        (_, zero), (_, unit) = self._identity
        _body_base(cmd, 0.0, uid, -1, zero, unit, zero, unit)
        body = _body_index(self._expect(_submit(c, cmd), _CREATE_MULTI_BODY_COMPLETED, "createMultiBody"))
        cmd = _filter_init(c)
        _filter_group_mask(cmd, body, -1, group, mask)
        _submit(c, cmd)
        return body

    def hits(self, origins: np.ndarray, ends: np.ndarray, mask: int) -> np.ndarray:
        """The closest hit of each ray (HIT records, as `rayTestBatch(origins, ends, numThreads=1,
        collisionFilterMask=mask)` reports them), valid until the next call."""
        o, op = _doubles(origins)
        e, ep = _doubles(ends)
        if o.shape != e.shape or o.ndim != 2 or o.shape[1] != 3:
            raise ValueError(f"rays: origins {o.shape} and ends {e.shape} must both be (n, 3)")
        c = self._client
        cmd = _rays_init(c)
        _rays_threads(cmd, 1)
        _rays_add(c, cmd, op, ep, len(o))
        _rays_mask(cmd, mask)
        self._expect(_submit(c, cmd), _RAY_CAST_INTERSECTIONS_COMPLETED, "rayTestBatch")
        _rays_info(c, ctypes.byref(self._info))
        n = self._info.num_hits
        if n != len(o):
            raise RayWorldError(f"rayTestBatch: {n} results for {len(o)} rays")
        if n == 0:
            return np.zeros(0, HIT)
        return np.frombuffer((ctypes.c_char * (n * HIT.itemsize)).from_address(self._info.hits), HIT)

    def ranges(self, origins: np.ndarray, ends: np.ndarray, length: float, mask: int) -> np.ndarray:
        """Each ray's hit as a range (its fraction of `length`; inf: no hit), as
        twin.lidar.ranges_from_hits reads rayTestBatch's tuples."""
        hits = self.hits(origins, ends, mask)
        return np.where(hits["uid"] >= 0, hits["fraction"] * length, np.inf)

    def check_against(self, client: int, mask: int, origins: np.ndarray, ends: np.ndarray) -> None:
        """RayWorldError unless these rays hit here exactly as `pybullet.rayTestBatch` casts them
        in `client` under `mask`."""
        theirs = p.rayTestBatch(origins, ends, numThreads=1, collisionFilterMask=mask, physicsClientId=client)
        ours = self.hits(origins, ends, mask)
        same = (len(theirs) == len(ours)
                and all(t[2] == f and (t[0] >= 0) == (u >= 0)
                        for t, f, u in zip(theirs, ours["fraction"].tolist(), ours["uid"].tolist(), strict=True)))
        if not same:
            raise RayWorldError(f"the ray meshes cast through PyBullet's C API ({_LIB._name}) differ from "
                                "pybullet.rayTestBatch: this pybullet's C API is not the one twin/bullet_rays.py "
                                "was written for (pyproject.toml pins the range)")

    def disconnect(self) -> None:
        if self._client:
            _disconnect(self._client)
            self._client = None

    def __del__(self) -> None:  # a world dropped without disconnect() (pybullet's own clients live to exit)
        try:
            self.disconnect()
        except Exception:
            pass

    def _expect(self, status, kind: int, what: str):
        got = _status_type(status)
        if got != kind:
            raise RayWorldError(f"{what} through PyBullet's C API: status {got}, expected {kind}")
        return status


class BoxRays:
    """The ray meshes of upright boxes without their horizontal triangles (the boxes' tops
    and bottoms, in the planes z = h, h in `planes`), in a RayWorld: for ray batches that
    keep between those planes.

    A batch none of whose rays reaches from one side of such a plane to the other (or onto it)
    hits these meshes exactly as the whole boxes: Bullet's
    btTriangleRaycastCallback::processTriangle returns before any hit test when the ray's two
    ends have signed distances of one sign to the triangle's plane (dist_a * dist_b >= 0; for
    a horizontal triangle they are z_end * n_z - h * n_z, whose sign rounding keeps), and the
    hit it reports is the least fraction over the triangles it hits, whatever order the BVH
    visits them in. A lidar's beams stay between the floor and the door lintels, so the
    corridor's scans cast against a third fewer triangles (about 15 % of the cast). Any other
    batch gets None: the caller casts it against the whole boxes (the world's own ray mesh).
    (A second server or a second body for the whole boxes costs more: a server ~20 ms to
    start, and a body the filter leaves out is still traversed, doubling every ray's cost.)"""

    def __init__(self) -> None:
        self.world = RayWorld()
        self.planes = np.zeros(0)
        self._planes: list[float] = []  # the same, for bisect

    @property
    def connected(self) -> bool:
        return self.world.connected

    def add_boxes(self, vertices, indices, horizontal, group: int, mask: int) -> None:
        """The triangles (`indices`, three a triangle) not flagged `horizontal` as one static
        mesh in collision filter `group` / `mask`; the flagged ones' heights join `planes`."""
        vertices = np.asarray(vertices, dtype=np.float64)
        triangles = np.asarray(indices, dtype=np.intc).reshape(-1, 3)
        horizontal = np.asarray(horizontal, dtype=bool)
        flat_z = vertices[triangles[horizontal]][:, :, 2]
        if not (flat_z == flat_z[:, :1]).all():
            raise ValueError("a triangle flagged horizontal has vertices at different heights")
        self.world.add_mesh(vertices, triangles[~horizontal].ravel(), group, mask)
        self.planes = np.unique(np.concatenate([self.planes, flat_z[:, 0]]))
        self._planes = self.planes.tolist()

    def between(self, origins: np.ndarray, ends: np.ndarray) -> bool:
        """No ray reaches from one side of a left-out plane to the other, or onto it."""
        if not len(origins):
            return False
        z = np.concatenate((origins[:, 2], ends[:, 2]))
        lo, hi = float(z.min()), float(z.max())
        k = bisect.bisect_left(self._planes, lo)
        return not (k < len(self._planes) and self._planes[k] <= hi)

    def hits(self, origins: np.ndarray, ends: np.ndarray, mask: int) -> np.ndarray | None:
        """RayWorld.hits, or None for a batch not `between` the planes."""
        return self.world.hits(origins, ends, mask) if self.between(origins, ends) else None

    def ranges(self, origins: np.ndarray, ends: np.ndarray, length: float, mask: int) -> np.ndarray | None:
        """RayWorld.ranges, or None for a batch not `between` the planes."""
        return self.world.ranges(origins, ends, length, mask) if self.between(origins, ends) else None

    def check_against(self, client: int, mask: int, origins: np.ndarray, ends: np.ndarray) -> None:
        """RayWorldError unless these rays (which must keep `between` the planes) hit here as
        pybullet casts them in `client` against the whole boxes."""
        if not self.between(origins, ends):
            raise RayWorldError("the ray check's rays span a box's top or bottom")
        self.world.check_against(client, mask, origins, ends)

    def disconnect(self) -> None:
        self.world.disconnect()
