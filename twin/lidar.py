"""A simulated 2-D lidar: every beam is cast with rayTestBatch from the laser link's pose
at that beam's own moment of the scan, so a moving robot sees its scan skewed exactly
as a spinning RPLIDAR or a SICK mirror scanner shows it.

The simulation calls `advance` after each physics step with the laser pose before and
after it; the beams whose timestamps fall in that step are cast from poses interpolated
between the two. A LaserScan (REP 117: +inf no return, -inf too close, NaN invalid)
comes out when a scan's last beam has been measured.

The pose between physics steps is interpolated linearly (position and yaw).
"""

from __future__ import annotations

import math
import operator

import numba
import numpy as np
from twin.bullet import pybullet as p

from stack.msgs import Header, LaserScan, Time, positional
from twin.wall_rays import WallRays
from twin.collision import RAY_MASK
from twin.robots import LidarSpec

_UID, _FRACTION = operator.itemgetter(0), operator.itemgetter(2)  # of a rayTestBatch result
_laser_scan, _header = positional(LaserScan), positional(Header)
_SCAN_SCALARS = ("angle_min", "angle_max", "angle_increment", "time_increment", "scan_time", "range_min", "range_max")
RAY_EXTRA = 0.05  # cast a little past range_max so noise can push a return past it


def _rotation_matrix(q) -> tuple[float, ...]:
    """The 3 x 3 rotation matrix, row by row, of a unit quaternion in PyBullet's (x, y, z, w)
    order, in Python floats (a scan's dozen poses: numpy's per-call cost would be most of it)."""
    x, y, z, w = q
    return (1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w),
            2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w),
            2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y))


def _unwrap(angles: np.ndarray) -> np.ndarray:
    """np.unwrap(angles) of a 1-D array, without its dozen array operations when no step
    jumps by pi or more (a scan's yaws, 0.1 s apart): then it is angles[0], angles[1:] + 0.0."""
    a = angles.tolist()
    if all(abs(later - earlier) < math.pi for earlier, later in zip(a[:-1], a[1:], strict=True)):
        return np.array(a[:1] + [later + 0.0 for later in a[1:]])
    return np.unwrap(angles)


_COLUMNS_01 = operator.itemgetter(0, 3, 6, 1, 4, 7)  # of a row-by-row 3 x 3 matrix: its first two columns


@numba.njit(cache=True)
def _interp(x, xp, fp, slopes):  # pragma: no cover (compiled)
    """np.interp(x, xp, fp) of one x for increasing xp, with numpy's slopes and arithmetic
    (numpy/_core/src/multiarray/compiled_base.c arr_interp: slopes precomputed, the sample's own
    value at a sample point, the other end's formula if the first gives NaN)."""
    n = len(xp)
    if np.isnan(x):
        return x
    if x < xp[0]:
        return fp[0]
    if x > xp[n - 1]:
        return fp[n - 1]
    j = np.searchsorted(xp, x, side="right") - 1  # xp[j] <= x < xp[j + 1]
    if j == n - 1 or xp[j] == x:
        return fp[j]
    out = slopes[j] * (x - xp[j]) + fp[j]
    if np.isnan(out):
        out = slopes[j] * (x - xp[j + 1]) + fp[j + 1]
        if np.isnan(out) and fp[j] == fp[j + 1]:
            out = fp[j]
    return out


@numba.njit(cache=True)
def _beam_poses(beam_t, times, positions, yaws, columns, local, origins, dirs, back):  # pragma: no cover (compiled)
    """Each beam's origin (np.interp of the track's positions at its moment), its direction
    (x, y, 0) in the laser frame rotated by the first step at or after that moment, and `back`,
    the yaw interpolated to its moment less that step's: what the array code gave, bit for bit
    (tests/test_twin_step_speed.py). The rotation's columns are R00, R10, R20, R01, R11, R21
    (rows); each sum is einsum's, 0 + r0 x + r1 y + r2 0 from left to right, whose last term is
    +-0 and so leaves 0 + r0 x + r1 y as it is."""
    k = len(times)
    slopes = np.empty((4, k - 1))
    for i in range(k - 1):
        dt = times[i + 1] - times[i]
        for row in range(3):
            slopes[row, i] = (positions[row, i + 1] - positions[row, i]) / dt
        slopes[3, i] = (yaws[i + 1] - yaws[i]) / dt
    for b in range(len(beam_t)):
        t = beam_t[b]
        for row in range(3):
            origins[b, row] = _interp(t, times, positions[row], slopes[row])
        near = min(np.searchsorted(times, t), k - 1)  # side "left", clamped to the track's end
        lx, ly = local[0, b], local[1, b]
        for row in range(3):
            dirs[row, b] = (columns[row, near] * lx + 0.0) + columns[3 + row, near] * ly
        back[b] = _interp(t, times, yaws, slopes[3]) - yaws[near]


