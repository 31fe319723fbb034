"""Full grid Markov localization (Fox, Burgard, Thrun): paper 000's accuracy and cost baseline.

The belief is a probability per state (x, y, theta) on a regular grid: lattice cells of
``cell_size`` over the map (only cells whose centre is on a FREE map cell are states, see
``stack.maps.expected_ranges.StateLattice``) times ``360 / heading_step_deg`` headings.
Each filter update is Fox's three parts:

* **prediction**: the odometry accumulated since the last update (the latest odometry
  message; the update happens once the robot has travelled ``min_travel_distance`` or
  turned ``min_travel_angle``: `stack.core.update_policy.TravelGate`) moves the belief
  as a convolution on the grid. Each heading layer is shifted by the motion rotated into
  that heading (a bilinear split of the fractional shift over the four neighbouring
  integer shifts; layers with the same integer shift are moved by one array operation),
  the layers are rotated by the heading change (split between the two nearest whole
  heading steps, wrapping), and the result is blurred by a separable Gaussian whose
  sigmas grow with the motion through nav2's alpha1..alpha4 (odometry model
  rot1 / trans / rot2; theta blur wraps around). Mass moved onto non-free cells or off
  the map is dropped (a robot cannot be there);
* **update**: the full per-beam beam model, the mixture of hit (Gaussian around the
  expected range, ``beam_sigma_hit``), short (exponential, ``beam_lambda_short``,
  truncated at the expected range), max (point mass at range_max) and random (uniform)
  with weights ``beam_z_hit``, ``beam_z_short``, ``beam_z_max``, ``beam_z_rand`` (nav2's
  mixture, normalised and with max readings explained as below, hence not nav2's keys),
  multiplied over EVERY used beam for EVERY state, in log space: the
  Nx * Ny * Ntheta * Ndata evaluations paper 000 charges it;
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
  the hit component's mass beyond range_max (1 - Phi((range_max - r) / beam_sigma_hit)), so a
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

On large maps (docs/grid_methods.md): ``map_resolution`` coarsens the map on load
(`stack.grid.map_resolution`; equal to ``cell_size`` the table builds by stencil), a
lattice whose estimated memory is above ``max_memory_mb`` is refused before anything is
allocated (`stack.grid.memory`), and the table is cached on disk (``table_cache_dir``,
`stack.maps.disk_cache`); the estimate and the table's source are the method's notes.
"""

from __future__ import annotations

import math
import time

import numpy as np

from stack.core.modes import BinnedModeRule, count_binned_modes
from stack.core.mount import SensorMount
from stack.core.odometry_buffer import OdometryBuffer, Rule
from stack.core.params import NON_NEGATIVE, POSITIVE, Check, Param, at_least, param_error, resolve
from stack.core.se2 import compose, inverse, rotate, wrap_angle_mod
from stack.core.update_policy import TravelGate
from stack.grid.beam_model import UsableBeams, beam_log_table, usable_beams
from stack.grid.lattice_fans import check_state_count
from stack.grid.map_resolution import coarsen
from stack.grid.memory import DEFAULT_MAX_MEMORY_MB, MemoryEstimate, exceeds, markov_estimate, refusal
from stack.localizer import LocalizerBase, PoseEstimate
from stack.maps import OccupancyGrid
from stack.maps.disk_cache import cache_dir
from stack.maps.expected_ranges import (ExpectedRangeTable, beam_direction_offsets, direction_subdivision,
                                        expected_range_table, state_lattice)
from stack.msgs import LaserScan, Odometry, Pose, PoseWithCovariance, Time

