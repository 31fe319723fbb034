"""Full grid Markov localization (Fox, Burgard, Thrun): paper 000's accuracy and cost baseline.

The belief is a probability per state (x, y, theta) on a regular grid: lattice cells of
``cell_size`` over the map (only cells whose centre is on a FREE map cell are states, see
``stack.maps.expected_ranges.StateLattice``) times ``360 / heading_step_deg`` headings.
Each filter update is Fox's three parts:

* **prediction**: the odometry accumulated since the last update (the update happens
  once it exceeds ``update_min_d`` or ``update_min_a``, as in nav2 AMCL) moves the belief
  as a convolution on the grid. Each heading layer is shifted by the motion rotated into
  that heading (a bilinear split of the fractional shift over the four neighbouring
  integer shifts; layers with the same integer shift are moved by one array operation),
  the layers are rotated by the heading change (split between the two nearest whole
  heading steps, wrapping), and the result is blurred by a separable Gaussian whose
  sigmas grow with the motion through nav2's alpha1..alpha4 (odometry model
  rot1 / trans / rot2; theta blur wraps around). Mass moved onto non-free cells or off
  the map is dropped (a robot cannot be there);
* **update**: the full per-beam beam model, the mixture of hit (Gaussian around the
  expected range, ``sigma_hit``), short (exponential, ``lambda_short``, truncated at the
  expected range), max (point mass at range_max) and random (uniform) with weights
  ``z_hit``, ``z_short``, ``z_max``, ``z_rand``, multiplied over EVERY used beam for EVERY
  state, in log space: the Nx * Ny * Ntheta * Ndata evaluations paper 000 charges it;
* **normalisation**.

How the update's N x B evaluations are done fast, without changing the model: the
expected range of every (cell, heading, beam) comes from the precomputed
``ExpectedRangeTable`` (cast once per map and parameters, in absolute directions, so
heading h and beam a read direction h + a), stored as 1 cm codes. For each scan the
mixture is evaluated once per beam for every possible code (B x ~400 values, a lookup
table); the update then reads, for every state and beam, the table entry of its expected
range and adds it to the state's log-likelihood. That is still one evaluation per state
and beam (one gather and one add each), float32, chunked over cells.

Two deliberate choices beyond nav2's beam model:

* a max-range reading (``+inf`` or >= range_max) is explained by the max component AND by
  the hit component's mass beyond range_max (1 - Phi((range_max - r) / sigma_hit)), so a
  max reading says "no obstacle within range" (the SICK's 4 m sees nothing down most of
  the 25 m corridor) instead of being uninformative;
* the state is the pose of the LASER (where the table's rays start); the laser mount
  ``laser_x``, ``laser_y``, ``laser_yaw_deg`` (base_footprint -> laser frame, from the
  robot's URDF) converts odometry (of the base) and estimates (of the base).

Input per REP 117: NaN and -inf ranges and finite readings below range_min are ignored,
+inf and readings >= range_max are max readings; a scan with no usable beam does not
update. Without any odometry every scan is an update (a robot standing still).

The estimate is the best state (the argmax), refined to the belief-weighted mean over
the +-``estimate_window`` cells and headings around it (0: the argmax itself), with
``best_probability`` = the mass of the argmax state. The covariance is the belief's second
moment about the estimate (all states, heading differences wrapped) plus the
discretisation's own variance (cell^2 / 12, heading_step^2 / 12).

``hypotheses`` counts the modes as nav2 AMCL counts particle clusters: the states holding
at least ``mode_threshold`` times the best state's probability are put into bins of
``mode_bin_size`` x ``mode_bin_size`` x ``mode_bin_angle_deg`` (nav2's kd-tree bins,
0.5 m x 0.5 m x 10 degrees; the angle rounded to whole heading steps), and occupied bins
that touch (26-neighbours, headings wrapping) form one cluster. A cluster holding at
least ``mode_min_mass`` of the probability is a mode. (The bins matter: with 361 beams
the posterior is so sharp that the best states of neighbouring headings can sit two
cells apart, which cell-level connectivity would count as two modes.) A mode whose
position spread (sqrt of the summed x and y variances) exceeds ``mode_max_std`` or whose
circular heading std exceeds ``mode_max_heading_std_deg`` is not a pose hypothesis but an
unresolved region; while there is one, ``hypotheses`` is 0 (as dead reckoning reports
without a pose). So the uniform start reports 0 and a belief collapsed onto one pose 1.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

from stack.localizer import PoseEstimate, StackConfigError, check_params, register
from stack.maps import OccupancyGrid
from stack.maps.expected_ranges import (ExpectedRangeTable, beam_direction_offsets, direction_subdivision,
                                        expected_range_table, state_lattice)
from stack.msgs import LaserScan, Odometry, Pose, PoseWithCovariance, Time

# Defaults: paper 000's corridor grid (10 cm, 4 degrees); nav2 AMCL's names and defaults
# for the motion model, the update thresholds and the beam model; all beams (paper 000's
# full ML count Nx * Ny * Ntheta * Ndata).
DEFAULTS: dict = {
    "cell_size": 0.10,             # m, paper 000 corridor: 250 x 70 cells of 10 cm
    "heading_step_deg": 4.0,       # paper 000 corridor: 4 degree heading grid
    "alpha1": 0.2, "alpha2": 0.2, "alpha3": 0.2, "alpha4": 0.2,  # nav2 AMCL defaults
    "update_min_d": 0.25,          # m, nav2 AMCL
    "update_min_a": 0.2,           # rad, nav2 AMCL
    "sigma_hit": 0.2,              # m, nav2 AMCL
    "lambda_short": 0.1,           # 1/m, nav2 AMCL
    "z_hit": 0.5, "z_short": 0.05, "z_max": 0.05, "z_rand": 0.5,  # nav2 AMCL
    "max_beams": None,             # None: every beam (nav2's default is 60)
    "laser_x": 0.0, "laser_y": 0.0, "laser_yaw_deg": 0.0,  # base -> laser mount (URDF)
    "table_range_resolution": 0.01,    # m per code of the expected-range table
    "beam_angle_tolerance_deg": 0.25,  # max rounding of a beam direction onto the table
    "table_cache_dir": "",         # "" = cache tables in memory only
    "estimate_window": 1,          # cells / heading steps around the argmax averaged
    "mode_threshold": 0.01,        # states >= this x the best state's probability form modes
    "mode_bin_size": 0.5,          # m; clusters are joined in bins of this size (nav2's pf kd-tree)
    "mode_bin_angle_deg": 10.0,    # deg; likewise in heading (rounded to whole heading steps)
    "mode_min_mass": 0.05,         # a component with at least this mass is a mode
    "mode_max_std": 0.5,           # m; a wider mode is an unresolved region
    "mode_max_heading_std_deg": 30.0,  # deg; likewise in heading
}
PARAM_TYPES: dict[str, type] = {k: float for k in DEFAULTS}
PARAM_TYPES.update(max_beams=int, estimate_window=int, table_cache_dir=str)

STATES_PER_CHUNK = 1_500_000  # states (headings x cells) whose log-likelihoods are summed at once
LOG_FLOOR = 1e-30  # p below this is taken as this in the beam model's log (z weights of 0)
COV_UNUSED = 1e6  # variance reported for z, roll and pitch (a planar estimate)
SIGMA_NEGLIGIBLE = 1e-3  # a blur below this many cells / heading steps is skipped
MIN_TRANS_FOR_ROT1 = 0.01  # m; nav2: below this the motion is a pure rotation (rot1 = 0)


@register("markov")
def _create(grid: OccupancyGrid, params: dict, rng: np.random.Generator) -> "GridMarkov":
    check_params("markov", params, PARAM_TYPES)
    markov = GridMarkov(grid, {**DEFAULTS, **params})
    markov.mount_from_params = any(k in params for k in ("laser_x", "laser_y", "laser_yaw_deg"))
    return markov


def _wrap(a):
    return (np.asarray(a) + np.pi) % (2.0 * np.pi) - np.pi


def _compose(a, b):
    """SE(2) a * b for (x, y, yaw) tuples."""
    c, s = math.cos(a[2]), math.sin(a[2])
    return (a[0] + c * b[0] - s * b[1], a[1] + s * b[0] + c * b[1], float(_wrap(a[2] + b[2])))


def _inverse(a):
    c, s = math.cos(a[2]), math.sin(a[2])
    return (-(c * a[0] + s * a[1]), s * a[0] - c * a[1], -a[2])


@dataclass(frozen=True)
class UsableBeams:
    """The beams of a scan the update uses: relative angles, ranges, max-reading flags."""

    index: np.ndarray  # (B,) beam indices in the scan
    ranges: np.ndarray  # (B,) float64; range_max for max readings
    is_max: np.ndarray  # (B,) bool


def usable_beams(scan: LaserScan, max_beams: int | None) -> UsableBeams:
    """REP 117: NaN, -inf and finite readings below range_min are ignored; +inf and finite
    readings >= range_max are max readings. ``max_beams`` picks that many beams evenly
    over the whole scan first (as nav2 does), then drops the unusable ones."""
    r = np.asarray(scan.ranges, dtype=np.float64)
    n = r.size
    idx = np.arange(n)
    if max_beams is not None and max_beams < n:
        idx = np.unique(np.round(np.linspace(0, n - 1, max_beams)).astype(np.int64)) if max_beams > 1 \
            else np.array([0], dtype=np.int64)
    z = r[idx]
    is_max = (z == np.inf) | (np.isfinite(z) & (z >= scan.range_max))
    ok = is_max | (np.isfinite(z) & (z >= scan.range_min))
    z = np.where(is_max, scan.range_max, z)
    return UsableBeams(idx[ok], z[ok], is_max[ok])


class GridMarkov:
    """Grid Markov localization; see the module docstring."""

    name = "markov"

    def __init__(self, grid: OccupancyGrid, params: dict):
        self.params = p = params
        self.grid = grid
        for key in ("cell_size", "heading_step_deg", "sigma_hit", "lambda_short", "table_range_resolution",
                    "beam_angle_tolerance_deg", "mode_max_std", "mode_max_heading_std_deg", "mode_bin_size",
                    "mode_bin_angle_deg"):
            if not (math.isfinite(p[key]) and p[key] > 0):
                raise StackConfigError(f"stack.params.{key}: must be a positive number, got {p[key]!r}")
        for key in ("alpha1", "alpha2", "alpha3", "alpha4", "update_min_d", "update_min_a",
                    "z_hit", "z_short", "z_max", "z_rand", "mode_threshold", "mode_min_mass"):
            if not (math.isfinite(p[key]) and p[key] >= 0):
                raise StackConfigError(f"stack.params.{key}: must be a number >= 0, got {p[key]!r}")
        if p["z_hit"] + p["z_short"] + p["z_max"] + p["z_rand"] <= 0:
            raise StackConfigError("stack.params.z_hit: z_hit + z_short + z_max + z_rand must be > 0")
        if p["max_beams"] is not None and p["max_beams"] < 1:
            raise StackConfigError(f"stack.params.max_beams: must be >= 1, got {p['max_beams']!r}")
        if p["estimate_window"] < 0:
            raise StackConfigError(f"stack.params.estimate_window: must be >= 0, got {p['estimate_window']!r}")
        n_headings = 360.0 / p["heading_step_deg"]
        if abs(n_headings - round(n_headings)) > 1e-6:
            raise StackConfigError(f"stack.params.heading_step_deg: must divide 360, got {p['heading_step_deg']!r}")
        try:
            self.lattice = state_lattice(grid, p["cell_size"])
        except ValueError as e:
            raise StackConfigError(f"stack.params.cell_size: {e}") from e
        if self.lattice.n_cells == 0:
            raise StackConfigError("stack.params.cell_size: the map has no free cell at this cell size")
        self.n_headings = int(round(n_headings))
        self.heading_step = 2.0 * math.pi / self.n_headings
        self.headings = np.arange(self.n_headings) * self.heading_step
        self.mount = (p["laser_x"], p["laser_y"], math.radians(p["laser_yaw_deg"]))
        self.mount_from_params = True
        lat = self.lattice
        self._free = lat.free
        self._flat_free = (lat.cells[:, 1] * lat.nx + lat.cells[:, 0]).astype(np.intp)
        self.belief: np.ndarray | None = None  # (n_headings, ny, nx) float32, sums to 1
        self.table: ExpectedRangeTable | None = None
        self._table_k: int | None = None
        self._odom_last: tuple[float, float, float] | None = None
        self._odom_stamp: Time | None = None
        self._odom_ref: tuple[float, float, float] | None = None
        self._updated = False
        self.last_operation_count = 0  # states x beams evaluated by the last update

    # ------------------------------------------------------------------ interface
    def on_static_transform(self, parent: str, child: str, x: float, y: float, yaw: float) -> None:
        """The laser's mount from /tf_static, unless the parameters gave one."""
        if child.startswith("laser") and not self.mount_from_params:
            self.mount = (float(x), float(y), float(yaw))

    def initialize(self, pose: PoseWithCovariance | None) -> None:
        lat = self.lattice
        shape = (self.n_headings, lat.ny, lat.nx)
        if pose is None:
            self.belief = self._uniform()
        else:
            x, y, yaw = pose.pose.xyyaw()
            cov = np.asarray(pose.covariance, dtype=np.float64).reshape(6, 6)[np.ix_([0, 1, 5], [0, 1, 5])]
            cov = cov + np.diag([lat.cell_size ** 2 / 12, lat.cell_size ** 2 / 12, self.heading_step ** 2 / 12])
            info = np.linalg.inv(cov)
            bx, by = self._base_positions()  # (N, ny, nx) each
            dth = _wrap(self.headings - self.mount[2] - yaw)  # base heading = laser heading - mount yaw
            d = np.stack([bx - x, by - y, np.broadcast_to(dth[:, None, None], shape)])
            m = np.einsum("i...,ij,j...->...", d, info, d)
            bel = np.exp(-0.5 * (m - m.min())).astype(np.float32) * self._free[None]
            total = float(bel.sum(dtype=np.float64))
            self.belief = bel / np.float32(total) if total > 0 else self._uniform()
        self._odom_ref = self._odom_last
        self._updated = False

    def on_odometry(self, msg: Odometry) -> None:
        self._odom_last = msg.pose.pose.xyyaw()
        self._odom_stamp = msg.header.stamp
        if self._odom_ref is None:
            self._odom_ref = self._odom_last

    def on_scan(self, msg: LaserScan) -> PoseEstimate | None:
        if self.belief is None:
            self.initialize(None)
        motion = None
        if self._odom_ref is not None and self._odom_last is not None:
            motion = _compose(_inverse(self._odom_ref), self._odom_last)
            moved = math.hypot(motion[0], motion[1]) >= self.params["update_min_d"] or \
                abs(motion[2]) >= self.params["update_min_a"]
            if self._updated and not moved:
                return None
        beams = usable_beams(msg, self.params["max_beams"])
        if beams.index.size == 0:
            return None  # nothing to update with; the odometry keeps accumulating
        if motion is not None:
            self.predict(motion)
            self._odom_ref = self._odom_last
        self.update(msg, beams)
        self._updated = True
        return self.estimate(msg.header.stamp)

    def on_image(self, image, info) -> None:
        pass  # a laser-only method

    # ------------------------------------------------------------------ prediction
    def predict(self, delta: tuple[float, float, float]) -> None:
        """Move the belief by the base's odometry motion ``delta`` = (dx, dy, dyaw) in the
        base frame at the start of the motion, and blur it by the motion noise."""
        p = self.params
        dx, dy, dth = (float(v) for v in delta)
        trans = math.hypot(dx, dy)
        rot1 = math.atan2(dy, dx) if trans >= MIN_TRANS_FOR_ROT1 else 0.0
        rot2 = float(_wrap(dth - rot1))
        # nav2's diff model: rotations near +-pi count as small (driving backwards)
        rot1_n = min(abs(float(_wrap(rot1))), abs(float(_wrap(rot1 - math.pi))))
        rot2_n = min(abs(float(_wrap(rot2))), abs(float(_wrap(rot2 - math.pi))))
        var_rot1 = p["alpha1"] * rot1_n ** 2 + p["alpha2"] * trans ** 2
        var_rot2 = p["alpha1"] * rot2_n ** 2 + p["alpha2"] * trans ** 2
        var_trans = p["alpha3"] * trans ** 2 + p["alpha4"] * (rot1_n ** 2 + rot2_n ** 2)
        sigma_pos = math.sqrt(var_trans + trans ** 2 * var_rot1)  # along- plus cross-track, isotropic
        sigma_th = math.sqrt(var_rot1 + var_rot2)
        # the state is the laser's pose: its motion in its own frame is mount^-1 * delta * mount
        lx, ly, _ = _compose(_compose(_inverse(self.mount), (dx, dy, dth)), self.mount)
        bel = self._shift_layers(self.belief, lx, ly)
        bel = self._rotate_headings(bel, dth / self.heading_step)
        bel = self._blur(bel, sigma_pos / self.lattice.cell_size, sigma_th / self.heading_step)
        bel *= self._free[None]
        total = float(bel.sum(dtype=np.float64))
        self.belief = bel / np.float32(total) if total > 0 else self._uniform()

    def _shift_layers(self, bel: np.ndarray, lx: float, ly: float) -> np.ndarray:
        """Layer h moved by R(theta_h) (lx, ly) / cell_size cells, bilinearly."""
        n, ny, nx = bel.shape
        c, s = np.cos(self.headings), np.sin(self.headings)
        sx = (c * lx - s * ly) / self.lattice.cell_size
        sy = (s * lx + c * ly) / self.lattice.cell_size
        fx, fy = np.floor(sx), np.floor(sy)
        ax, ay = sx - fx, sy - fy
        fx, fy = fx.astype(np.int64), fy.astype(np.int64)
        ox = np.concatenate([fx, fx + 1, fx, fx + 1])
        oy = np.concatenate([fy, fy, fy + 1, fy + 1])
        w = np.concatenate([(1 - ax) * (1 - ay), ax * (1 - ay), (1 - ax) * ay, ax * ay]).astype(np.float32)
        layer = np.tile(np.arange(n), 4)
        keep = w > 0
        ox, oy, w, layer = ox[keep], oy[keep], w[keep], layer[keep]
        out = np.zeros_like(bel)
        pairs, group = np.unique(np.column_stack([ox, oy]), axis=0, return_inverse=True)
        group = group.ravel()
        for g, (gx, gy) in enumerate(pairs):  # one whole-array move per distinct integer shift
            if abs(gx) >= nx or abs(gy) >= ny:
                continue
            sel = np.flatnonzero(group == g)
            hs, ws = layer[sel], w[sel][:, None, None]
            dst_y, src_y = (slice(gy, ny), slice(0, ny - gy)) if gy >= 0 else (slice(0, ny + gy), slice(-gy, ny))
            dst_x, src_x = (slice(gx, nx), slice(0, nx - gx)) if gx >= 0 else (slice(0, nx + gx), slice(-gx, nx))
            if hs.size == n:  # every layer: plain slicing, no fancy-index copy of the target
                out[:, dst_y, dst_x] += ws * bel[:, src_y, src_x]
            else:
                out[hs, dst_y, dst_x] += ws * bel[hs, src_y, src_x]
        return out

    def _rotate_headings(self, bel: np.ndarray, steps: float) -> np.ndarray:
        """Layer h moves to h + steps (fractional: split over the two nearest, wrapping)."""
        n0 = math.floor(steps)
        a = np.float32(steps - n0)
        out = np.roll(bel, n0, axis=0)
        if a > 0:
            out = (1 - a) * out + a * np.roll(bel, n0 + 1, axis=0)
        return out

    def _blur(self, bel: np.ndarray, sigma_cells: float, sigma_steps: float) -> np.ndarray:
        """Separable Gaussian: x and y with zero outside the lattice, theta wrapping."""
        if sigma_cells > SIGMA_NEGLIGIBLE:
            for axis in (2, 1):
                bel = _convolve_axis(bel, _kernel(sigma_cells), axis, wrap=False)
        if sigma_steps > SIGMA_NEGLIGIBLE:
            bel = _convolve_axis(bel, _kernel(sigma_steps), 0, wrap=True)
        return bel

    # ------------------------------------------------------------------ update
    def table_for(self, scan: LaserScan) -> ExpectedRangeTable:
        """The expected-range table for this scan's beam geometry and range_max (cached)."""
        relative = scan.angles()  # beam angles in the laser frame = relative to the state's heading
        k = direction_subdivision(relative, self.heading_step, math.radians(self.params["beam_angle_tolerance_deg"]))
        t = self.table
        if t is None or self._table_k != k or t.range_max != float(scan.range_max):
            self.table = expected_range_table(self.grid, self.lattice.cell_size, self.n_headings * k,
                                              scan.range_max, self.params["table_range_resolution"],
                                              self.params["table_cache_dir"] or None)
            self._table_k = k
        return self.table

    def beam_log_table(self, table: ExpectedRangeTable, beams: UsableBeams, range_max: float) -> np.ndarray:
        """(B, n_codes) float32: log p(z_b | expected range of code q) of the mixture."""
        p = self.params
        r = table.code_ranges()[None, :]  # (1, Q); inf = no hit within range_max
        z = beams.ranges[:, None]
        is_max = beams.is_max[:, None]
        sig = p["sigma_hit"]
        with np.errstate(invalid="ignore", over="ignore", divide="ignore"):
            hit = np.where(np.isfinite(r), np.exp(-0.5 * ((z - r) / sig) ** 2) / (sig * math.sqrt(2 * math.pi)), 0.0)
            erfc = np.vectorize(math.erfc, otypes=[float])
            hit_beyond = np.where(np.isfinite(r), 0.5 * erfc((range_max - np.minimum(r, range_max)) / (sig * math.sqrt(2))),
                                  1.0)
            lam = p["lambda_short"]
            r_short = np.minimum(r, range_max)
            norm = -np.expm1(-lam * r_short)
            short = np.where((z < r_short) & (norm > 0), lam * np.exp(-lam * z) / np.where(norm > 0, norm, 1.0), 0.0)
        pz = np.where(is_max,
                      p["z_hit"] * hit_beyond + p["z_max"],
                      p["z_hit"] * hit + p["z_short"] * short + p["z_rand"] / range_max)
        return np.log(np.maximum(pz, LOG_FLOOR)).astype(np.float32)

    def log_likelihood(self, scan: LaserScan, beams: UsableBeams | None = None) -> np.ndarray:
        """(n_headings, C) float32: sum over the used beams of log p(z_b | state), for every
        heading and state cell (the Nx * Ny * Ntheta * Ndata evaluations)."""
        if beams is None:
            beams = usable_beams(scan, self.params["max_beams"])
        table = self.table_for(scan)
        lut = self.beam_log_table(table, beams, float(scan.range_max))
        k, n = self._table_k, self.n_headings
        offsets = beam_direction_offsets(scan.angles()[beams.index], table.direction_step)
        residue, shift = np.mod(offsets, k), np.mod(np.floor_divide(offsets, k), n)
        n_cells = self.lattice.n_cells
        out = np.empty((n, n_cells), dtype=np.float32)
        per_chunk = max(1, STATES_PER_CHUNK // n)
        codes = table.codes
        for c0 in range(0, n_cells, per_chunk):
            c1 = min(n_cells, c0 + per_chunk)
            acc = np.zeros((n, c1 - c0), dtype=np.float32)
            rows = [codes[r::k, c0:c1] for r in range(k)]  # (n, cells) views: direction h * k + r
            for b in range(lut.shape[0]):
                vals = lut[b].take(rows[residue[b]])  # vals[j] = direction j * k + r
                q = int(shift[b])  # heading h reads direction row (h + q) mod n
                if q == 0:
                    acc += vals
                else:
                    acc[:n - q] += vals[q:]
                    acc[n - q:] += vals[:q]
            out[:, c0:c1] = acc
        self.last_operation_count = n * n_cells * int(lut.shape[0])
        return out

    def update(self, scan: LaserScan, beams: UsableBeams | None = None) -> None:
        """Bayes update of the belief with one scan, in log space, normalised."""
        loglik = self.log_likelihood(scan, beams)
        flat = self.belief.reshape(self.n_headings, -1)
        prior = flat[:, self._flat_free]
        with np.errstate(divide="ignore"):
            logpost = np.log(prior) + loglik
        peak = float(logpost.max())
        if not math.isfinite(peak):  # the prior vanished everywhere: start again from the scan
            logpost, peak = loglik, float(loglik.max())
        post = np.exp(logpost - peak)
        post /= np.float32(post.sum(dtype=np.float64))
        flat[:, self._flat_free] = post

    # ------------------------------------------------------------------ estimate
    def estimate(self, stamp: Time) -> PoseEstimate:
        bel = self.belief
        n, ny, nx = bel.shape
        h, j, i = np.unravel_index(int(np.argmax(bel)), bel.shape)
        best_p = float(bel[h, j, i])
        lat = self.lattice
        w = int(self.params["estimate_window"])
        hs = np.arange(h - w, h + w + 1) % n
        j0, j1, i0, i1 = max(0, j - w), min(ny, j + w + 1), max(0, i - w), min(nx, i + w + 1)
        block = bel[hs][:, j0:j1, i0:i1].astype(np.float64)
        mass = block.sum()
        lx = lat.x_centres()[i0:i1][None, None, :]
        ly = lat.y_centres()[j0:j1][None, :, None]
        dh = (np.arange(-w, w + 1) * self.heading_step)[:, None, None]
        ex = float((block * lx).sum() / mass)
        ey = float((block * ly).sum() / mass)
        eth = float(_wrap(self.headings[h] + (block * dh).sum() / mass))
        base = _compose((ex, ey, eth), _inverse(self.mount))  # laser pose -> base pose
        cov = self._covariance(base)
        pose = PoseWithCovariance(Pose.from_xyyaw(*base), cov.ravel())
        return PoseEstimate(stamp=stamp, pose=pose, hypotheses=self.count_modes(), best_probability=best_p)

    def _covariance(self, base) -> np.ndarray:
        """Second moment of the base pose about ``base`` over the whole belief, from the
        belief's (heading, x) and (heading, y) marginals and one (heading, y) x (x) product,
        with positions taken relative to ``base`` (no cancellation for a sharp belief)."""
        bel = self.belief
        lat = self.lattice
        mx, my, myaw = self.mount
        c, s = np.cos(self.headings - myaw), np.sin(self.headings - myaw)  # base heading per layer
        ox, oy = c * mx - s * my, s * mx + c * my  # base = laser cell centre - (ox, oy)
        xr = lat.x_centres() - base[0]
        yr = lat.y_centres() - base[1]
        p_hx = bel.sum(axis=1, dtype=np.float64)  # (N, nx)
        p_hy = bel.sum(axis=2, dtype=np.float64)  # (N, ny)
        p_h = p_hx.sum(axis=1)
        total = p_h.sum()
        p_hx, p_hy, p_h = p_hx / total, p_hy / total, p_h / total
        dx = xr[None, :] - ox[:, None]  # (N, nx): base x - estimate
        dy = yr[None, :] - oy[:, None]
        dt = _wrap(self.headings - myaw - base[2])
        sxx, syy, stt = (p_hx * dx ** 2).sum(), (p_hy * dy ** 2).sum(), (p_h * dt ** 2).sum()
        sxt, syt = (p_hx * dx * dt[:, None]).sum(), (p_hy * dy * dt[:, None]).sum()
        a_h = (bel @ xr.astype(np.float32)).astype(np.float64) @ yr / total  # (N,): sum of p x' y' per layer
        sxy = (a_h - oy * (p_hx @ xr) - ox * (p_hy @ yr) + ox * oy * p_h).sum()
        m = np.array([[sxx, sxy, sxt], [sxy, syy, syt], [sxt, syt, stt]])
        m += np.diag([lat.cell_size ** 2 / 12, lat.cell_size ** 2 / 12, self.heading_step ** 2 / 12])
        cov = np.zeros((6, 6))
        idx = [0, 1, 5]
        cov[np.ix_(idx, idx)] = m
        cov[2, 2] = cov[3, 3] = cov[4, 4] = COV_UNUSED
        return cov

    def count_modes(self) -> int:
        """Number of pose hypotheses; see the module docstring."""
        p = self.params
        bel = self.belief
        n, ny, nx = bel.shape
        flat = np.flatnonzero(bel >= np.float32(p["mode_threshold"]) * bel.max())
        wgt = bel.ravel()[flat].astype(np.float64)
        hh, rem = np.divmod(flat, ny * nx)
        jj, ii = np.divmod(rem, nx)
        # AMCL-style clusters: the states' bins of mode_bin_size x mode_bin_size x
        # mode_bin_angle_deg (rounded to whole heading steps), joined when neighbours
        cells_per_bin = p["mode_bin_size"] / self.lattice.cell_size
        steps_per_bin = max(1, int(round(p["mode_bin_angle_deg"] / p["heading_step_deg"])))
        bi = (ii / cells_per_bin).astype(np.int64)
        bj = (jj / cells_per_bin).astype(np.int64)
        bh = hh // steps_per_bin
        shape = (-(-n // steps_per_bin), int(bj.max()) + 1, int(bi.max()) + 1)
        occupied = np.zeros(shape, dtype=bool)
        occupied[bh, bj, bi] = True
        labels, count = label_wrapped(occupied)
        comp = labels[bh, bj, bi] - 1
        m = np.bincount(comp, wgt, count)
        modes = np.flatnonzero(m >= p["mode_min_mass"] * float(bel.sum(dtype=np.float64)))
        if modes.size == 0:
            return 0

        def mean(v):
            return np.bincount(comp, wgt * v, count)[modes] / m[modes]

        x, y = self.lattice.x_centres()[ii], self.lattice.y_centres()[jj]
        var = mean(x * x) - mean(x) ** 2 + mean(y * y) - mean(y) ** 2
        resultant = np.hypot(mean(np.cos(self.headings)[hh]), mean(np.sin(self.headings)[hh]))
        heading_std = np.sqrt(-2.0 * np.log(np.clip(resultant, 1e-12, 1.0)))
        spread = (np.sqrt(np.maximum(var, 0.0)) > p["mode_max_std"]) | \
            (heading_std > math.radians(p["mode_max_heading_std_deg"]))
        return 0 if spread.any() else int(modes.size)

    # ------------------------------------------------------------------ helpers
    def _uniform(self) -> np.ndarray:
        lat = self.lattice
        bel = np.zeros((self.n_headings, lat.ny, lat.nx), dtype=np.float32)
        bel[:, lat.free] = np.float32(1.0 / (self.n_headings * lat.n_cells))
        return bel

    def _base_positions(self) -> tuple[np.ndarray, np.ndarray]:
        """(N, ny, nx) world x and y of the base for every state (laser at the cell centre)."""
        lat = self.lattice
        mx, my, myaw = self.mount
        c, s = np.cos(self.headings - myaw), np.sin(self.headings - myaw)
        bx = lat.x_centres()[None, None, :] - (c * mx - s * my)[:, None, None]
        by = lat.y_centres()[None, :, None] - (s * mx + c * my)[:, None, None]
        shape = (self.n_headings, lat.ny, lat.nx)
        return np.broadcast_to(bx, shape), np.broadcast_to(by, shape)

    def operation_count(self, n_beams: int) -> int:
        """Paper 000's count for one update: Nx * Ny * Ntheta * Ndata (state cells x headings x beams)."""
        return self.lattice.n_cells * self.n_headings * int(n_beams)

    def memory_bytes(self) -> dict[str, int]:
        """Bytes held: the expected-range table (once built) and the belief."""
        return {"table": self.table.memory_bytes() if self.table is not None else 0,
                "belief": int(self.belief.nbytes) if self.belief is not None else 0}


def _kernel(sigma: float) -> np.ndarray:
    radius = max(1, int(math.ceil(3.0 * sigma)))
    k = np.arange(-radius, radius + 1, dtype=np.float64)
    w = np.exp(-0.5 * (k / sigma) ** 2)
    return (w / w.sum()).astype(np.float32)


def _convolve_axis(a: np.ndarray, kernel: np.ndarray, axis: int, wrap: bool) -> np.ndarray:
    """Correlate ``a`` with a symmetric ``kernel`` along ``axis``: zero padding, or wrapping."""
    radius = kernel.size // 2
    out = a * kernel[radius]
    n = a.shape[axis]
    for k in range(1, radius + 1):
        wk = kernel[radius + k]
        if wrap:
            out += wk * (np.roll(a, k, axis=axis) + np.roll(a, -k, axis=axis))
        elif k < n:
            lo = [slice(None)] * a.ndim
            hi = [slice(None)] * a.ndim
            lo[axis], hi[axis] = slice(k, None), slice(None, n - k)
            out[tuple(lo)] += wk * a[tuple(hi)]
            out[tuple(hi)] += wk * a[tuple(lo)]
    return out


def label_wrapped(mask: np.ndarray) -> tuple[np.ndarray, int]:
    """Connected components of a 3-D bool ``mask`` (axis 0 wraps around, as headings do),
    26-connected: neighbouring cells in the same or the adjacent layer. Returns labels
    (int64, 0 = not in the mask, else 1..count) and count. Each layer is labelled by
    OpenCV (8-connected); labels of adjacent layers are then joined where a cell of one
    touches a cell of the next (union-find over the layers' labels)."""
    n, ny, nx = mask.shape
    padded = np.zeros((n, ny + 2, nx + 2), dtype=np.int32)  # a zero ring: neighbours without bounds checks
    counts = np.zeros(n, dtype=np.int64)
    pixels = {}
    for h in np.flatnonzero(mask.reshape(n, -1).any(axis=1)):
        c, lab = cv2.connectedComponents(np.ascontiguousarray(mask[h]).view(np.uint8), connectivity=8,
                                         ltype=cv2.CV_32S)
        counts[h] = c - 1
        padded[h, 1:-1, 1:-1] = lab
        jj, ii = np.nonzero(lab)
        pixels[h] = (jj, ii, lab[jj, ii])
    first = np.concatenate([[1], 1 + np.cumsum(counts)])  # global id of layer h's label 1
    parent = np.arange(int(first[-1]))  # 0 = background

    def root(a: int) -> int:
        while parent[a] != a:
            parent[a] = parent[parent[a]]
            a = parent[a]
        return a

    for h, (jj, ii, la) in pixels.items():
        h2 = (h + 1) % n
        if h2 == h or h2 not in pixels:
            continue
        width = int(counts[h2]) + 1
        seen = np.zeros((int(counts[h]) + 1) * width, dtype=bool)
        same = padded[h2, jj + 1, ii + 1]
        seen[la * width + same] = True
        # where the next layer is set at the same cell, its set neighbours carry that same
        # label (they are 8-connected to it): only the other cells need their 8 neighbours
        edge = same == 0
        je, ie, le = jj[edge], ii[edge], la[edge]
        for dj, di in ((0, 0), (0, 1), (0, 2), (1, 0), (1, 2), (2, 0), (2, 1), (2, 2)):
            seen[le * width + padded[h2, je + dj, ie + di]] = True
        pairs = np.flatnonzero(seen)
        for la_, lb_ in zip(pairs // width, pairs % width):
            if lb_:
                ra, rb = root(int(first[h] + la_ - 1)), root(int(first[h2] + lb_ - 1))
                if ra != rb:
                    parent[max(ra, rb)] = min(ra, rb)
    roots = np.array([root(k) for k in range(parent.size)], dtype=np.int64)
    _, dense = np.unique(roots, return_inverse=True)  # 0 stays 0 (background is its own root)
    local = padded[:, 1:-1, 1:-1].astype(np.int64)
    ids = np.where(local > 0, first[:-1, None, None] + local - 1, 0)
    labels = dense.ravel()[ids]
    return labels, int(dense.max())