@numba.njit(cache=True)
def _turned_ends(origins, dirs, cos_back, sin_back, length, ends):  # pragma: no cover (compiled)
    """The rays' ends: each direction turned by its `back` angle (c x - s y, s x + c y), scaled
    to `length` and added to the origin, in the array code's order of operations."""
    for b in range(len(cos_back)):
        c, s = cos_back[b], sin_back[b]
        dx, dy = dirs[0, b], dirs[1, b]
        ends[b, 0] = origins[b, 0] + (c * dx - s * dy) * length
        ends[b, 1] = origins[b, 1] + (s * dx + c * dy) * length
        ends[b, 2] = origins[b, 2] + dirs[2, b] * length


class SimulatedLidar:
    def __init__(self, client: int, spec: LidarSpec, rng: np.random.Generator, first_scan_at: float = 0.0,
                 static_rays: WallRays | None = None):
        """`static_rays`: the world's static walls, where beams are cast while nothing moves
        (twin/world_builder.py, twin/wall_rays.py WallRays; None, or a batch it does not take:
        in `client`, by pybullet.rayTestBatch)."""
        self.client = client
        self.static_rays = static_rays
        self.spec = spec
        self.rng = rng
        n = spec.beam_count
        self.angles = spec.angle_min + spec.angle_increment * np.arange(n)
        self._local_dirs = np.stack([np.cos(self.angles), np.sin(self.angles), np.zeros(n)])  # rows x, y, z
        self._local_xy = self._local_dirs[:2].copy()  # z = 0: see _beam_poses
        self.bias = rng.uniform(-spec.systematic_error, spec.systematic_error) if spec.systematic_error > 0 else 0.0
        self.enabled = True
        self.noise_scale = 1.0  # >1 during a scripted noise burst
        self._scan_start = first_scan_at
        self._last_beam_offset = (n - 1) * spec.time_increment
        self._beam_offsets = np.arange(n) * spec.time_increment  # beam_time(all beams) - scan start
        self._track: list[tuple[float, tuple]] = []  # (time, laser pose) of the steps of this scan
        self.moving_world = False  # True: cast beams step by step (things move; see advance)
        self._true = np.full(n, np.inf)  # true ranges cast so far in this scan (moving_world)
        self._cast_upto = 0  # beams of this scan cast so far (moving_world)
        # sensor_msgs/LaserScan's scalars are float32: what a recorded scan carries (the same every scan)
        self._scalars = tuple(_float32(getattr(spec, name)) for name in _SCAN_SCALARS)  # in LaserScan's order
        self._intensity = np.float32(spec.intensity)
        self._none_dropped = np.zeros(n, dtype=bool)  # no dropout
        self.on_true_ranges = None  # called (scan start, true ranges) before each scan's noise (twin/tape.py)

    def beam_time(self, i) -> np.ndarray:
        return self._scan_start + np.asarray(i) * self.spec.time_increment

    def advance(self, t0: float, pose0, t1: float, pose1) -> list[LaserScan]:
        """Account for the physics step (t0, t1]; poses are (position, quaternion) of the laser.

        The laser's pose at every step of the scan is kept, and when the scan's last beam
        falls due all beams are cast in one batch, each from the pose interpolated at its
        own moment. In a static world this equals casting each beam as it falls due, at a
        fraction of the cost of a ray batch per step. When things move (`moving_world`:
        people, twin/people.py) the beams that fell due in this step are cast now, against
        the world as it stands at the step's end (within one physics step of each beam).
        """
        if not self._track:
            self._track.append((t0, pose0))
        self._track.append((t1, pose1))
        scans = []
        while True:
            if self.moving_world:
                due = int(np.searchsorted(self._scan_start + self._beam_offsets, t1, side="right"))
                if due > self._cast_upto:
                    beams = np.arange(self._cast_upto, due)
                    self._true[beams] = self._cast_beams(beams, self._track[-2:])  # they fell in this step
                    self._cast_upto = due
            if self._scan_start + self._last_beam_offset > t1:
                break
            true = self._true.copy() if self.moving_world else self._cast_scan()
            if self.on_true_ranges is not None:
                self.on_true_ranges(self._scan_start, true)
            scan = self._finish_scan(true)
            if self.enabled:  # a lidar that dropped out publishes nothing, as its driver does
                scans.append(scan)
            self._scan_start += self.spec.scan_time
            self._cast_upto = 0
            self._track = self._track[-2:]  # the next scan's first beams may fall between these
        return scans

    def restart_track(self, t: float, pose) -> None:
        """After a kidnap: beams still to come are cast from the new place only."""
        self._track = [(t, pose)]

    def _cast_scan(self) -> np.ndarray:
        return self._cast_beams(None)

    def _cast_beams(self, beams: np.ndarray | None, track: list | None = None) -> np.ndarray:
        """True ranges of the given beams of the current scan (None: all), each cast from its
        own moment interpolated on `track` (default: the scan's whole track)."""
        track = self._track if track is None else track
        times = np.array([t for t, _ in track])
        positions = np.array([pose[0] for _, pose in track]).T  # rows x, y, z
        columns = np.array([_COLUMNS_01(_rotation_matrix(pose[1])) for _, pose in track]).T
        yaws = _unwrap(np.arctan2(columns[1], columns[0]))
        if beams is None:
            beam_t, local = self._scan_start + self._beam_offsets, self._local_xy
        else:
            beam_t, local = self.beam_time(beams), self._local_xy[:, beams]
        rays = np.empty((2, len(beam_t), 3))  # origins, ends: each C-contiguous (n, 3) as the ray cast takes them
        origins, ends = rays
        dirs = np.empty((3, len(beam_t)))  # rows x, y, z
        back = np.empty(len(beam_t))
        # Roll and pitch (the robot rocking on its casters) come from the first step at or after
        # each beam's moment (within one physics step of it), the yaw interpolated to that moment:
        # `back` turns each beam from that step's yaw to its own (numpy's cos and sin).
        _beam_poses(beam_t, times, positions, yaws, columns, local, origins, dirs, back)
        length = self.spec.range_max + RAY_EXTRA
        _turned_ends(origins, dirs, np.cos(back), np.sin(back), length, ends)
        if self.static_rays is not None and not self.moving_world:  # what moves is only in the world's client
            ranges = self.static_rays.ranges(origins, ends, length)
            if ranges is not None:  # None: a ray spans a box's top or bottom (the world's mesh has them)
                return ranges
        hits = p.rayTestBatch(origins, ends, numThreads=1, collisionFilterMask=RAY_MASK, physicsClientId=self.client)
        return ranges_from_hits(hits, length)

    def _finish_scan(self, true: np.ndarray) -> LaserScan:
        s = self.spec
        noise = self.rng.normal(0.0, 1.0, s.beam_count)
        dropped = self.rng.random(s.beam_count) < s.dropout_prob if s.dropout_prob > 0 else self._none_dropped
        ranges = np.empty(s.beam_count, dtype=np.float32)
        intensities = np.empty(s.beam_count, dtype=np.float32)
        _noisy_ranges(true, noise, dropped, self.bias, s.noise_near_limit, s.noise_sigma_near, s.noise_sigma_rel,
                      self.noise_scale, s.range_min, s.range_max, self._intensity, ranges, intensities)
        return _laser_scan(_header(Time.from_seconds(self._scan_start), s.frame_id), *self._scalars,
                           ranges, intensities)


