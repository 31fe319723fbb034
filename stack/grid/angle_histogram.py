"""Markov localization with the angle histogram of paper 000: basic (sec. 4.1) and SFML
(sec. 4.2), registered as ``angle_histogram`` and ``sfml``.

Both keep a belief over a grid of states (x, y, heading; ``cell_size`` m,
``heading_step_deg``), predicted from odometry and normalised after every update
(`stack.grid.belief`). They differ in the measurement update:

* ``angle_histogram`` (basic): the observed scan becomes its angle histogram
  (`stack.grid.histogram`: max-range beams dropped, low-pass filtered points, vector
  differences, length-weighted, bins of one heading step). Each state's reference is the
  histogram of the scan the map predicts there, reduced to its 4 largest peaks (bins and
  lengths, `stack.grid.histogram_tables`). The likelihood of a state compares the lengths of
  its reference peaks with the observed histogram's lengths at the same angles
  (Gaussian in the difference, ``sigma_length``), all states: Nx * Ny * Ntheta * 4
  evaluations.
* ``sfml``: the histogram is folded modulo 90 degrees to find the heading (the direction
  a of the fitted wall line); only the heading states within +-``heading_window_deg``
  of the four headings that fit (a + i * 90 deg) are compared; each compares the four
  exact part lengths (pieces projected onto the fitted line) and the minimum range with
  its reference: Nx * Ny * (reduced Ntheta) * 5 evaluations (paper: 12,000,000 instead
  of 3,909,600,000 on a 300 x 400 grid). The other states are not compared: they get the
  likelihood floor.

Both add to each heading slice a Gaussian term in the distance between its heading and
the folded histogram's heading (``sigma_heading_deg``; an addition to the paper: without
it the belief drifts a step or two in heading while the robot turns, since part lengths
hardly depend on small heading changes). Every likelihood is floored at
``likelihood_floor`` times the best state's, so one bad scan cannot erase the true state.
SFML applies that floored likelihood relative to the floor: the states at the floor
(nearly all: a scan fits few poses) keep their values and only those above it are raised
(`_Candidates`, `GridBelief.multiply_states`; docs/timing.md "SFML's cheaper update"),
unless many beat it (then every compared state is multiplied, as the basic method does).
Updates happen when the odometry (extrapolated to the scan's stamp with its twist:
`stack.core.odometry_buffer.Rule.EXTRAPOLATE`) has travelled ``min_travel_distance`` or
turned ``min_travel_angle`` (`stack.core.update_policy.TravelGate`; defaults one cell and
one heading step), and always on the first scan. Heading: the estimate's yaw is the histogram's heading
(the fitted direction, finer than the heading grid) resolved to the copy nearest the best
state's heading; when the scan shows no walls, the best state's heading.

The laser's mounting in the base frame comes from the robot's static transforms
(`on_static_transform`, base_footprint -> laser_link, as the harness and `twin replay`
deliver /tf_static), or from ``laser_x``, ``laser_y``, ``laser_yaw_deg`` when given (they
win). Parameters are checked when the method is created; see COMMON, BASIC and SFML below
for names, units, meanings, defaults and checks (`stack.core.params`).

On large maps (docs/grid_methods.md): the tables are built on the map at the method's own
resolution (``map_resolution``, `stack.grid.map_resolution`: coarsened on load), a lattice
whose estimated memory is above ``max_memory_mb`` is refused before anything is allocated
(`stack.grid.memory`), and the tables are cached on disk (``table_cache_dir``,
`stack.grid.table_cache`); the estimate and the table's source are the method's notes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from stack.core.modes import ModeRule
from stack.core.mount import SensorMount
from stack.core.odometry_buffer import OdometryBuffer, Rule
from stack.core.params import NON_NEGATIVE, POSITIVE, Check, Param, between, param_error, resolve
from stack.core.se2 import relative, wrap_angle
from stack.core.update_policy import TravelGate
from stack.grid.belief import MAX_GAIN, BeliefSummary, GridBelief
from stack.grid.histogram import (N_PARTS, Pieces, angle_histogram, box_sum, fold_heading, part_lengths,
                                  scan_pieces)
from stack.grid.histogram_tables import BasicTable, SfmlTable, build_basic_table, build_sfml_table
from stack.grid.lattice_fans import (ScanGeometry, StateGrid, TableConfigError, build_state_grid, check_state_count,
                                     fan_layout, state_validity)
from stack.grid.map_resolution import coarsen, method_resolution
from stack.grid.memory import (DEFAULT_MAX_MEMORY_MB, MIB, MemoryEstimate, basic_estimate, exceeds, refusal,
                               sfml_estimate)
from stack.grid.table_cache import cached_table
from stack.localizer import LocalizerBase, PoseEstimate
from stack.maps import OccupancyGrid
from stack.msgs import LaserScan, Odometry, Pose, PoseWithCovariance

UNUSED_AXIS_VARIANCE = 1e6  # z, roll, pitch: not estimated (as stack.dead_reckoning)
ODOMETRY_RULE = Rule.EXTRAPOLATE  # the latest odometry moved by its twist to the scan's stamp
MAX_EXTRAPOLATION = 0.2  # s: odometry is extrapolated to the scan's stamp at most this far

MOUNT_KEYS = ("laser_x", "laser_y", "laser_yaw_deg")
MAX_LOWPASS_HALF_WINDOW = 100  # scan points either side (the papers' 2 and 3)
# SFML's update works through the compared slices in runs of this many bytes of float32
# likelihoods: with the belief's float64 rows, 3 x this stays in a core's L2 cache
CHUNK_BYTES = 1 << 19
# SFML raises only the states whose likelihood beats the floor (`_Candidates`), unless more
# than this share of the compared states do: then every compared state is multiplied
SPARSE_MAX_FRACTION = 0.1
_ROLLED = (np.arange(N_PARTS)[None, :] - np.arange(N_PARTS)[:, None]) % N_PARTS  # row i: np.roll(x, i)
MAX_PEAKS = 90  # histogram peaks compared per state (paper 000: 4); each costs every state once
LOWPASS = Check(lambda v: 0 <= v <= MAX_LOWPASS_HALF_WINDOW,
                f"an integer from 0 to {MAX_LOWPASS_HALF_WINDOW} (MAX_LOWPASS_HALF_WINDOW)")
HEADING_STEP = Check(lambda v: v > 0 and abs(360.0 / v - round(360.0 / v)) < 1e-6 and round(360.0 / v) >= 4,
                     "a divisor of 360 of at most 90 degrees")
# Odometry noise, nav2's differential model: variance = alpha x (motion)^2. Rotation noise
# must cover a systematic rotation error (1.2 % on KARA's twin): spread over the ~90
# updates of a full turn a bias needs sqrt(alpha1) of about 0.1 or more.
COMMON: dict[str, Param] = {
    "laser_x": Param(0.0, unit="m", doc="laser position in the base frame, x (default: from /tf_static)"),
    "laser_y": Param(0.0, unit="m", doc="laser position in the base frame, y (default: from /tf_static)"),
    "laser_yaw_deg": Param(0.0, unit="deg", doc="laser yaw in the base frame (default: from /tf_static)"),
    "jump_distance": Param(0.2, unit="m", doc="consecutive scan points further apart are not one surface",
                           check=POSITIVE),
    "lowpass_half_window": Param(2, doc="low-pass filter: mean over +-this many neighbouring points",
                                 check=LOWPASS),
    "sigma_length": Param(0.1, unit="m", doc="std of a histogram length difference", check=POSITIVE),
    "likelihood_floor": Param(1e-3, doc="smallest likelihood of a state, relative to the best",
                              check=between(0, 1, open_lo=True, open_hi=True)),
    "sigma_heading_deg": Param(2.0, unit="deg", doc="std of the histogram's heading against a state's heading",
                               check=POSITIVE),
    "min_travel_distance": Param(None, float, unit="m", doc="distance travelled that triggers an update "
                                 "(stack.core.update_policy.TravelGate; default: cell_size)", check=NON_NEGATIVE),
    "min_travel_angle": Param(None, float, unit="rad", doc="rotation that triggers an update (default: the "
                              "heading step)", check=NON_NEGATIVE),
    "alpha1": Param(0.05, doc="rotation noise from rotation", check=NON_NEGATIVE),
    "alpha2": Param(0.01, unit="rad^2/m^2", doc="rotation noise from translation", check=NON_NEGATIVE),
    "alpha3": Param(0.01, doc="translation noise from translation", check=NON_NEGATIVE),
    "alpha4": Param(0.005, unit="m^2/rad^2", doc="translation noise from rotation", check=NON_NEGATIVE),
    "mode_fraction": Param(0.1, doc="a state is significant above this fraction of the best state",
                           check=between(0, 1, open_lo=True)),
    "mode_separation": Param(0.3, unit="m", doc="significant cells closer than this are one mode",
                             check=NON_NEGATIVE),
    "mode_heading_gap_deg": Param(12.0, unit="deg", doc="significant headings further apart are separate modes",
                                  check=NON_NEGATIVE),
    "mode_max_extent": Param(0.6, unit="m", doc="a mode wider than this is an unresolved region (about 4.3 std)",
                             check=NON_NEGATIVE),
    "map_resolution": Param(None, float, unit="m", doc="resolution the tables are built at: the map is coarsened "
                            "to it on load, a cell occupied if any map cell in it is (stack.grid.map_resolution; "
                            "default: the map's own when cell_size is a whole multiple of it, else the finest that "
                            "divides cell_size)", check=POSITIVE),
    "max_memory_mb": Param(DEFAULT_MAX_MEMORY_MB, unit="MiB", doc="refuse a lattice whose belief + reference "
                           "tables (or their build) would need more, estimated before anything is allocated "
                           "(stack.grid.memory)", check=POSITIVE),
    "table_cache_dir": Param("", doc="folder caching the reference tables on disk ('': $LOC_TWIN_CACHE_DIR, else "
                             "$XDG_CACHE_HOME/loc_twin or ~/.cache/loc_twin; 'off': memory only)"),
}
BASIC: dict[str, Param] = {
    "cell_size": Param(0.2, unit="m", doc="grid cell (paper 000 sec. 5.1: 20 cm)", check=POSITIVE),
    "heading_step_deg": Param(1.0, unit="deg", doc="heading step = histogram bin (paper: 1 degree)",
                              check=HEADING_STEP),
    "peaks": Param(4, doc="reference histogram peaks compared per state (paper: 4)",
                   check=Check(lambda v: 1 <= v <= MAX_PEAKS, f"an integer from 1 to {MAX_PEAKS} (MAX_PEAKS)")),
    "peak_halfwidth_deg": Param(8.0, unit="deg", doc="a peak's length is the histogram summed over +-this",
                                check=NON_NEGATIVE),
    "sigma_length": Param(0.2, unit="m", doc="std of a histogram length difference (the basic lengths are "
                          "noisier: paper sec. 4.2)", check=POSITIVE),
    "lowpass_half_window": Param(3, doc="low-pass filter: mean over +-this many neighbouring points",
                                 check=LOWPASS),
}
SFML: dict[str, Param] = {
    "cell_size": Param(0.1, unit="m", doc="grid cell (paper 000 sec. 5.1: 10 cm)", check=POSITIVE),
    "heading_step_deg": Param(4.0, unit="deg", doc="heading step (paper: 4 degrees)", check=HEADING_STEP),
    "heading_window_deg": Param(10.0, unit="deg", doc="epsilon: headings kept around each folded heading",
                                check=between(0, 45, open_hi=True)),
    "part_halfwidth_deg": Param(45.0, unit="deg", doc="pieces within this of a part's direction belong to it",
                                check=between(0, 45, open_lo=True)),
    "sigma_min_range": Param(0.05, unit="m", doc="std of the minimum-range difference", check=POSITIVE),
}


@dataclass(frozen=True)
class UpdateInfo:
    """What the last measurement update cost, counted as paper 000 counts (sec. 2, 4.2)."""

    operations: int  # state-feature comparisons: Nx * Ny * (headings compared) * (features per state)
    headings: int  # heading states compared
    features: int  # comparisons per state (basic: peaks; SFML: 4 parts + 1 minimum range)
    table_bytes: int  # precomputed reference table


class _HistogramGridLocalizer(LocalizerBase):
    """The grid, odometry handling, update gating and estimate shared by both methods."""

    name = "angle_histogram"
    features_per_state = 4

    def __init__(self, grid: OccupancyGrid, params: dict):
        self.params = params
        n_theta = int(round(360.0 / params["heading_step_deg"]))
        try:
            resolution = method_resolution(grid, params["cell_size"], params["map_resolution"])
        except ValueError as err:
            raise param_error("map_resolution" if params["map_resolution"] is not None else "cell_size",
                              str(err)) from None
        self.grid = coarsen(grid, resolution)  # the map the tables are built from
        self._notes: list[tuple[float, str]] = []
        self.n_theta = n_theta
        # the memory bound first, on the lattice over the map's whole extent (at least the one built)
        extent = (math.floor(self.grid.width * resolution / params["cell_size"] + 1e-9),
                  math.floor(self.grid.height * resolution / params["cell_size"] + 1e-9))
        self._check_memory(None, extent)
        try:
            check_state_count(self.grid, params["cell_size"], n_theta)
            self.sg: StateGrid = build_state_grid(self.grid, params["cell_size"], n_theta)
        except TableConfigError as err:
            raise param_error("cell_size", str(err)) from None
        self.memory = self._check_memory(None)  # the belief and tables, before the belief exists
        self.belief = GridBelief(self.sg)
        self.belief.set_uniform()
        self.mode_rule = ModeRule(params["mode_fraction"], params["mode_separation"],
                                  math.radians(params["mode_heading_gap_deg"]), params["mode_max_extent"])
        distance, angle = params["min_travel_distance"], params["min_travel_angle"]
        self.gate = TravelGate(params["cell_size"] if distance is None else distance,
                               self.sg.step if angle is None else angle)
        self.laser = SensorMount((params["laser_x"], params["laser_y"], math.radians(params["laser_yaw_deg"])),
                                 given=any(k in getattr(params, "given", ()) for k in MOUNT_KEYS))
        self.geometry: ScanGeometry | None = None
        self.table = None
        self.alpha = 0.0
        self.last_update: UpdateInfo | None = None
        self.odometry = OdometryBuffer(max_extrapolation=MAX_EXTRAPOLATION)
        self._applied: tuple[float, float, float] | None = None  # odometry pose the belief is at
        self._updates = 0
        self._fold_bins = max(4, int(round(90.0 / params["heading_step_deg"])))
        self._fold = None  # the last scan's folded-histogram heading

    # -------------------------------------------------------------- interface
    def initialize(self, pose: PoseWithCovariance | None) -> None:
        if pose is None:
            self.belief.set_uniform()
        else:
            x, y, yaw = pose.pose.xyyaw()
            cov = np.asarray(pose.covariance).reshape(6, 6)
            sx, sy, syaw = (math.sqrt(max(cov[i, i], 0.0)) for i in (0, 1, 5))
            self.belief.set_gaussian(x, y, yaw, sx, sy, syaw)
        self._applied = None
        self._updates = 0

    def on_odometry(self, msg: Odometry) -> None:
        self.odometry.add(msg)

    def on_image(self, image, info) -> None:
        pass  # the angle histogram uses the laser only

    def on_static_transform(self, parent: str, child: str, x: float, y: float, yaw: float) -> None:
        """The laser's mount (base -> laser_link) from /tf_static, unless the parameters
        gave one; the reference table follows it at the next scan."""
        if self.laser.on_static_transform(parent, child, x, y, yaw):
            self.geometry = None

    def prepare(self, scan: LaserScan) -> None:
        """Build (or fetch from the cache) the reference table for this scan's geometry;
        on_scan does it on the first scan."""
        self.laser.for_frame(scan.header.frame_id)  # the mount of the frame the scan names
        geo = ScanGeometry(scan.angle_min, scan.angle_increment, len(scan.ranges), scan.range_max,
                           *self.laser.pose)
        if geo != self.geometry or self.table is None:
            self.geometry = geo
            self.memory = self._check_memory(fan_layout(self.sg, geo).rays_per_block)
            self.table, how = self._build_table(geo)
            self.alpha = float(getattr(self.table, "alpha", 0.0))
            self._table_ready()
            self._notes.append((scan.header.stamp.to_seconds(),
                                f"{self.name} tables for {self._shape()}: {how}; memory estimate "
                                f"{self.memory.describe()}; holds {(self.table_bytes + self.table.nbytes) / MIB:.0f} MiB "
                                "of tables"))

    def take_notes(self) -> list[tuple[float, str]]:
        notes, self._notes = self._notes, []
        return notes

    def _shape(self, cells: tuple[int, int] | None = None) -> str:
        nx, ny = cells or (self.sg.nx, self.sg.ny)
        return (f"{nx} x {ny} cells of {self.params['cell_size']:g} m x {self.n_theta} headings (map at "
                f"{self.grid.resolution:g} m)")

    def _estimate(self, rays_per_block: int | None, cells: int) -> MemoryEstimate:
        raise NotImplementedError

    def _check_memory(self, rays_per_block: int | None, cells: tuple[int, int] | None = None) -> MemoryEstimate:
        """The estimate of what the lattice (the built one, or `cells` = (nx, ny)) holds
        and, with the scan's rays per heading step, what building its table takes; a
        StackConfigError naming max_memory_mb when it is above the bound."""
        nx, ny = cells or (self.sg.nx, self.sg.ny)
        est = self._estimate(rays_per_block, nx * ny)
        if exceeds(est, self.params["max_memory_mb"]):
            raise param_error("max_memory_mb", refusal(self.name, est, self.params["max_memory_mb"],
                                                       self._shape(cells)))
        return est

    def on_scan(self, msg: LaserScan) -> PoseEstimate | None:
        msg = msg.counter_clockwise()  # the fan layout and histograms index beams counter-clockwise
        self.prepare(msg)
        at = self.odometry.at(msg.header.stamp.to_seconds(), ODOMETRY_RULE)
        now = None if at is None else at.pose
        delta = (0.0, 0.0, 0.0) if (now is None or self._applied is None) else relative(self._applied, now)
        if self._updates and not self.gate.moved(delta):
            return None
        self._predict(delta)
        self._applied = now
        self.update(msg)
        return self.estimate(msg.header.stamp)

    def update(self, scan: LaserScan) -> None:
        """The measurement update alone (what paper 000 counts): remodel the scan as its
        angle histogram, compare it with every compared state's reference, multiply the
        belief and normalise. `last_update` then says what it cost."""
        scan = scan.counter_clockwise()
        self.prepare(scan)
        pieces = scan_pieces(scan, jump_distance=self.params["jump_distance"],
                             half_window=self.params["lowpass_half_window"], laser_pose=self.laser.pose)
        self._fold = fold_heading(pieces.directions, pieces.lengths, self._fold_bins)
        self._update(pieces, self._fold)
        self._updates += 1

    # -------------------------------------------------------------- parts
    def _predict(self, delta) -> None:
        dx, dy, dth = delta
        d2, a2 = dx * dx + dy * dy, dth * dth
        p = self.params
        self.belief.predict(dx, dy, dth, var_xy=p["alpha3"] * d2 + p["alpha4"] * a2,
                            var_theta=p["alpha1"] * a2 + p["alpha2"] * d2)

    def _histogram_heading(self, fold) -> float | None:
        """Robot heading modulo 90 deg from the folded histogram (None: no walls seen)."""
        if fold.strength <= 0:
            return None
        return self.alpha - fold.direction

    def heading_log_weight(self, slices: np.ndarray, heading: float | None) -> np.ndarray:
        """Log-likelihood of each heading slice given the histogram's heading (modulo 90
        deg): Gaussian in the distance to the nearest of heading + i * 90 deg."""
        if heading is None:
            return np.zeros(len(slices), np.float32)
        quarter = math.pi / 2
        d = np.mod(self.sg.headings[slices] - heading + quarter / 2, quarter) - quarter / 2
        return (-0.5 * (d / math.radians(self.params["sigma_heading_deg"])) ** 2).astype(np.float32)

    def estimate(self, stamp) -> PoseEstimate:
        """The belief's summary as a PoseEstimate at `stamp` (see the module docstring)."""
        s: BeliefSummary = self.belief.summary(self.mode_rule)
        x, y, yaw = s.pose
        fine = None if self._fold is None else self._histogram_heading(self._fold)
        if fine is not None:
            # the copy (fine + i * 90 deg) nearest the best state's heading
            quarter = math.pi / 2
            yaw = fine + round((yaw - fine) / quarter) * quarter
        yaw = wrap_angle(yaw)
        cov = np.zeros((6, 6))
        idx = [0, 1, 5]
        cov[np.ix_(idx, idx)] = s.covariance
        cov[2, 2] = cov[3, 3] = cov[4, 4] = UNUSED_AXIS_VARIANCE
        return PoseEstimate(stamp=stamp, pose=PoseWithCovariance(Pose.from_xyyaw(x, y, yaw), cov.ravel()),
                            hypotheses=s.hypotheses, particles=s.states, weights=s.weights,
                            best_probability=s.best_probability)

    # subclasses
    def _build_table(self, geo: ScanGeometry):
        raise NotImplementedError

    def _table_ready(self) -> None:
        valid = state_validity(self.sg, self.geometry)
        self._invalid = ~valid
        self.belief.set_valid(valid.reshape(self.sg.n_theta, self.sg.ny, self.sg.nx))

    def _update(self, pieces: Pieces, fold) -> None:
        raise NotImplementedError

    @property
    def table_bytes(self) -> int:
        return 0 if self.table is None else int(self.table.nbytes)


