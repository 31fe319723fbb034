"""Shared setup of the grid-method benchmarks (full Markov, angle histogram / SFML).

`corridor_grid_and_scan()` is paper 000's 25 m x 7 m corridor (`paper000_corridor`)
rasterised at 10 cm, the grid the paper localizes on, with one KARA SICK scan (361 beams
over the front 180 degrees, 4 m) rendered from a known pose by exact ray casting in that
map, plus the SICK's 5 mm range noise. Every sensor number comes from KARA's robot
profile (`twin.robots`), every world number from the preset.
"""

from __future__ import annotations

import functools
import math

import numpy as np

from stack.maps import OccupancyGrid, cast_rays
from stack.msgs import Header, LaserScan, Time
from twin.geometry import floor_geometry
from twin.map_export import rasterise
from twin.presets import preset
from twin.robots import robot_profile
from twin.urdf_frames import UrdfModel

CORRIDOR = "paper000_corridor"
GRID_RESOLUTION = 0.10  # m: paper 000's corridor grid, 250 x 70 cells of 10 cm
# The laser's pose in the map: in the open middle of the hall, off the lattice's cell
# centres and off its heading steps, looking north-east past the information desk.
TRUE_LASER_POSE = (9.33, 3.47, math.radians(31.0))
SCAN_SEED = 0


@functools.lru_cache(maxsize=1)
def corridor_grid() -> OccupancyGrid:
    profile = robot_profile("kara")
    laser_height = float(UrdfModel(profile.urdf).fixed_transform(profile.lidar.frame_id).t[2])
    world = preset(CORRIDOR)
    return rasterise(floor_geometry(world, world.floors[0]), GRID_RESOLUTION, laser_height)


def render_scan(grid: OccupancyGrid, laser_pose, lidar, rng: np.random.Generator | None = None,
                stamp: float = 0.0) -> LaserScan:
    """A LaserScan of `lidar` (a twin LidarSpec) from `laser_pose` in `grid`: exact
    cast_rays ranges, plus the spec's near-range noise when `rng` is given; +inf for no
    return within range_max (REP 117)."""
    angles = lidar.angle_min + lidar.angle_increment * np.arange(lidar.beam_count)
    ranges = cast_rays(grid, np.array([laser_pose], dtype=float), angles, lidar.range_max)[0]
    if rng is not None:
        hit = np.isfinite(ranges)
        ranges[hit] += rng.normal(0.0, lidar.noise_sigma_near, hit.sum())
        ranges[hit & (ranges >= lidar.range_max)] = np.inf
    return LaserScan(header=Header(Time.from_seconds(stamp), lidar.frame_id), angle_min=lidar.angle_min,
                     angle_max=lidar.angle_max, angle_increment=lidar.angle_increment,
                     time_increment=lidar.time_increment, scan_time=lidar.scan_time,
                     range_min=lidar.range_min, range_max=lidar.range_max,
                     ranges=ranges.astype(np.float32))


def corridor_grid_and_scan() -> tuple[OccupancyGrid, LaserScan, tuple[float, float, float]]:
    """(grid, scan, true_pose): the corridor map at 10 cm, one 361-beam KARA scan, and the
    LASER's true pose (x, y, yaw) the scan was rendered from."""
    grid = corridor_grid()
    scan = render_scan(grid, TRUE_LASER_POSE, robot_profile("kara").lidar, np.random.default_rng(SCAN_SEED))
    return grid, scan, TRUE_LASER_POSE


def prepared_markov(grid: OccupancyGrid, scan: LaserScan, params: dict | None = None):
    """A `markov` localizer on `grid` (defaults: 10 cm, 4 degrees, every beam), started
    uniform, with its expected-range table for `scan` built (untimed: the table is the
    per-map precomputation, cached). Returns (localizer, table build seconds)."""
    import time

    from stack.registry import create_localizer

    loc = create_localizer("markov", grid, dict(params or {}), np.random.default_rng(0))
    loc.initialize(None)
    t0 = time.perf_counter()
    loc.table_for(scan)
    return loc, time.perf_counter() - t0