@numba.njit(cache=True)
def _noisy_ranges(true, noise, dropped, bias, near_limit, sigma_near, sigma_rel, scale, range_min, range_max,
                  intensity, ranges, intensities):  # pragma: no cover (compiled)
    """The published ranges (float32) and intensities of a scan's true ranges: plus the bias and
    each beam's standard normal draw `noise` times the profile's sigma (LidarSpec.noise_sigma:
    sigma_near below near_limit, else sigma_rel x the range; the true range 0 where there is
    none) times `scale`; +inf where no return or `dropped`, +inf past range_max, -inf below
    range_min; intensity where finite, else 0. Elementwise, in numpy's order of operations, so
    bit for bit what the array code gave (tests/test_twin_step_speed.py)."""
    for i in range(len(true)):
        t = true[i]
        finite = np.isfinite(t)
        r = t if finite else 0.0
        sigma = sigma_near if r < near_limit else sigma_rel * r
        if scale != 1.0:  # x * 1.0 is x
            sigma = sigma * scale
        v = (t + bias) + noise[i] * sigma
        if not finite or dropped[i]:
            v = np.inf
        if v > range_max:
            v = np.inf
        if v < range_min:
            v = -np.inf
        f = np.float32(v)
        ranges[i] = f
        intensities[i] = intensity if np.isfinite(f) else np.float32(0.0)


def ranges_from_hits(hits: list, length: float) -> np.ndarray:
    """Ranges from rayTestBatch's results (a hit's fraction of the ray's length; inf for no hit)."""
    n = len(hits)
    hit = np.fromiter(map(_UID, hits), dtype=np.int64, count=n) >= 0
    return np.where(hit, np.fromiter(map(_FRACTION, hits), dtype=np.float64, count=n) * length, np.inf)


def _float32(value: float) -> float:
    return float(np.float32(value))