# ---------------------------------------------------------------------------- basic
class AngleHistogramLocalizer(_HistogramGridLocalizer):
    """Paper 000 sec. 4.1: every state, 4 reference peaks against the observed histogram."""

    name = "angle_histogram"

    def __init__(self, grid: OccupancyGrid, params: dict):
        super().__init__(grid, params)
        self.features_per_state = params["peaks"]
        self._halfwidth = int(round(params["peak_halfwidth_deg"] / params["heading_step_deg"]))

    def _build_table(self, geo: ScanGeometry) -> tuple[BasicTable, str]:
        p = self.params
        return cached_table("basic", self.grid, self.sg, geo,
                            (p["jump_distance"], self._halfwidth, p["peaks"], p["lowpass_half_window"]),
                            lambda: build_basic_table(self.grid, self.sg, geo, jump_distance=p["jump_distance"],
                                                      halfwidth=self._halfwidth, peaks=p["peaks"],
                                                      lowpass=p["lowpass_half_window"]),
                            p["table_cache_dir"])

    def _estimate(self, rays_per_block: int | None, cells: int) -> MemoryEstimate:
        return basic_estimate(self.n_theta, cells, self.params["peaks"], rays_per_block)

    def observed_histogram(self, pieces: Pieces) -> np.ndarray:
        """Base-frame histogram (bins of one heading step), box-summed like the references."""
        hist = angle_histogram(pieces.directions, pieces.lengths, self.sg.n_theta)
        return box_sum(hist, self._halfwidth).astype(np.float32)

    def _table_ready(self) -> None:
        super()._table_ready()
        # peak-major copies with machine-word indices: np.take into the observed histogram
        # is then one contiguous gather per peak
        self._bins = np.ascontiguousarray(self.table.bins.transpose(2, 0, 1)).astype(np.intp)
        self._lengths = np.ascontiguousarray(self.table.lengths.transpose(2, 0, 1))

    def _update(self, pieces: Pieces, fold) -> None:
        h = self.observed_histogram(pieces)
        n = self.sg.n_theta
        ll = np.zeros((n, self.sg.ny * self.sg.nx), np.float32)
        tmp = np.empty_like(ll)
        for p in range(self.features_per_state):  # the reference peaks: length differences
            np.take(h, self._bins[p], out=tmp)
            tmp -= self._lengths[p]
            tmp *= tmp
            ll += tmp
        ll *= np.float32(-0.5 / self.params["sigma_length"] ** 2)
        ll += self.heading_log_weight(np.arange(n), self._histogram_heading(fold))[:, None]
        np.copyto(ll, -np.inf, where=self._invalid)
        top = ll.max()
        np.maximum(ll - top, np.float32(math.log(self.params["likelihood_floor"])), out=ll)
        np.copyto(ll, -np.inf, where=self._invalid)  # where the robot cannot be: 0
        np.exp(ll, out=ll)
        self.belief.multiply_range(0, n, ll)
        self.belief.normalise()
        self.last_update = UpdateInfo(self.sg.nx * self.sg.ny * n * self.features_per_state, n,
                                      self.features_per_state, self.table_bytes)

    @property
    def table_bytes(self) -> int:
        """The reference table as the update holds it (peak bins as machine words)."""
        if self.table is None:
            return 0
        return int(self._bins.nbytes + self._lengths.nbytes)