DIVIDES_360 = Check(lambda v: v > 0 and abs(360.0 / v - round(360.0 / v)) <= 1e-6, "a positive divisor of 360")
MOTION_NOISE = "variance per squared motion, nav2's differential model (default nav2's)"
# Defaults: paper 000's corridor grid (10 cm, 4 degrees); nav2 AMCL's values for the motion
# noise and the travel gate; all beams (paper 000's full ML count Nx * Ny * Ntheta * Ndata).
# The beam model is nav2's mixture, normalised and with max readings explained (module
# docstring), so its keys are its own (beam_*), not nav2's z_hit, sigma_hit, ...
PARAMS: dict[str, Param] = {
    "cell_size": Param(0.10, unit="m", doc="lattice cell (paper 000 corridor: 250 x 70 cells of 10 cm)",
                       check=POSITIVE),
    "heading_step_deg": Param(4.0, unit="deg", doc="heading grid step (paper 000 corridor: 4 degrees)",
                              check=DIVIDES_360),
    "alpha1": Param(0.2, doc=f"rotation noise from rotation: {MOTION_NOISE}", check=NON_NEGATIVE),
    "alpha2": Param(0.2, doc=f"rotation noise from translation: {MOTION_NOISE}", check=NON_NEGATIVE),
    "alpha3": Param(0.2, doc=f"translation noise from translation: {MOTION_NOISE}", check=NON_NEGATIVE),
    "alpha4": Param(0.2, doc=f"translation noise from rotation: {MOTION_NOISE}", check=NON_NEGATIVE),
    "min_travel_distance": Param(0.25, unit="m", doc="update once the robot has travelled this far "
                                 "(stack.core.update_policy.TravelGate)", check=NON_NEGATIVE),
    "min_travel_angle": Param(0.2, unit="rad", doc="update once the robot has turned this far", check=NON_NEGATIVE),
    "beam_sigma_hit": Param(0.2, unit="m", doc="std of the hit component", check=POSITIVE),
    "beam_lambda_short": Param(0.1, unit="1/m", doc="decay of the short component", check=POSITIVE),
    "beam_z_hit": Param(0.5, doc="weight of the hit component", check=NON_NEGATIVE),
    "beam_z_short": Param(0.05, doc="weight of the short component", check=NON_NEGATIVE),
    "beam_z_max": Param(0.05, doc="weight of the max-range component", check=NON_NEGATIVE),
    "beam_z_rand": Param(0.5, doc="weight of the random component", check=NON_NEGATIVE),
    "max_beams": Param(None, int, doc="beams used per scan, picked evenly (default: every beam; nav2's is 60)",
                       check=at_least(1, "an integer >= 1")),
    "laser_x": Param(0.0, unit="m", doc="laser position in the base frame, x (default: from /tf_static)"),
    "laser_y": Param(0.0, unit="m", doc="laser position in the base frame, y (default: from /tf_static)"),
    "laser_yaw_deg": Param(0.0, unit="deg", doc="laser yaw in the base frame (default: from /tf_static)"),
    "table_range_resolution": Param(0.01, unit="m", doc="per code of the expected-range table", check=POSITIVE),
    "beam_angle_tolerance_deg": Param(0.25, unit="deg", doc="largest rounding of a beam direction onto the table",
                                      check=POSITIVE),
    "table_cache_dir": Param("", doc="folder caching the expected-range tables on disk ('': $LOC_TWIN_CACHE_DIR, "
                             "else $XDG_CACHE_HOME/loc_twin or ~/.cache/loc_twin; 'off': memory only)"),
    "map_resolution": Param(None, float, unit="m", doc="coarsen the map to this resolution on load, a cell occupied "
                            "if any map cell in it is (stack.grid.map_resolution; default: the map as it is; the "
                            "cell size then gives the fast stencil build)", check=POSITIVE),
    "max_memory_mb": Param(DEFAULT_MAX_MEMORY_MB, unit="MiB", doc="refuse a lattice whose belief + expected-range "
                           "table would need more, estimated before anything is allocated (stack.grid.memory)",
                           check=POSITIVE),
    "estimate_window": Param(1, doc="cells / heading steps around the argmax averaged into the estimate",
                             check=at_least(0, "an integer >= 0")),
    "mode_threshold": Param(0.01, doc="states >= this x the best state's probability form modes",
                            check=NON_NEGATIVE),
    "mode_bin_size": Param(0.5, unit="m", doc="modes are joined in bins of this size (nav2's pf kd-tree)",
                           check=POSITIVE),
    "mode_bin_angle_deg": Param(10.0, unit="deg", doc="likewise in heading (rounded to whole heading steps)",
                                check=POSITIVE),
    "mode_min_mass": Param(0.05, doc="a component with at least this mass is a mode", check=NON_NEGATIVE),
    "mode_max_std": Param(0.5, unit="m", doc="a wider mode is an unresolved region", check=POSITIVE),
    "mode_max_heading_std_deg": Param(30.0, unit="deg", doc="likewise in heading", check=POSITIVE),
}

