"""The lidar's rays against the world's upright boxes, cast as Bullet casts them.

A lidar's beams keep between the floor and the door lintels, so they can only hit the boxes'
vertical faces. `WallRays` holds those faces' triangles (the tops and bottoms left out, their
heights kept as `planes`) and casts a batch whose rays all keep between two neighbouring
planes with Bullet's own arithmetic, operation for operation in double precision, so each
ray's hit fraction is the one pybullet.rayTestBatch reports against the world's ray mesh:

- a triangle is tested only if the ray passes its leaf box in Bullet's quantized BVH
  (btQuantizedBvh: the mesh's quantization, each triangle's box rounded out to 16-bit
  steps, the ray's quantized box, btRayAabb2), since Bullet's edge tolerance accepts a
  crossing just outside a triangle and its rounded box decides whether it is looked at;
- then btTriangleRaycastCallback::processTriangle (plane crossing, the three edge tests
  with their tolerance of 1e-4 x the normal's squared length), and the least fraction wins.

Only the search for candidates is ours: a uniform 2-D grid over the triangles' footprints
(per slab between planes, so a floor's rays never test another floor's walls), walked cell
by cell along each ray and stopped once a hit lies before the next cell. An internal BVH
node's box holds its leaves' boxes, so testing the leaves alone is Bullet's traversal. Every
built world is checked against pybullet's cast (twin/world_builder.py `_check_ray_world`);
a world that fails it casts through pybullet.rayTestBatch. Sources followed: bullet3's
btRaycastCallback.cpp, btQuantizedBvh.{h,cpp}, btOptimizedBvh.cpp, btAabbUtil2.h (the
BT_USE_DOUBLE_PRECISION build pybullet is).

Why: pybullet's batch costs ~0.4 us a ray before any traversal (commands, shared-memory
copies, a callback per ray); here a corridor scan of 800 beams costs about a third of
pybullet's (docs/timing.md). The loops are compiled by numba (cached on disk after the
first run).
"""

from __future__ import annotations

import bisect
import math

import numba
import numpy as np

from twin.bullet import pybullet as p

DEFAULT_CELL = 0.2  # m: the grid's cell (corridor scans: 0.2 ms at 0.2 m, 0.27 at 0.5 m, 0.28 at 0.1 m)
MAX_CELLS = 1 << 20  # a building so large that 0.2 m cells would pass this gets larger cells (8 MB of index)
# Bullet's edge test accepts a crossing up to 1e-4 x the triangle's size outside it: the footprints
# are widened by more than that before they are put in cells
FOOTPRINT_MARGIN, FOOTPRINT_MARGIN_MIN = 1e-3, 1e-6
NO_HIT = 1.0  # the fraction of a ray that hit nothing (Bullet's closest-hit callback starts there)
# btScalar.h / btOptimizedBvh.cpp / btQuantizedBvh.h constants of a double-precision Bullet
_LARGE_FLOAT = 1e30  # BT_LARGE_FLOAT
_EPSILON = 2.220446049250313e-16  # SIMD_EPSILON (DBL_EPSILON)
_MIN_AABB_DIMENSION, _MIN_AABB_HALF_DIMENSION = 0.002, 0.001
_QUANTIZATION_MARGIN = 1.0  # setQuantizationValues' default, as btOptimizedBvh::build calls it
_QUANTIZED_RANGE = 65533.0


class WallRaysError(RuntimeError):
    """Triangles this caster cannot take, or a cast that differs from pybullet's."""