# ---------------------------------------------------------------------------- SFML
class SfmlLocalizer(_HistogramGridLocalizer):
    """Paper 000 sec. 4.2: folded-histogram heading, reduced heading states, 4 exact part
    lengths + 1 minimum range per state."""

    name = "sfml"
    features_per_state = N_PARTS + 1

    def __init__(self, grid: OccupancyGrid, params: dict):
        super().__init__(grid, params)
        self._half_window = int(math.floor(params["heading_window_deg"] / params["heading_step_deg"] + 1e-9))
        self._part_halfwidth = math.radians(params["part_halfwidth_deg"])
        sig = np.array([params["sigma_length"]] * N_PARTS + [params["sigma_min_range"]], np.float32)
        self._inv_var = (1.0 / sig ** 2).astype(np.float32)
        self._ll = self._above = None

    def _build_table(self, geo: ScanGeometry) -> tuple[SfmlTable, str]:
        p = self.params
        return cached_table("sfml", self.grid, self.sg, geo, (p["jump_distance"], self._part_halfwidth),
                            lambda: build_sfml_table(self.grid, self.sg, geo, jump_distance=p["jump_distance"],
                                                     part_halfwidth=self._part_halfwidth),
                            p["table_cache_dir"])

    def _estimate(self, rays_per_block: int | None, cells: int) -> MemoryEstimate:
        half = int(math.floor(self.params["heading_window_deg"] / self.params["heading_step_deg"] + 1e-9))
        compared = min(self.n_theta, N_PARTS * (2 * half + 1))
        return sfml_estimate(self.n_theta, cells, compared, rays_per_block)

    def _table_ready(self) -> None:
        super()._table_ready()
        # The update's table: per heading slice, the 5 features of every cell and, as a 6th
        # row, minus 1/2 sum_f F_f^2 / sigma_f^2 (the part of the Gaussian exponent that does
        # not depend on the observation; -inf where the robot cannot be), so that one
        # vector-matrix product per slice gives each state's log-likelihood. Feature-major
        # (n, 6, cells): the product then runs along the cells (BLAS's vectorised kernel;
        # cell-major rows of 6 took 2.3 times as long).
        feats = self.table.features
        n, cells, nf = feats.shape
        aug = np.empty((n, nf + 1, cells), np.float32)
        for k in range(n):  # per slice, to bound the temporaries
            aug[k, :nf] = feats[k].T
            aug[k, nf] = -0.5 * ((feats[k] * feats[k]) @ self._inv_var)
        aug[:, nf][self._invalid] = -np.inf
        self._aug = aug

    @property
    def table_bytes(self) -> int:
        """The reference table as the update holds it (5 features + 1 constant per state)."""
        return 0 if self.table is None else int(self._aug.nbytes)

    def window_slices(self, heading: float) -> list[tuple[int, int, int]]:
        """The reduced heading states: per copy i = 0..3 of the folded heading
        (heading + i * 90 deg), the slice nearest to it and `half_window` slices on each
        side, as contiguous ranges (copy, start, stop) (a window crossing 0 is split)."""
        n, step = self.sg.n_theta, self.sg.step
        ranges = []
        for i in range(N_PARTS):
            centre = int(round((heading + i * math.pi / 2) / step)) % n
            lo, hi = centre - self._half_window, centre + self._half_window + 1
            if lo < 0:
                ranges += [(i, lo + n, n), (i, 0, hi)]
            elif hi > n:
                ranges += [(i, lo, n), (i, 0, hi - n)]
            else:
                ranges.append((i, lo, hi))
        return ranges

    def _chunk_rows(self) -> int:
        """Heading slices per run of at most CHUNK_BYTES of float32 rows (at least one)."""
        return max(1, CHUNK_BYTES // (4 * self.sg.nx * self.sg.ny))

    def _chunks(self, a: int, b: int) -> list[tuple[int, int]]:
        """Slices a..b-1 in runs of `_chunk_rows` slices."""
        step = self._chunk_rows()
        return [(lo, min(lo + step, b)) for lo in range(a, b, step)]

    def _buffers(self, total: int, cells: int) -> tuple[np.ndarray, np.ndarray]:
        """The compared states' float32 log-likelihoods and a chunk's bool mask, kept
        between updates (fresh arrays this size would be new pages every update)."""
        if self._ll is None or self._ll.shape != (total, cells):
            self._ll = np.empty((total, cells), np.float32)
            self._above = np.empty((self._chunk_rows(), cells), bool)
        return self._ll, self._above

    def _update(self, pieces: Pieces, fold) -> None:
        heading = self._histogram_heading(fold)
        cells = self.sg.nx * self.sg.ny
        if heading is None:  # no walls in view: nothing to compare, the prediction stands
            self.last_update = UpdateInfo(0, 0, self.features_per_state, self.table_bytes)
            return
        parts = part_lengths(pieces.raw_vectors, fold.direction, self._part_halfwidth)
        ranges = self.window_slices(heading)
        slices = np.concatenate([np.arange(a, b) for _, a, b in ranges])
        total = slices.size
        heading_term = self.heading_log_weight(slices, heading).astype(np.float64)
        floor = math.log(self.params["likelihood_floor"])
        # The likelihood is floored at likelihood_floor x the best state's. Pass 1, a few
        # slices at a time (`_chunks`) so that their rows stay in the cache between the
        # steps: each state's log-likelihood, each row's maximum and (`_Candidates`) the
        # states that may beat the floor.
        ll, above = self._buffers(total, cells)
        row_max = np.empty(total, np.float64)
        found = _Candidates(heading_term, floor, SPARSE_MAX_FRACTION * total * cells) \
            if -floor <= math.log(MAX_GAIN) else None
        # per copy i: observed part j points along map direction alpha + (i + j) * 90 deg at
        # these headings (row i: parts rolled by i), then the minimum range and the constant
        obs = np.empty((N_PARTS, N_PARTS + 2), np.float32)
        obs[:, :N_PARTS] = parts[_ROLLED]
        obs[:, N_PARTS] = pieces.min_range
        obs[:, :N_PARTS + 1] *= self._inv_var
        obs[:, N_PARTS + 1] = 1.0
        row = 0
        with np.errstate(invalid="ignore"):
            for i, a, b in ranges:
                weights = obs[i]
                for lo, hi in self._chunks(a, b):
                    block = ll[row:row + hi - lo]
                    np.matmul(weights, self._aug[lo:hi], out=block)
                    np.max(block, axis=1, out=row_max[row:row + hi - lo])
                    if found is not None and not found.add(lo, row, block, row_max[row:row + hi - lo], above):
                        found = None  # too many: the dense pass
                    row += hi - lo
        row_max[~np.isfinite(row_max)] = -np.inf
        top = float(np.max(row_max + heading_term))
        if found is None or not math.isfinite(top):
            self._apply_dense(ll, ranges, slices, row_max, heading_term, top, floor)
        else:
            for first, flat, factors in found.raised(top, cells):
                self.belief.multiply_states(first, flat, factors)
        self.belief.normalise()
        self.last_update = UpdateInfo(cells * total * self.features_per_state, total, self.features_per_state,
                                      self.table_bytes)

    def _apply_dense(self, ll, ranges, slices, row_max, heading_term, top: float, floor: float) -> None:
        """The floored likelihood into every compared state: each row scaled to its own
        maximum (the shifts go into the slices' scales, not their cells), the slices not
        compared at the floor."""
        # shift[r]: log of row r's best likelihood relative to the overall best (<= 0)
        with np.errstate(invalid="ignore"):
            shift = np.maximum(np.where(np.isfinite(row_max), row_max + heading_term - top, floor), floor)
        dead = shift <= floor  # nothing in these slices beats the floor
        sub = np.where(dead, 0.0, row_max).astype(np.float32)
        low = (floor - shift).astype(np.float32)
        row = 0
        for _, a, b in ranges:
            for first, stop in self._chunks(a, b):
                rows = slice(row, row + stop - first)
                x = ll[rows]
                x -= sub[rows, None]
                np.maximum(x, low[rows, None], out=x)
                x[dead[rows]] = 0.0
                np.exp(x, out=x)
                self.belief.multiply_range(first, stop, x, shift[rows])
                row += stop - first
        kept = np.zeros(self.sg.n_theta, dtype=bool)
        kept[slices] = True
        self.belief.scale_slices(~kept, floor)  # states not compared: the floor


class _Candidates:
    """The sparse form of SFML's floored likelihood. Relative to the floor (likelihood_floor
    x the best state's likelihood), a state's likelihood is max(1, exp(ll + h - top) /
    likelihood_floor) (h its slice's heading term, top the best state's log-likelihood):
    every state at the floor, compared or not, keeps its value (a factor common to all
    states, which normalising removes), and only the states above it are raised, by their
    ratio to it.

    top is known only after the last slice; `add` keeps, chunk by chunk while it is in the
    cache, the states above the floor of the best state so far (a lower floor, so a
    superset), and `raised` keeps those above the final one. More than `limit` of them
    (after dropping the ones below the current floor): `add` says False, the dense pass is
    then cheaper."""

    def __init__(self, heading_term: np.ndarray, floor: float, limit: float):
        self.h, self.floor, self.limit = heading_term, floor, limit
        self.best = -np.inf
        self.found: list[tuple[int, int, np.ndarray, np.ndarray]] = []  # (slice, row, flat, float32 values)
        self.count = 0

    def add(self, first_slice: int, row: int, block: np.ndarray, block_max: np.ndarray, mask: np.ndarray) -> bool:
        h = self.h[row:row + block.shape[0]]
        best = np.max(block_max + h)
        if best > self.best:
            self.best = float(best)
        if not math.isfinite(self.best):
            return True
        threshold = self.best + self.floor - h  # a row's floor, in its log-likelihood
        live = np.flatnonzero(block_max > threshold)
        if live.size == 0:
            return True
        r0, r1 = int(live[0]), int(live[-1]) + 1
        # a float32 threshold at or below the float64 one (a superset: `raised` sorts them out)
        t32 = threshold[r0:r1].astype(np.float32)
        t32 = np.where(t32 > threshold[r0:r1], np.nextafter(t32, np.float32(-np.inf)), t32)
        m = mask[:r1 - r0]
        np.greater(block[r0:r1], t32[:, None], out=m)
        flat = np.flatnonzero(m)
        self.found.append((first_slice + r0, row + r0, flat, block[r0:r1].reshape(-1).take(flat)))
        self.count += flat.size
        if self.count > self.limit:
            self._keep_above(self.best, block.shape[1])
        return self.count <= self.limit

    def _keep_above(self, top: float, cells: int) -> list[tuple[int, np.ndarray, np.ndarray]]:
        """Drops the states at or below the floor of `top`; returns per entry (first slice,
        flat indices, the excess over the floor in log)."""
        kept, self.count = [], 0
        out = []
        for first_slice, row, flat, values in self.found:
            excess = values.astype(np.float64) - (top + self.floor - self.h[row + flat // cells])
            up = excess > 0
            flat, values, excess = flat[up], values[up], excess[up]
            if flat.size:
                kept.append((first_slice, row, flat, values))
                out.append((first_slice, flat, excess))
                self.count += flat.size
        self.found = kept
        return out

    def raised(self, top: float, cells: int) -> list[tuple[int, np.ndarray, np.ndarray]]:
        """Per run of slices: (first slice, flat indices from its first cell, factors > 1)."""
        return [(first, flat, np.exp(excess)) for first, flat, excess in self._keep_above(top, cells)]


# ---------------------------------------------------------------------------- registry
def create_angle_histogram(grid: OccupancyGrid, params: dict, rng: np.random.Generator) -> AngleHistogramLocalizer:
    return AngleHistogramLocalizer(grid, resolve("angle_histogram", {**COMMON, **BASIC}, params))


def create_sfml(grid: OccupancyGrid, params: dict, rng: np.random.Generator) -> SfmlLocalizer:
    return SfmlLocalizer(grid, resolve("sfml", {**COMMON, **SFML}, params))
