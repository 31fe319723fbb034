"""`twin demo`: drive the Kobuki down paper 001's corridor and draw what the twin produced.

The picture shows the exported map, the true path, the odometry path (odom frame placed
at the start pose, as a localizer would see it with no corrections) and the last scan's
points drawn from the true pose, so a person can check the twin at a glance: the scan
must lie on the walls, the odometry must drift a little and not a lot.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from harness.timing import TwinStepTimer
from twin.driver import WaypointFollower
from twin.map_export import rasterise
from twin.geometry import floor_geometry
from twin.odometry import Calibration
from twin.presets import preset
from twin.robots import robot_profile, with_lidar
from twin.sim import Simulation
from twin.urdf_frames import UrdfModel

DEMO_START = (1.0, 0.925, 0.0)  # corridor centre line, 1 m from the west end
DEMO_GOAL_X = 52.0
DEMO_SPEED = 0.6


@dataclass
class DemoResult:
    distance: float  # true path length [m]
    sim_time: float  # s
    wall_time: float  # s of wall time stepping the simulation
    setup_time: float  # s to build the world and load the robot
    drift_position: float  # |odometry - truth| at the end [m]
    drift_yaw: float  # rad
    scans: int
    odometry_messages: int
    image: Path | None
    speed: dict[str, float]  # harness.timing.twin_speed: raw and normalised real-time factors, step time ratio

    @property
    def real_time_factor(self) -> float:
        """The raw figure: simulated time over the wall time of stepping (the machine's load in it)."""
        return self.sim_time / self.wall_time

    @property
    def normalised_real_time_factor(self) -> float:
        """The real-time factor on the nominal machine, from the stepping timed against
        interleaved reference work (docs/timing.md): what a competing load does not change."""
        return self.speed["twin_real_time_factor_normalised"]


def run_demo(out: Path | None = Path("demo.png"), *, seed: int = 0, speed: float = DEMO_SPEED,
             calibration: Calibration = Calibration(wheel_radius_error=0.01), camera: bool = False,
             lidar_range: float | None = None) -> DemoResult:
    spec = preset("paper001_corridor")
    profile = robot_profile("kobuki")
    if lidar_range is not None:
        profile = with_lidar(profile, range_max=lidar_range)
    follower = WaypointFollower([(DEMO_GOAL_X, DEMO_START[1])], speed=speed, max_omega=profile.drive.max_angular)
    true_path, odom_path = [], []
    last_scan = None
    scans = odoms = 0
    setup0 = time.perf_counter()
    with Simulation(spec, profile, DEMO_START, seed=seed, calibration=calibration,
                    camera_rate_hz=profile.camera.rate_hz if camera else None) as sim:
        timer = TwinStepTimer()
        wall0 = time.perf_counter()
        time_limit = 3.0 * (DEMO_GOAL_X - DEMO_START[0]) / speed  # a stuck robot must not hang the demo
        while not follower.done and sim.time < time_limit:
            pose = sim.true_pose()
            out_msgs = timer.timed(sim.step, *follower.command(pose.x, pose.y, pose.yaw))
            if out_msgs.odometry:
                true_path.append((pose.x, pose.y, pose.yaw))
                for o in out_msgs.odometry:
                    odom_path.append(o.pose.pose.xyyaw())
                odoms += len(out_msgs.odometry)
            if out_msgs.scans:
                last_scan = out_msgs.scans[-1]
                last_scan_pose = sim.true_pose()
                scans += len(out_msgs.scans)
        wall = timer.wall_seconds  # the stepping alone (the reference work and the bookkeeping left out)
        sim_time = sim.time
        final = sim.true_pose()
    setup = wall0 - setup0

    true_xy = np.array([(x, y) for x, y, _ in true_path])
    odom_map = np.array([_odom_to_map(o) for o in odom_path])
    drift = float(math.hypot(odom_map[-1, 0] - final.x, odom_map[-1, 1] - final.y))
    drift_yaw = abs(math.atan2(math.sin(odom_map[-1, 2] - final.yaw), math.cos(odom_map[-1, 2] - final.yaw)))
    distance = float(np.sum(np.hypot(*np.diff(true_xy, axis=0).T)))
    if out is not None:
        _draw(out, spec, true_xy, odom_map, last_scan, last_scan_pose, profile)
    return DemoResult(distance, sim_time, wall, setup, drift, drift_yaw, scans, odoms, out, timer.speed(sim_time))


def _odom_to_map(o: tuple[float, float, float]) -> tuple[float, float, float]:
    """The odom frame starts at the robot's start pose."""
    x0, y0, yaw0 = DEMO_START
    x, y, yaw = o
    c, s = math.cos(yaw0), math.sin(yaw0)
    return x0 + c * x - s * y, y0 + s * x + c * y, yaw0 + yaw


def _scan_points(scan, pose, profile) -> np.ndarray:
    """The scan's returns in the map, from the true pose of the robot and the laser mount."""
    mount_x = float(UrdfModel(profile.urdf).fixed_transform(profile.lidar.frame_id).t[0])
    r = np.asarray(scan.ranges, dtype=float)
    a = scan.angles()
    ok = np.isfinite(r)
    lx = pose.x + mount_x * math.cos(pose.yaw)
    ly = pose.y + mount_x * math.sin(pose.yaw)
    return np.stack([lx + r[ok] * np.cos(pose.yaw + a[ok]), ly + r[ok] * np.sin(pose.yaw + a[ok])], axis=1)


def _draw(out: Path, spec, true_xy, odom_map, scan, scan_pose, profile) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    grid = rasterise(floor_geometry(spec, spec.floors[0]))
    shade = np.full(grid.data.shape, 0.8)
    shade[grid.data == 0] = 1.0
    shade[grid.data == 100] = 0.0
    ox, oy, _ = grid.origin
    extent = (ox, ox + grid.width * grid.resolution, oy, oy + grid.height * grid.resolution)
    points = _scan_points(scan, scan_pose, profile) if scan is not None else np.zeros((0, 2))

    fig, (top, zoom) = plt.subplots(2, 1, figsize=(16, 6.5), gridspec_kw={"height_ratios": [1, 1.6]})
    for ax in (top, zoom):
        ax.imshow(shade, cmap="gray", vmin=0, vmax=1, origin="lower", extent=extent, interpolation="nearest")
        ax.plot(true_xy[:, 0], true_xy[:, 1], "-", color="tab:green", lw=1.5, label="true path")
        ax.plot(odom_map[:, 0], odom_map[:, 1], "--", color="tab:orange", lw=1.2, label="odometry")
        ax.plot(points[:, 0], points[:, 1], ".", color="tab:red", ms=2.5, label="last scan (true pose)")
        ax.set_aspect("equal")
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
    top.set_title(f"{spec.name}: Kobuki twin, {true_xy[-1, 0] - true_xy[0, 0]:.1f} m along the corridor")
    top.legend(loc="upper left", fontsize=8, ncol=3)
    zoom.set_xlim(scan_pose.x - 9, scan_pose.x + 2)
    zoom.set_ylim(extent[2], extent[3])
    zoom.set_title("last 9 m, with the last scan")
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)
