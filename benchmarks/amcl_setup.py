"""Shared setup of the particle-filter benchmarks (AMCL latency, Text-MCL): paper 001's
corridor map at 0.05 m with one RPLIDAR scan ray-cast from a known pose plus the A2's 1 %
range noise, and rounds that each start from the same primed filter state."""

from __future__ import annotations

import dataclasses

import numpy as np

from stack.maps import cast_rays
from stack.msgs import Header, LaserScan, Odometry, Pose, PoseWithCovariance, Time, TwistWithCovariance
from twin.geometry import floor_geometry
from twin.map_export import rasterise
from twin.presets import preset
from twin.robots import robot_profile, with_lidar
from twin.urdf_frames import UrdfModel


def kobuki_corridor(true_pose: tuple[float, float, float]):
    """(grid, scan): floor 5 of paper001_corridor as the Kobuki's laser sees it, and one
    800-beam, 8 m scan (paper 001's range) from `true_pose` with the RPLIDAR's noise."""
    profile = with_lidar(robot_profile("kobuki"), range_max=8.0)
    lidar = profile.lidar
    height = float(UrdfModel(profile.urdf).fixed_transform(lidar.frame_id).t[2])
    grid = rasterise(floor_geometry(preset("paper001_corridor"), 5), 0.05, height)
    angles = lidar.angle_min + lidar.angle_increment * np.arange(lidar.beam_count)
    ranges = cast_rays(grid, np.array([true_pose]), angles, lidar.range_max)[0]
    rng = np.random.default_rng(0)
    ranges = ranges + rng.normal(0.0, 1.0, ranges.shape) * lidar.noise_sigma(np.nan_to_num(ranges, posinf=0.0))
    scan = LaserScan(Header(Time(), lidar.frame_id), lidar.angle_min, lidar.angle_max, lidar.angle_increment,
                     lidar.time_increment, lidar.scan_time, lidar.range_min, lidar.range_max,
                     ranges.astype(np.float32))
    return grid, scan


def odometry(t: float, x: float) -> Odometry:
    return Odometry(Header(Time.from_seconds(t), "odom"), "base_footprint",
                    PoseWithCovariance(Pose.from_xyyaw(x, 0.0, 0.0)), TwistWithCovariance())


def primed_update(amcl, start: PoseWithCovariance, scan: LaserScan, step: float):
    """A pytest-benchmark `setup` for timing one update: each round the filter starts at
    `start` (what the first scan after initialize leaves, nav2's pf_init_), the odometry has
    moved `step` metres (over update_min_d, so the update runs), and the scan is stamped then."""
    clock = {"t": 0.0}

    def setup():
        clock["t"] += 1.0
        t = clock["t"]
        amcl.on_odometry(odometry(t, 0.0))
        amcl.initialize(start)
        amcl._pf_init, amcl._pf_odom_pose = True, np.array([0.0, 0.0, 0.0])
        amcl.on_odometry(odometry(t + 0.1, step))
        return (dataclasses.replace(scan, header=Header(Time.from_seconds(t + 0.1), scan.header.frame_id)),), {}

    return setup