MAX_TABLE_ENTRIES = 200_000_000  # uint16 codes of the expected-range table (400 MB; paper 000's corridor: 12.6 M)
MAX_LOOKUP_ENTRIES = 50_000_000  # beams x range codes of the per-update log-likelihood table (200 MB float32)
STATES_PER_CHUNK = 1_500_000  # states (headings x cells) whose log-likelihoods are summed at once
COV_UNUSED = 1e6  # variance reported for z, roll and pitch (a planar estimate)
SIGMA_NEGLIGIBLE = 1e-3  # a blur below this many cells / heading steps is skipped
MIN_TRANS_FOR_ROT1 = 0.01  # m; nav2: below this the motion is a pure rotation (rot1 = 0)
ODOMETRY_RULE = Rule.LATEST  # the motion step is all the odometry received since the last update
MOUNT_KEYS = ("laser_x", "laser_y", "laser_yaw_deg")


def create(grid: OccupancyGrid, params: dict, rng: np.random.Generator) -> GridMarkov:
    p = resolve("markov", PARAMS, params)
    return GridMarkov(grid, p, mount_given=any(k in p.given for k in MOUNT_KEYS))


class GridMarkov(LocalizerBase):
    """Grid Markov localization; see the module docstring."""

    name = "markov"

    def __init__(self, grid: OccupancyGrid, params: dict, mount_given: bool = True):
        """`params`: every entry of PARAMS, resolved and checked (the factory does it)."""
        self.params = p = params
        if p["map_resolution"] is not None:
            try:
                grid = coarsen(grid, p["map_resolution"])
            except ValueError as e:
                raise param_error("map_resolution", str(e)) from None
        self.grid = grid
        z = ("beam_z_hit", "beam_z_short", "beam_z_max", "beam_z_rand")
        if sum(p[k] for k in z) <= 0:
            raise param_error("beam_z_hit", f"{' + '.join(z)} must be > 0")
        n_headings = 360.0 / p["heading_step_deg"]
        self.n_headings = int(round(n_headings))
        self._notes: list[tuple[float, str]] = []
        # the memory bound first, on every cell of the map's extent (at least the free ones)
        extent = (math.floor(grid.width * grid.resolution / p["cell_size"] + 1e-9),
                  math.floor(grid.height * grid.resolution / p["cell_size"] + 1e-9))
        self._check_memory(None, extent)
        try:
            check_state_count(grid, p["cell_size"], int(round(n_headings)))
            self.lattice = state_lattice(grid, p["cell_size"])
        except ValueError as e:
            raise param_error("cell_size", str(e)) from e
        if self.lattice.n_cells == 0:
            raise param_error("cell_size", "the map has no free cell at this cell size")
        self.memory = self._check_memory(None)
        self.heading_step = 2.0 * math.pi / self.n_headings
        self.headings = np.arange(self.n_headings) * self.heading_step
        self.laser = SensorMount((p["laser_x"], p["laser_y"], math.radians(p["laser_yaw_deg"])), given=mount_given)
        self.gate = TravelGate(p["min_travel_distance"], p["min_travel_angle"])
        self.odometry = OdometryBuffer()
        lat = self.lattice
        self._free = lat.free
        self._flat_free = (lat.cells[:, 1] * lat.nx + lat.cells[:, 0]).astype(np.intp)
        self.belief: np.ndarray | None = None  # (n_headings, ny, nx) float32, sums to 1
        self.table: ExpectedRangeTable | None = None
        self._table_k: int | None = None
        self._odom_ref: tuple[float, float, float] | None = None  # odometry pose the belief is at
        self._updated = False
        self.last_operation_count = 0  # states x beams evaluated by the last update

    # ------------------------------------------------------------------ interface
    def on_static_transform(self, parent: str, child: str, x: float, y: float, yaw: float) -> None:
        """The laser's mount from /tf_static, unless the parameters gave one."""
        self.laser.on_static_transform(parent, child, x, y, yaw)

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
            dth = wrap_angle_mod(self.headings - self.laser.pose[2] - yaw)  # base heading = laser heading - mount yaw
            d = np.stack([bx - x, by - y, np.broadcast_to(dth[:, None, None], shape)])
            m = np.einsum("i...,ij,j...->...", d, info, d)
            bel = np.exp(-0.5 * (m - m.min())).astype(np.float32) * self._free[None]
            total = float(bel.sum(dtype=np.float64))
            self.belief = bel / np.float32(total) if total > 0 else self._uniform()
        latest = self.odometry.latest()
        self._odom_ref = None if latest is None else latest.pose
        self._updated = False

    def on_odometry(self, msg: Odometry) -> None:
        self.odometry.add(msg)
        if self._odom_ref is None:
            self._odom_ref = self.odometry.latest().pose

    def on_scan(self, msg: LaserScan) -> PoseEstimate | None:
        msg = msg.counter_clockwise()  # the fan tables index beams counter-clockwise
        self.laser.for_frame(msg.header.frame_id)  # the mount of the frame the scan names
        if self.belief is None:
            self.initialize(None)
        motion = None
        now = self.odometry.at(msg.header.stamp.to_seconds(), ODOMETRY_RULE)
        if self._odom_ref is not None and now is not None:
            motion = compose(inverse(self._odom_ref), now.pose, wrap=wrap_angle_mod)
            if self._updated and not self.gate.moved(motion):
                return None
        beams = usable_beams(msg, self.params["max_beams"])
        if beams.index.size == 0:
            return None  # nothing to update with; the odometry keeps accumulating
        if motion is not None:
            self.predict(motion)
            self._odom_ref = now.pose
        self.update(msg, beams)
        self._updated = True
        return self.estimate(msg.header.stamp)

    def on_image(self, image, info) -> None:
        pass  # a laser-only method

    def take_notes(self) -> list[tuple[float, str]]:
        notes, self._notes = self._notes, []
        return notes

    def _check_memory(self, n_directions: int | None, extent: tuple[int, int] | None = None) -> MemoryEstimate:
        """The estimate for this lattice (or, before it exists, for every cell of
        `extent` = (nx, ny)) and table; a StackConfigError naming max_memory_mb when it is
        above the bound."""
        if extent is None:
            lat = self.lattice
            nx, ny, cells = lat.nx, lat.ny, lat.n_cells
        else:
            nx, ny = extent
            cells = nx * ny
        est = markov_estimate(self.n_headings, cells, nx * ny, n_directions)
        if exceeds(est, self.params["max_memory_mb"]):
            shape = f"{nx} x {ny} cells of {self.params['cell_size']:g} m x {self.n_headings} headings"
            raise param_error("max_memory_mb", refusal("markov", est, self.params["max_memory_mb"], shape))
        return est

    # ------------------------------------------------------------------ prediction
    def predict(self, delta: tuple[float, float, float]) -> None:
        """Move the belief by the base's odometry motion ``delta`` = (dx, dy, dyaw) in the
        base frame at the start of the motion, and blur it by the motion noise."""
        p = self.params
        dx, dy, dth = (float(v) for v in delta)
        trans = math.hypot(dx, dy)
        rot1 = math.atan2(dy, dx) if trans >= MIN_TRANS_FOR_ROT1 else 0.0
        rot2 = wrap_angle_mod(dth - rot1)
        # nav2's diff model: rotations near +-pi count as small (driving backwards)
        rot1_n = min(abs(wrap_angle_mod(rot1)), abs(wrap_angle_mod(rot1 - math.pi)))
        rot2_n = min(abs(wrap_angle_mod(rot2)), abs(wrap_angle_mod(rot2 - math.pi)))
        var_rot1 = p["alpha1"] * rot1_n ** 2 + p["alpha2"] * trans ** 2
        var_rot2 = p["alpha1"] * rot2_n ** 2 + p["alpha2"] * trans ** 2
        var_trans = p["alpha3"] * trans ** 2 + p["alpha4"] * (rot1_n ** 2 + rot2_n ** 2)
        sigma_pos = math.sqrt(var_trans + trans ** 2 * var_rot1)  # along- plus cross-track, isotropic
        sigma_th = math.sqrt(var_rot1 + var_rot2)
        # the state is the laser's pose: its motion in its own frame is mount^-1 * delta * mount
        mount = self.laser.pose
        in_laser = compose(inverse(mount), (dx, dy, dth), wrap=wrap_angle_mod)
        lx, ly, _ = compose(in_laser, mount)
        bel = self._shift_layers(self.belief, lx, ly)
        bel = self._rotate_headings(bel, dth / self.heading_step)
        bel = self._blur(bel, sigma_pos / self.lattice.cell_size, sigma_th / self.heading_step)
        bel *= self._free[None]
        total = float(bel.sum(dtype=np.float64))
        self.belief = bel / np.float32(total) if total > 0 else self._uniform()

    def _shift_layers(self, bel: np.ndarray, lx: float, ly: float) -> np.ndarray:
        """Layer h moved by R(theta_h) (lx, ly) / cell_size cells, bilinearly."""
        n, ny, nx = bel.shape
        rx, ry = rotate(self.headings, lx, ly)
        sx = rx / self.lattice.cell_size
        sy = ry / self.lattice.cell_size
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
            entries = self.n_headings * k * self.lattice.n_cells
            if entries > MAX_TABLE_ENTRIES:
                raise param_error("beam_angle_tolerance_deg", f"the expected-range table would hold {self.n_headings} "
                                  f"headings x {k} directions each x {self.lattice.n_cells} cells = {entries / 1e6:.0f} M "
                                  f"entries; at most {MAX_TABLE_ENTRIES / 1e6:g} M (MAX_TABLE_ENTRIES): use a larger "
                                  "tolerance, heading step or cell size")
            self.memory = self._check_memory(self.n_headings * k)
            folder = cache_dir(self.params["table_cache_dir"])
            t0 = time.perf_counter()
            self.table = expected_range_table(self.grid, self.lattice.cell_size, self.n_headings * k,
                                              scan.range_max, self.params["table_range_resolution"], folder)
            lat = self.lattice
            self._notes.append((scan.header.stamp.to_seconds(),
                                f"markov expected-range table for {lat.n_cells} cells of {lat.cell_size:g} m x "
                                f"{self.n_headings * k} directions (map at {self.grid.resolution:g} m): ready in "
                                f"{time.perf_counter() - t0:.1f} s ({'memory only' if folder is None else folder}); "
                                f"memory estimate {self.memory.describe()}"))
            self._table_k = k
        return self.table

    def log_likelihood(self, scan: LaserScan, beams: UsableBeams | None = None) -> np.ndarray:
        """(n_headings, C) float32: sum over the used beams of log p(z_b | state), for every
        heading and state cell (the Nx * Ny * Ntheta * Ndata evaluations)."""
        if beams is None:
            beams = usable_beams(scan, self.params["max_beams"])
        table = self.table_for(scan)
        if len(beams.index) * table.n_codes > MAX_LOOKUP_ENTRIES:
            raise param_error("table_range_resolution", f"{len(beams.index)} beams x {table.n_codes} range codes = "
                              f"{len(beams.index) * table.n_codes / 1e6:.0f} M lookup entries; at most "
                              f"{MAX_LOOKUP_ENTRIES / 1e6:g} M (MAX_LOOKUP_ENTRIES): use a coarser "
                              "table_range_resolution or fewer max_beams")
        lut = beam_log_table(table.code_ranges(), beams, float(scan.range_max), self.params)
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
        eth = wrap_angle_mod(self.headings[h] + (block * dh).sum() / mass)
        base = compose((ex, ey, eth), inverse(self.laser.pose), wrap=wrap_angle_mod)  # laser pose -> base pose
        cov = self._covariance(base)
        pose = PoseWithCovariance(Pose.from_xyyaw(*base), cov.ravel())
        return PoseEstimate(stamp=stamp, pose=pose, hypotheses=self.count_modes(), best_probability=best_p)

    def _covariance(self, base) -> np.ndarray:
        """Second moment of the base pose about ``base`` over the whole belief, from the
        belief's (heading, x) and (heading, y) marginals and one (heading, y) x (x) product,
        with positions taken relative to ``base`` (no cancellation for a sharp belief)."""
        bel = self.belief
        lat = self.lattice
        mx, my, myaw = self.laser.pose
        ox, oy = rotate(self.headings - myaw, mx, my)  # base = laser cell centre - (ox, oy), per layer
        xr = lat.x_centres() - base[0]
        yr = lat.y_centres() - base[1]
        p_hx = bel.sum(axis=1, dtype=np.float64)  # (N, nx)
        p_hy = bel.sum(axis=2, dtype=np.float64)  # (N, ny)
        p_h = p_hx.sum(axis=1)
        total = p_h.sum()
        p_hx, p_hy, p_h = p_hx / total, p_hy / total, p_h / total
        dx = xr[None, :] - ox[:, None]  # (N, nx): base x - estimate
        dy = yr[None, :] - oy[:, None]
        dt = wrap_angle_mod(self.headings - myaw - base[2])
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
        """Number of pose hypotheses; see the module docstring (`stack.core.modes.count_binned_modes`)."""
        p = self.params
        # AMCL-style clusters: the states' bins of mode_bin_size x mode_bin_size x
        # mode_bin_angle_deg (rounded to whole heading steps), joined when neighbours
        rule = BinnedModeRule(p["mode_threshold"], p["mode_bin_size"] / self.lattice.cell_size,
                              max(1, int(round(p["mode_bin_angle_deg"] / p["heading_step_deg"]))),
                              p["mode_min_mass"], p["mode_max_std"], math.radians(p["mode_max_heading_std_deg"]))
        return count_binned_modes(self.belief, rule, self.lattice.x_centres(), self.lattice.y_centres(),
                                  self.headings)

    # ------------------------------------------------------------------ helpers
    def _uniform(self) -> np.ndarray:
        lat = self.lattice
        bel = np.zeros((self.n_headings, lat.ny, lat.nx), dtype=np.float32)
        bel[:, lat.free] = np.float32(1.0 / (self.n_headings * lat.n_cells))
        return bel

    def _base_positions(self) -> tuple[np.ndarray, np.ndarray]:
        """(N, ny, nx) world x and y of the base for every state (laser at the cell centre)."""
        lat = self.lattice
        mx, my, myaw = self.laser.pose
        ox, oy = rotate(self.headings - myaw, mx, my)  # base heading = laser heading - mount yaw
        bx = lat.x_centres()[None, None, :] - ox[:, None, None]
        by = lat.y_centres()[None, :, None] - oy[:, None, None]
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