class _Quantization:
    """btQuantizedBvh's quantization of one mesh (setQuantizationValues on the mesh's box, as
    btOptimizedBvh::build calls it), in float64 numpy: the same IEEE operations."""

    def __init__(self, vertices: np.ndarray) -> None:
        clamp = _QUANTIZATION_MARGIN
        self.low = vertices.min(axis=0) - clamp
        self.high = vertices.max(axis=0) + clamp
        self.quant = _QUANTIZED_RANGE / (self.high - self.low)
        self.low = np.minimum(self.low, self.unquantize(self.quantize(self.low, False)) - clamp)
        self.quant = _QUANTIZED_RANGE / (self.high - self.low)
        self.high = np.maximum(self.high, self.unquantize(self.quantize(self.high, True)) + clamp)
        self.quant = _QUANTIZED_RANGE / (self.high - self.low)

    def quantize(self, points: np.ndarray, is_max: bool) -> np.ndarray:
        v = (points - self.low) * self.quant
        return (v + 1.0).astype(np.int64) | 1 if is_max else v.astype(np.int64) & 0xFFFE

    def unquantize(self, q: np.ndarray) -> np.ndarray:
        return q.astype(np.float64) / self.quant + self.low

    def leaf_boxes(self, tris: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Each triangle's leaf node box (QuantizedNodeTriangleCallback): quantized min, max."""
        lo, hi = tris.min(axis=1), tris.max(axis=1)
        thin = hi - lo < _MIN_AABB_DIMENSION
        hi = np.where(thin, hi + _MIN_AABB_HALF_DIMENSION, hi)
        lo = np.where(thin, lo - _MIN_AABB_HALF_DIMENSION, lo)
        return self.quantize(lo, False), self.quantize(hi, True)


@numba.njit(cache=True, nogil=True)
def _quantize_clamped(value, low, high, quant, is_max):
    """quantizeWithClamp of one coordinate."""
    if value < low:
        value = low
    if high < value:
        value = high
    v = (value - low) * quant
    return (int(v + 1.0) | 1) if is_max else (int(v) & 0xFFFE)


@numba.njit(cache=True, nogil=True)
def _quantize_ray(fx, fy, fz, tx, ty, tz, low, high, quant, out_lo, out_hi):
    """The ray's box (setMin / setMax of its ends, + the cast's zero extents) quantized with
    clamping into one mesh's steps."""
    ends = ((fx, tx), (fy, ty), (fz, tz))
    for k in range(3):
        a, b = ends[k]
        lo = b if b < a else a
        hi = b if a < b else a
        out_lo[k] = _quantize_clamped(lo + 0.0, low[k], high[k], quant[k], False)
        out_hi[k] = _quantize_clamped(hi + 0.0, low[k], high[k], quant[k], True)


@numba.njit(cache=True, nogil=True)
def _crossing(normals, dists, t, fx, fy, fz, tx, ty, tz, best):
    """processTriangle's start for triangle t and the ray (f -> t): the fraction at which the
    ray crosses the triangle's plane if it does below `best`, else -1. (The normal, its dot
    with vertex 0 and the edge tolerance are per-triangle values Bullet computes the same way
    on every call.)"""
    nx, ny, nz = normals[t, 0], normals[t, 1], normals[t, 2]
    dist = dists[t]
    dist_a = nx * fx + ny * fy + nz * fz
    dist_a -= dist
    dist_b = nx * tx + ny * ty + nz * tz
    dist_b -= dist
    if dist_a * dist_b >= 0.0:
        return -1.0
    distance = dist_a / (dist_a - dist_b)
    return distance if distance < best else -1.0


@numba.njit(cache=True, nogil=True)
def _inside(tris, normals, tolerances, t, fx, fy, fz, tx, ty, tz, distance):
    """processTriangle's edge tests: the plane crossing at `distance` lies in triangle t, to
    within Bullet's edge tolerance."""
    nx, ny, nz = normals[t, 0], normals[t, 1], normals[t, 2]
    tolerance = tolerances[t]
    s = 1.0 - distance
    px, py, pz = s * fx + distance * tx, s * fy + distance * ty, s * fz + distance * tz
    ux, uy, uz = tris[t, 0, 0] - px, tris[t, 0, 1] - py, tris[t, 0, 2] - pz  # v0p
    vx, vy, vz = tris[t, 1, 0] - px, tris[t, 1, 1] - py, tris[t, 1, 2] - pz  # v1p
    cx, cy, cz = uy * vz - uz * vy, uz * vx - ux * vz, ux * vy - uy * vx  # cp0 = v0p x v1p
    if not cx * nx + cy * ny + cz * nz >= tolerance:
        return False
    wx, wy, wz = tris[t, 2, 0] - px, tris[t, 2, 1] - py, tris[t, 2, 2] - pz  # v2p
    cx, cy, cz = vy * wz - vz * wy, vz * wx - vx * wz, vx * wy - vy * wx  # cp1 = v1p x v2p
    if not cx * nx + cy * ny + cz * nz >= tolerance:
        return False
    cx, cy, cz = wy * uz - wz * uy, wz * ux - wx * uz, wx * uy - wy * ux  # cp2 = v2p x v0p
    return cx * nx + cy * ny + cz * nz >= tolerance


@numba.njit(cache=True, nogil=True)
def _in_leaf_box(t, m, qlo, qhi, blo, bhi, ray_qlo, ray_qhi, fx, fy, fz, ix, iy, iz, sx, sy, sz, lam):
    """walkStacklessQuantizedTreeAgainstRay's test of triangle t's leaf (in mesh m): the
    quantized boxes overlap (testQuantizedAabbAgainstQuantizedAabb) and the ray meets the
    unquantized box within its length (btRayAabb2, lambda in metres along the normalized
    direction)."""
    if (ray_qlo[m, 0] > qhi[t, 0] or ray_qhi[m, 0] < qlo[t, 0] or ray_qlo[m, 2] > qhi[t, 2]
            or ray_qhi[m, 2] < qlo[t, 2] or ray_qlo[m, 1] > qhi[t, 1] or ray_qhi[m, 1] < qlo[t, 1]):
        return False
    tmin = ((bhi[t, 0] if sx else blo[t, 0]) - fx) * ix
    tmax = ((blo[t, 0] if sx else bhi[t, 0]) - fx) * ix
    tymin = ((bhi[t, 1] if sy else blo[t, 1]) - fy) * iy
    tymax = ((blo[t, 1] if sy else bhi[t, 1]) - fy) * iy
    if tmin > tymax or tymin > tmax:
        return False
    if tymin > tmin:
        tmin = tymin
    if tymax < tmax:
        tmax = tymax
    tzmin = ((bhi[t, 2] if sz else blo[t, 2]) - fz) * iz
    tzmax = ((blo[t, 2] if sz else bhi[t, 2]) - fz) * iz
    if tmin > tzmax or tzmin > tmax:
        return False
    if tzmin > tmin:
        tmin = tzmin
    if tzmax < tmax:
        tmax = tzmax
    return tmin < lam and tmax > 0.0


@numba.njit(cache=True, nogil=True)
def _cast(origins, ends, tris, normals, dists, tolerances, mesh, qlo, qhi, blo, bhi,
          mesh_low, mesh_high, mesh_quant, x0, y0, cell, nx, ny, starts, items, out):
    """Each ray's least hit fraction (NO_HIT: none) into `out`, walking the grid's cells along
    its footprint (Amanatides and Woo) until a hit lies before the next cell."""
    meshes = mesh_low.shape[0]
    ray_qlo = np.empty((meshes, 3), np.int64)
    ray_qhi = np.empty((meshes, 3), np.int64)
    ready = np.zeros(meshes, np.bool_)
    for r in range(origins.shape[0]):
        fx, fy, fz = origins[r, 0], origins[r, 1], origins[r, 2]
        tx, ty, tz = ends[r, 0], ends[r, 1], ends[r, 2]
        # the ray as walkStacklessQuantizedTreeAgainstRay prepares it
        dx, dy, dz = tx - fx, ty - fy, tz - fz
        length2 = dx * dx + dy * dy + dz * dz
        if length2 >= _EPSILON * _EPSILON:  # safeNormalize: *= 1 / sqrt
            scale = 1.0 / math.sqrt(length2)
            ux, uy, uz = dx * scale, dy * scale, dz * scale
        else:
            ux, uy, uz = 1.0, 0.0, 0.0
        lam = ux * dx + uy * dy + uz * dz
        ix = _LARGE_FLOAT if ux == 0.0 else 1.0 / ux
        iy = _LARGE_FLOAT if uy == 0.0 else 1.0 / uy
        iz = _LARGE_FLOAT if uz == 0.0 else 1.0 / uz
        sx, sy, sz = ix < 0.0, iy < 0.0, iz < 0.0
        ready[:] = False  # the ray's quantized box in each mesh, made when first needed
        best = NO_HIT
        ox, oy = (fx - x0) / cell, (fy - y0) / cell
        ex, ey = (tx - x0) / cell, (ty - y0) / cell
        i, j = int(math.floor(ox)), int(math.floor(oy))
        last_i, last_j = int(math.floor(ex)), int(math.floor(ey))
        gx, gy = ex - ox, ey - oy
        step_i = 1 if gx > 0.0 else -1
        step_j = 1 if gy > 0.0 else -1
        if gx != 0.0:
            delta_x = abs(1.0 / gx)
            next_x = ((i + 1 - ox) if gx > 0.0 else (ox - i)) * delta_x
        else:
            delta_x = next_x = math.inf
        if gy != 0.0:
            delta_y = abs(1.0 / gy)
            next_y = ((j + 1 - oy) if gy > 0.0 else (oy - j)) * delta_y
        else:
            delta_y = next_y = math.inf
        for _ in range(abs(last_i - i) + abs(last_j - j) + 1):  # the cells from the first to the last
            if 0 <= i < nx and 0 <= j < ny:
                c = i * ny + j
                for k in range(starts[c], starts[c + 1]):
                    # Bullet's tests in a cheaper order (a triangle counts when all pass): the
                    # plane crossing, the leaf box, the edges
                    t = items[k]
                    distance = _crossing(normals, dists, t, fx, fy, fz, tx, ty, tz, best)
                    if distance < 0.0:
                        continue
                    m = mesh[t]
                    if not ready[m]:
                        _quantize_ray(fx, fy, fz, tx, ty, tz, mesh_low[m], mesh_high[m], mesh_quant[m],
                                      ray_qlo[m], ray_qhi[m])
                        ready[m] = True
                    if (_in_leaf_box(t, m, qlo, qhi, blo, bhi, ray_qlo, ray_qhi, fx, fy, fz, ix, iy, iz, sx, sy, sz, lam)
                            and _inside(tris, normals, tolerances, t, fx, fy, fz, tx, ty, tz, distance)):
                        best = distance
            leave = min(next_x, next_y)  # the fraction at which the ray leaves this cell
            # (the 1e-9 keeps a hit on the cell's border from ending the walk before the cell
            # that holds a still nearer one; a footprint is in every cell it comes within
            # FOOTPRINT_MARGIN of, so a hit is found in the cell the crossing lies in)
            if best < leave - 1e-9 or leave > 1.0 + 1e-9:
                break
            if next_x < next_y:
                next_x += delta_x
                i += step_i
            else:
                next_y += delta_y
                j += step_j
        out[r] = best


@numba.njit(cache=True)
def _cells_of(seg, margin, x0, y0, cell, nx, ny, count_only, starts, fill, items):
    """The cells each footprint segment (x0, y0, x1, y1) comes within `margin` of: counted
    into starts[c + 1] (count_only) or written into items at fill[c]."""
    half = 0.5 * cell * math.sqrt(2.0)
    for t in range(seg.shape[0]):
        ax, ay, bx, by = seg[t, 0], seg[t, 1], seg[t, 2], seg[t, 3]
        m = margin[t]
        i0 = max(0, int(math.floor((min(ax, bx) - m - x0) / cell)))
        i1 = min(nx - 1, int(math.floor((max(ax, bx) + m - x0) / cell)))
        j0 = max(0, int(math.floor((min(ay, by) - m - y0) / cell)))
        j1 = min(ny - 1, int(math.floor((max(ay, by) + m - y0) / cell)))
        vx, vy = bx - ax, by - ay
        length2 = vx * vx + vy * vy
        for i in range(i0, i1 + 1):
            for j in range(j0, j1 + 1):
                # the cell's centre within half its diagonal + margin of the segment: a superset
                # of the cells the widened segment touches
                px, py = x0 + (i + 0.5) * cell, y0 + (j + 0.5) * cell
                u = 0.0 if length2 == 0.0 else min(1.0, max(0.0, ((px - ax) * vx + (py - ay) * vy) / length2))
                qx, qy = ax + u * vx - px, ay + u * vy - py
                if qx * qx + qy * qy > (half + m) ** 2:
                    continue
                c = i * ny + j
                if count_only:
                    starts[c + 1] += 1
                else:
                    items[fill[c]] = t
                    fill[c] += 1


class _Triangles:
    """Vertical triangles with what Bullet computes of them: normal, plane offset, edge
    tolerance, and the leaf box of the mesh each belongs to."""

    def __init__(self, tris: np.ndarray, mesh: np.ndarray, qlo: np.ndarray, qhi: np.ndarray,
                 quantizations: list[_Quantization]) -> None:
        self.tris = np.ascontiguousarray(tris, dtype=np.float64)
        v0, v1, v2 = self.tris[:, 0], self.tris[:, 1], self.tris[:, 2]
        e10, e20 = v1 - v0, v2 - v0
        n = np.empty((len(tris), 3))  # v10.cross(v20), as btVector3::cross
        n[:, 0] = e10[:, 1] * e20[:, 2] - e10[:, 2] * e20[:, 1]
        n[:, 1] = e10[:, 2] * e20[:, 0] - e10[:, 0] * e20[:, 2]
        n[:, 2] = e10[:, 0] * e20[:, 1] - e10[:, 1] * e20[:, 0]
        self.normals = n
        self.dists = v0[:, 0] * n[:, 0] + v0[:, 1] * n[:, 1] + v0[:, 2] * n[:, 2]  # vert0.dot(triangleNormal)
        length2 = n[:, 0] * n[:, 0] + n[:, 1] * n[:, 1] + n[:, 2] * n[:, 2]  # triangleNormal.length2()
        self.tolerances = length2 * -0.0001  # edge_tolerance
        self.mesh = np.ascontiguousarray(mesh, dtype=np.int64)
        self.qlo, self.qhi = np.ascontiguousarray(qlo), np.ascontiguousarray(qhi)
        self.blo = np.empty((len(tris), 3))
        self.bhi = np.empty((len(tris), 3))
        for m, q in enumerate(quantizations):  # unQuantize of each leaf box, in its mesh's steps
            mine = self.mesh == m
            self.blo[mine], self.bhi[mine] = q.unquantize(self.qlo[mine]), q.unquantize(self.qhi[mine])
        self.mesh_low = np.array([q.low for q in quantizations]).reshape(-1, 3)
        self.mesh_high = np.array([q.high for q in quantizations]).reshape(-1, 3)
        self.mesh_quant = np.array([q.quant for q in quantizations]).reshape(-1, 3)


class _SlabGrid:
    """The triangles that span one slab between planes, in a 2-D grid of their footprints."""

    def __init__(self, tri: _Triangles, cell: float) -> None:
        self.tri = tri
        xy = tri.tris[:, :, :2]
        # a vertical triangle's footprint is the segment between its two farthest-apart corners
        pairs = ((0, 1), (1, 2), (0, 2))
        gaps = np.stack([np.hypot(*(xy[:, a] - xy[:, b]).T) for a, b in pairs], axis=1)
        a, b = np.array(pairs)[gaps.argmax(axis=1)].T
        rows = np.arange(len(xy))
        seg = np.ascontiguousarray(np.concatenate([xy[rows, a], xy[rows, b]], axis=1))
        spread = np.linalg.norm(tri.tris.max(axis=1) - tri.tris.min(axis=1), axis=1)
        margin = FOOTPRINT_MARGIN * spread + FOOTPRINT_MARGIN_MIN
        lo = xy.reshape(-1, 2).min(axis=0) - cell
        hi = xy.reshape(-1, 2).max(axis=0) + cell
        self.cell = max(cell, math.sqrt(float(np.prod(hi - lo)) / MAX_CELLS))
        self.x0, self.y0 = float(lo[0]), float(lo[1])
        self.nx, self.ny = (int(v) for v in np.ceil((hi - lo) / self.cell))
        starts = np.zeros(self.nx * self.ny + 1, np.int64)
        none = np.zeros(0, np.int64)
        _cells_of(seg, margin, self.x0, self.y0, self.cell, self.nx, self.ny, True, starts, none, none)
        np.cumsum(starts, out=starts)
        self.starts = starts
        self.items = np.empty(int(starts[-1]), np.int64)
        fill = starts[:-1].copy()
        _cells_of(seg, margin, self.x0, self.y0, self.cell, self.nx, self.ny, False, starts, fill, self.items)

    def fractions(self, origins: np.ndarray, ends: np.ndarray) -> np.ndarray:
        t = self.tri
        out = np.empty(len(origins))
        _cast(origins, ends, t.tris, t.normals, t.dists, t.tolerances, t.mesh, t.qlo, t.qhi, t.blo, t.bhi,
              t.mesh_low, t.mesh_high, t.mesh_quant, self.x0, self.y0, self.cell, self.nx, self.ny,
              self.starts, self.items, out)
        return out


class WallRays:
    """Upright boxes' vertical faces for rays that keep between their tops and bottoms; each
    `add_boxes` call is one ray mesh of the world's client (a floor's)."""

    def __init__(self, cell: float = DEFAULT_CELL) -> None:
        self.cell = cell
        self.planes = np.zeros(0)  # heights of the left-out horizontal triangles
        self._planes: list[float] = []  # the same, for bisect
        self._tris = np.zeros((0, 3, 3))
        self._mesh = np.zeros(0, np.int64)
        self._qlo = np.zeros((0, 3), np.int64)
        self._qhi = np.zeros((0, 3), np.int64)
        self._quantizations: list[_Quantization] = []
        self._grids: dict[int, _SlabGrid | None] = {}  # slab index -> its grid (None: nothing spans it)

    def add_boxes(self, vertices, indices, horizontal) -> None:
        """One mesh's triangles (`indices`, three a triangle) as pybullet holds it; those not
        flagged `horizontal` are kept, the flagged ones' heights join `planes`. Refuses a kept
        triangle that is not vertical (its footprint would not be a segment)."""
        vertices = np.asarray(vertices, dtype=np.float64)
        triangles = np.asarray(indices, dtype=np.intc).reshape(-1, 3)
        horizontal = np.asarray(horizontal, dtype=bool)
        if not len(triangles):
            return
        flat_z = vertices[triangles[horizontal]][:, :, 2]
        if not (flat_z == flat_z[:, :1]).all():
            raise WallRaysError("a triangle flagged horizontal has vertices at different heights")
        kept = vertices[triangles[~horizontal]]
        e10, e20 = kept[:, 1] - kept[:, 0], kept[:, 2] - kept[:, 0]
        if len(kept) and np.abs(e10[:, 0] * e20[:, 1] - e10[:, 1] * e20[:, 0]).max() > 1e-9 * (
                1.0 + np.abs(kept).max()) ** 2:
            raise WallRaysError("a triangle not flagged horizontal is not vertical")
        quantization = _Quantization(vertices[triangles.ravel()])
        qlo, qhi = quantization.leaf_boxes(kept)
        self._quantizations.append(quantization)
        self._tris = np.concatenate([self._tris, kept])
        self._mesh = np.concatenate([self._mesh, np.full(len(kept), len(self._quantizations) - 1)])
        self._qlo, self._qhi = np.concatenate([self._qlo, qlo]), np.concatenate([self._qhi, qhi])
        self.planes = np.unique(np.concatenate([self.planes, flat_z[:, 0]]))
        self._planes = self.planes.tolist()
        self._grids.clear()

    def between(self, origins: np.ndarray, ends: np.ndarray) -> bool:
        """No ray reaches from one side of a left-out plane to the other, or onto it."""
        return self._slab(origins, ends) is not None

    def fractions(self, origins: np.ndarray, ends: np.ndarray) -> np.ndarray | None:
        """Each ray's hit fraction (NO_HIT: none), as rayTestBatch reports it; None for a batch
        not `between` the planes (or with a non-finite coordinate: pybullet's cast decides)."""
        origins, ends = _rays(origins, ends)
        k = self._slab(origins, ends)
        if k is None or not (np.isfinite(origins).all() and np.isfinite(ends).all()):
            return None
        grid = self._grid(k)
        return np.full(len(origins), NO_HIT) if grid is None else grid.fractions(origins, ends)

    def ranges(self, origins: np.ndarray, ends: np.ndarray, length: float) -> np.ndarray | None:
        """Each ray's hit as a range (its fraction of `length`; inf: no hit), as
        twin.lidar.ranges_from_hits reads rayTestBatch's; None for a batch not `between`."""
        f = self.fractions(origins, ends)
        if f is None:
            return None
        return np.where(f < NO_HIT, f * length, np.inf)

    def check_against(self, client: int, mask: int, origins: np.ndarray, ends: np.ndarray) -> None:
        """WallRaysError unless these rays (which must keep `between` the planes) hit here as
        pybullet.rayTestBatch casts them in `client` under `mask` (against the whole boxes)."""
        ours = self.fractions(origins, ends)
        if ours is None:
            raise WallRaysError("the ray check's rays span a box's top or bottom")
        theirs = p.rayTestBatch(origins, ends, numThreads=1, collisionFilterMask=mask, physicsClientId=client)
        theirs = [t[2] if t[0] >= 0 else NO_HIT for t in theirs]
        if theirs != ours.tolist():
            bad = sum(a != b for a, b in zip(theirs, ours.tolist(), strict=True))
            raise WallRaysError(f"{bad} of {len(theirs)} rays hit differently from pybullet.rayTestBatch: this "
                                "pybullet's ray test is not the one twin/wall_rays.py follows")

    def _slab(self, origins: np.ndarray, ends: np.ndarray) -> int | None:
        """The index of the slab between planes that holds every ray, or None."""
        if not len(origins):
            return None
        z = np.concatenate((origins[:, 2], ends[:, 2]))
        lo, hi = float(z.min()), float(z.max())
        k = bisect.bisect_left(self._planes, lo)
        if k < len(self._planes) and self._planes[k] <= hi:
            return None
        return k

    def _grid(self, k: int) -> _SlabGrid | None:
        if k not in self._grids:
            below = self._planes[k - 1] if k > 0 else -math.inf
            above = self._planes[k] if k < len(self._planes) else math.inf
            z = self._tris[:, :, 2]
            spans = (z.min(axis=1) < above) & (z.max(axis=1) > below)
            self._grids[k] = None if not spans.any() else _SlabGrid(_Triangles(
                self._tris[spans], self._mesh[spans], self._qlo[spans], self._qhi[spans], self._quantizations),
                self.cell)
        return self._grids[k]


def _rays(origins, ends) -> tuple[np.ndarray, np.ndarray]:
    o = np.ascontiguousarray(origins, dtype=np.float64)
    e = np.ascontiguousarray(ends, dtype=np.float64)
    if o.shape != e.shape or o.ndim != 2 or o.shape[1] != 3:
        raise ValueError(f"rays: origins {o.shape} and ends {e.shape} must both be (n, 3)")
    return o, e
