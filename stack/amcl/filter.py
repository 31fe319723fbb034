"""AMCL, the localizer: nav2_amcl's update cycle over the parts in this package.

One scan (`on_scan`) goes through what `AmclNode::laserReceived` does:

1. the odometry pose at the scan's stamp (interpolated, as TF would; outside the buffer the
   nearest message held: `ODOMETRY_RULE`, `stack.core.odometry_buffer`);
2. the first scan after `initialize` always updates (no motion step); later ones only when
   the odometry moved more than `update_min_d` in x or in y (odom frame, nav2's test) or
   turned more than `update_min_a` since the last update (`stack.core.update_policy.Nav2MotionGate`),
   else the scan is skipped (`None`: not an iteration);
3. motion update of every particle (`motion_model`), sensor update (`likelihood_field` or
   `beam_model`), weights normalised and fed to the recovery averages (`recovery`);
4. every `resample_interval`-th update: KLD-sized low-variance resampling with random
   particles when the weights collapsed (`resampling`, `kld`, `recovery`);
5. the clusters (`clusters`); the estimate is the heaviest cluster's mean with the whole
   set's covariance, as nav2 publishes them (`publishAmclPose`), stamped with the scan's stamp.

`hypotheses` is the number of clusters holding at least `hypothesis_min_weight` of the
weight. Differences from nav2, all small: an estimate is returned on every filter update
(nav2 publishes amcl_pose only after a resample; the same with the default interval 1);
uniform particles are spread inside their free cell, not put at its centre; headings are
wrapped (nav2 lets them grow) and clusters join across +-pi. Off by default and not nav2
(`params.HARNESS_PARAMETERS`): `base_to_laser` (nav2 reads it from TF), `scan_deskew`,
`likelihood_field_subdivision`; the beam model's `beam_range_table` (on by default: expected
ranges from a table, docs/amcl_beam_table.md) and `beam_table_cache_dir`.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from stack.amcl.beam_model import BeamModel
from stack.amcl.clusters import Clusters, cluster, set_covariance
from stack.amcl.likelihood_field import LikelihoodField, LikelihoodFieldModel, LikelihoodFieldProbModel
from stack.amcl.motion_model import DifferentialMotionModel
from stack.amcl.params import AmclParams, resolve_params
from stack.amcl.recovery import AugmentedMcl, FreeSpaceSampler
from stack.amcl.resampling import AdaptiveResampler
from stack.amcl.scan import beam_indices, range_limits, scan_beams
from stack.core.mount import SensorMount
from stack.core.odometry_buffer import OdometryBuffer, Rule
from stack.core.se2 import relative, wrap_angle_mod
from stack.core.update_policy import EveryN, Nav2MotionGate
from stack.localizer import LocalizerBase, PoseEstimate, StackConfigError
from stack.maps import OccupancyGrid
from stack.maps.occupancy_grid import MAX_CELLS
from stack.msgs import LaserScan, Odometry, Pose, PoseWithCovariance

# nav2 AmclNode::initOdometry: the covariance of a pose given without one (set_initial_pose)
DEFAULT_INITIAL_COV = (0.5 ** 2, 0.5 ** 2, (math.pi / 12.0) ** 2)
CONVERGED_DISTANCE = 0.5  # m; nav2 pf_alloc's dist_threshold, for beam skipping
ODOMETRY_RULE = Rule.INTERPOLATE_OR_HOLD  # the odometry at a scan's stamp (stack.core.odometry_buffer)


def create(grid: OccupancyGrid, params: dict, rng: np.random.Generator) -> Amcl:
    return Amcl(grid, resolve_params(params), rng, mount_given="base_to_laser" in params)


class Amcl(LocalizerBase):
    name = "amcl"

    def __init__(self, grid: OccupancyGrid, params: AmclParams | dict | None, rng: np.random.Generator,
                 mount_given: bool | None = None):
        """`mount_given`: the parameters named `base_to_laser`, so /tf_static does not
        override it (default: whether a parameter dict has the key; resolved AmclParams
        count as given)."""
        if mount_given is None:
            mount_given = isinstance(params, AmclParams) or "base_to_laser" in (params or {})
        self.params = p = params if isinstance(params, AmclParams) else resolve_params(params)
        self.grid, self.rng = grid, rng
        self.motion = DifferentialMotionModel(p.alpha1, p.alpha2, p.alpha3, p.alpha4)
        if p.laser_model_type == "beam":
            self.sensor = BeamModel(grid, p.z_hit, p.z_short, p.z_max, p.z_rand, p.sigma_hit, p.lambda_short,
                                    range_table=p.beam_range_table, cache_dir=p.beam_table_cache_dir)
        else:
            # the map's distance transform, once
            sub_cells = grid.width * grid.height * p.likelihood_field_subdivision ** 2
            if sub_cells > MAX_CELLS:
                raise StackConfigError(f"likelihood_field_subdivision: {p.likelihood_field_subdivision} on a "
                                       f"{grid.width} x {grid.height} map is {sub_cells / 1e6:.1f} M sub-cells; at "
                                       f"most {MAX_CELLS / 1e6:g} M (MAX_CELLS, stack/maps/occupancy_grid.py)")
            field = LikelihoodField(grid, p.laser_likelihood_max_dist, p.likelihood_field_subdivision)
            if p.laser_model_type == "likelihood_field_prob":
                self.sensor = LikelihoodFieldProbModel(field, p.z_hit, p.z_rand, p.sigma_hit, p.do_beamskip,
                                                       p.beam_skip_distance, p.beam_skip_threshold,
                                                       p.beam_skip_error_threshold)
            else:
                self.sensor = LikelihoodFieldModel(field, p.z_hit, p.z_rand, p.sigma_hit)
        self.free_space = FreeSpaceSampler(grid)
        if len(self.free_space) == 0:
            raise StackConfigError("amcl: the map has no free cell; global localization is impossible")
        self.recovery = AugmentedMcl(p.recovery_alpha_slow, p.recovery_alpha_fast)
        self.resampler = AdaptiveResampler(p.min_particles, p.max_particles, p.pf_err, p.pf_z, self.recovery,
                                           self.free_space)
        self.interval = EveryN(p.resample_interval)
        self.gate = Nav2MotionGate(p.update_min_d, p.update_min_a)
        self.laser = SensorMount(p.base_to_laser, given=mount_given)
        self.odometry = OdometryBuffer()
        self.particles = np.zeros((0, 3))
        self.weights = np.zeros(0)
        self.clusters: Clusters | None = None
        self.converged = False
        self._pf_odom_pose: tuple[float, float, float] | None = None
        self._pf_init = False  # nav2's pf_init_: False until the first scan after initialize
        self._indices_cache: dict[tuple[int, str], np.ndarray] = {}

    # ------------------------------------------------------------------ interface
    def initialize(self, pose: PoseWithCovariance | None) -> None:
        p = self.params
        n = p.max_particles
        if pose is None and p.set_initial_pose:
            ip = p.initial_pose
            cov = np.diag(DEFAULT_INITIAL_COV)
            particles = self._gaussian(np.array([ip["x"], ip["y"], ip["yaw"]]), cov, n)
        elif pose is None:
            particles = self.free_space.sample(n, self.rng)  # nav2 global localization
        else:
            c6 = np.asarray(pose.covariance, dtype=np.float64).reshape(6, 6)
            cov = np.zeros((3, 3))
            cov[:2, :2] = c6[:2, :2]
            cov[2, 2] = c6[5, 5]
            particles = self._gaussian(np.array(pose.pose.xyyaw()), cov, n)
        self.initialize_from_particles(particles, np.full(len(particles), 1.0 / len(particles)))

    def initialize_from_particles(self, particles: np.ndarray, weights: np.ndarray) -> None:
        """Restart the filter from the given weighted poses, as nav2's `pf_init_model` and
        beluga's `initialize(distribution)` do: `particles` (N, 3) x, y, yaw in the map frame
        and their `weights` (N,), taken as given (normalised by the caller). The recovery
        averages, the convergence flag and the resampling count restart, the clusters are
        recomputed, and the next scan anchors the odometry without a motion step (nav2's
        pf_init_ = false). Draws nothing from the random generator."""
        particles = np.asarray(particles, dtype=np.float64)
        weights = np.asarray(weights, dtype=np.float64)
        if particles.ndim != 2 or particles.shape[1] != 3 or len(particles) == 0:
            raise ValueError(f"amcl: particles must be a non-empty (N, 3) array, got shape {particles.shape}")
        if weights.shape != (len(particles),):
            raise ValueError(f"amcl: weights must have shape ({len(particles)},), got {weights.shape}")
        self.particles, self.weights = particles, weights
        self.recovery.reset()
        self.converged = False
        self.clusters = cluster(self.particles, self.weights)
        self._pf_init = False
        self.interval.reset()

    def on_static_transform(self, parent: str, child: str, x: float, y: float, yaw: float) -> None:
        """The laser's mount from /tf_static (what nav2 reads from TF), unless the
        parameters gave `base_to_laser`."""
        if self.laser.on_static_transform(parent, child, x, y, yaw):
            self.params = dataclasses.replace(self.params, base_to_laser=self.laser.pose)

    def on_odometry(self, msg: Odometry) -> None:
        self.odometry.add(msg)

    def odometry_at(self, stamp: float) -> tuple[float, float, float] | None:
        """The odometry pose at `stamp` [s] by AMCL's rule (ODOMETRY_RULE); None without odometry."""
        at = self.odometry.at(stamp, ODOMETRY_RULE)
        return None if at is None else at.pose

    def on_image(self, image, info) -> None:
        pass  # AMCL does not use the camera

    def on_scan(self, msg: LaserScan) -> PoseEstimate | None:
        if self.laser.for_frame(msg.header.frame_id):  # nav2 looks the laser up by the scan's frame
            self.params = dataclasses.replace(self.params, base_to_laser=self.laser.pose)
        if not self.odometry:
            return None  # nav2: no odom->base transform for the scan yet
        if len(self.particles) == 0:
            self.initialize(None)
        p = self.params
        t_scan = msg.header.stamp.to_seconds()
        pose = self.odometry_at(t_scan)
        if not self._pf_init:
            self._pf_odom_pose = pose
            self._pf_init = True
            self.interval.reset()
        else:
            if not self.gate.moved(self._pf_odom_pose, pose):
                return None
            self.particles = self.motion.sample(self.particles, self._pf_odom_pose, pose, self.rng)
        self._sensor_update(msg, pose, t_scan)
        self._pf_odom_pose = pose
        bins = None
        if self.interval.due():
            self.particles = self.resampler.resample(self.particles, self.weights, self.rng)
            self.weights = np.full(len(self.particles), 1.0 / len(self.particles))
            bins = self.resampler.last_bins
            if isinstance(self.sensor, LikelihoodFieldProbModel) and p.do_beamskip:  # only beam skipping asks
                self.converged = self._all_within(CONVERGED_DISTANCE)
        self.clusters = cluster(self.particles, self.weights, bins)
        return self._estimate(msg)

    # ------------------------------------------------------------------ steps
    def _beams(self, msg: LaserScan, pose: np.ndarray | None, t_scan: float):
        """The scan's selected beams in the base frame (deskewed by the odometry when asked
        and `pose`, the odometry pose at the scan's stamp, is given)."""
        p = self.params
        key = (len(msg.ranges), p.laser_model_type)
        if key not in self._indices_cache:
            self._indices_cache[key] = beam_indices(len(msg.ranges), p.max_beams, p.laser_model_type)
        indices = self._indices_cache[key]
        range_max, range_min = range_limits(msg, p.laser_max_range, p.laser_min_range)
        offsets = None
        if p.scan_deskew and msg.time_increment > 0 and pose is not None:
            beam_times = t_scan + msg.time_increment * indices
            offsets = relative(pose, self.odometry.poses_at(beam_times), wrap=None)
        return scan_beams(msg, indices, self.laser.pose, range_max, range_min, offsets)

    def scan_likelihoods(self, poses: np.ndarray, msg: LaserScan) -> np.ndarray:
        """The sensor model's likelihood of a scan taken standing still at each of `poses`
        (N x 3), without touching the filter: for proposals such as Text-MCL's seeding."""
        beams = self._beams(msg, None, msg.header.stamp.to_seconds())
        if isinstance(self.sensor, LikelihoodFieldProbModel):
            return self.sensor.likelihoods(poses, beams, converged=False)
        return self.sensor.likelihoods(poses, beams)

    def _sensor_update(self, msg: LaserScan, pose: np.ndarray, t_scan: float) -> None:
        beams = self._beams(msg, pose, t_scan)
        if isinstance(self.sensor, LikelihoodFieldProbModel):
            factor = self.sensor.likelihoods(self.particles, beams, converged=self.converged)
        else:
            factor = self.sensor.likelihoods(self.particles, beams)
        weights = self.weights * factor
        total = weights.sum()
        if total > 0 and math.isfinite(total):
            self.recovery.update(float(total / len(weights)))  # weights.mean(): the same sum over n
            self.weights = weights / total
        else:  # nav2: "Handle zero total"
            self.weights = np.full(len(self.particles), 1.0 / len(self.particles))

    def _all_within(self, d: float) -> bool:
        mean = self.particles[:, :2].mean(axis=0)
        return bool((np.abs(self.particles[:, :2] - mean) <= d).all())

    def _estimate(self, msg: LaserScan) -> PoseEstimate:
        c = self.clusters
        x, y, yaw = c.mean[0]
        whole = c.cov[0] if c.count == 1 else set_covariance(self.particles, self.weights)
        cov = np.zeros((6, 6))  # nav2 publishes the whole set's covariance with the heaviest cluster's mean
        cov[:2, :2] = whole[:2, :2]
        cov[5, 5] = whole[2, 2]
        return PoseEstimate(stamp=msg.header.stamp,
                            pose=PoseWithCovariance(Pose.from_xyyaw(float(x), float(y), float(yaw)), cov.ravel()),
                            hypotheses=c.significant(self.params.hypothesis_min_weight),
                            particles=self.particles.copy(), weights=self.weights.copy())

    def _gaussian(self, mean: np.ndarray, cov: np.ndarray, n: int) -> np.ndarray:
        """n poses ~ N(mean, cov) (nav2 pf_pdf_gaussian_sample: through the eigenvectors)."""
        values, vectors = np.linalg.eigh(cov)
        z = self.rng.standard_normal((n, 3)) * np.sqrt(np.maximum(values, 0.0))
        poses = mean + z @ vectors.T
        poses[:, 2] = wrap_angle_mod(poses[:, 2])
        return poses
