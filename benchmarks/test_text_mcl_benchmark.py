"""Text-MCL's costs with 100 particles (issue 6), against AMCL with the same 100 particles
and the same parameters measured in the same run (the baseline).

- one update between plates, `TextMcl.on_scan`: the door-leaf line fit (front_wall) plus
  AMCL's motion + likelihood field + resampling + clusters;
- one re-seeding at a read plate, `TextMcl._close_visit`: the vote, the landmark lookup and
  100 particles drawn in the ellipse with their Gaussian weights.
The scan is a ray-cast RPLIDAR scan (1 % range noise) in front of door 505 on paper 001's
corridor map; each round advances the odometry 0.3 m (over update_min_d) so the update runs.
Timings are reported, not asserted; what is asserted is that the timed call did its job.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest

from stack.amcl.filter import Amcl
from stack.amcl.params import resolve_params
from stack.localizer import create_localizer
from stack.maps import cast_rays
from stack.msgs import Header, LaserScan, Odometry, Pose, PoseWithCovariance, Time, TwistWithCovariance
from twin.geometry import floor_geometry
from twin.map_export import rasterise
from twin.presets import preset
from twin.robots import robot_profile, with_lidar
from twin.urdf_frames import UrdfModel

ROOT = Path(__file__).resolve().parents[1]
LANDMARKS = ROOT / "scenarios" / "maps" / "paper001_text_landmarks.yaml"
AMCL_FILE = ROOT / "scenarios" / "params" / "nav2_amcl_kobuki.yaml"
DOOR_505 = (23.6, 0.925, math.pi / 2)  # facing door 505's plate from the centre line
STEP = 0.3  # m of odometry per timed update (> update_min_d)
PARTICLES = 100  # paper 001


@pytest.fixture(scope="module")
def corridor():
    profile = with_lidar(robot_profile("kobuki"), range_max=8.0)
    lidar = profile.lidar
    height = float(UrdfModel(profile.urdf).fixed_transform(lidar.frame_id).t[2])
    grid = rasterise(floor_geometry(preset("paper001_corridor"), 5), 0.05, height)
    angles = lidar.angle_min + lidar.angle_increment * np.arange(lidar.beam_count)
    ranges = cast_rays(grid, np.array([DOOR_505]), angles, lidar.range_max)[0]
    ranges = ranges + np.random.default_rng(0).normal(0.0, 1.0, ranges.shape) * \
        lidar.noise_sigma(np.nan_to_num(ranges, posinf=0.0))
    scan = LaserScan(Header(Time(), lidar.frame_id), lidar.angle_min, lidar.angle_max, lidar.angle_increment,
                     lidar.time_increment, lidar.scan_time, lidar.range_min, lidar.range_max,
                     ranges.astype(np.float32))
    return grid, scan


def odometry(t: float, x: float) -> Odometry:
    return Odometry(Header(Time.from_seconds(t), "odom"), "base_footprint",
                    PoseWithCovariance(Pose.from_xyyaw(x, 0.0, 0.0)), TwistWithCovariance())


AMCL_PARAMS = {"params_file": str(AMCL_FILE), "min_particles": PARTICLES, "max_particles": PARTICLES,
               "likelihood_field_subdivision": 5}


def _timed_update(benchmark, filter_amcl, scan, call):
    """Rounds that each start from particles around the true pose and 0.3 m of odometry."""
    start = PoseWithCovariance(Pose.from_xyyaw(*DOOR_505), np.diag([0.05 ** 2, 0.05 ** 2, 0, 0, 0, 0.02 ** 2]).ravel())
    clock = {"t": 0.0}

    def setup():
        clock["t"] += 1.0
        t = clock["t"]
        filter_amcl.on_odometry(odometry(t, 0.0))
        filter_amcl.initialize(start)
        filter_amcl._pf_init, filter_amcl._pf_odom_pose = True, np.array([0.0, 0.0, 0.0])
        filter_amcl.on_odometry(odometry(t + 0.1, STEP))
        return (dataclasses.replace(scan, header=Header(Time.from_seconds(t + 0.1), scan.header.frame_id)),), {}

    return benchmark.pedantic(call, setup=setup, rounds=50, iterations=1)


@pytest.mark.benchmark(group="text-mcl-100")
def test_amcl_100_update_baseline(benchmark, record, corridor):
    grid, scan = corridor
    amcl = Amcl(grid, resolve_params(AMCL_PARAMS), np.random.default_rng(1))
    estimate = _timed_update(benchmark, amcl, scan, amcl.on_scan)
    assert estimate is not None and len(amcl.particles) == PARTICLES
    record("AMCL update, 100 particles (same parameters)", baseline=True)


@pytest.mark.benchmark(group="text-mcl-100")
def test_text_mcl_update_between_plates(benchmark, record, corridor):
    grid, scan = corridor
    tm = create_localizer("text_mcl", grid, {"landmarks": str(LANDMARKS), "amcl": AMCL_PARAMS},
                          np.random.default_rng(1))
    tm.localized = True
    estimate = _timed_update(benchmark, tm.amcl, scan, tm.on_scan)
    assert estimate is not None and len(tm.amcl.particles) == PARTICLES
    assert tm.last_front_wall is not None and abs(tm.last_front_wall[0] - 1.075) < 0.05  # the leaf 1.075 m ahead
    record("Text-MCL update between plates (front-wall fit + AMCL), 100 particles")


@pytest.mark.benchmark(group="text-mcl-100")
def test_text_mcl_reseed_at_a_plate(benchmark, record, corridor):
    grid, scan = corridor
    tm = create_localizer("text_mcl", grid, {"landmarks": str(LANDMARKS), "amcl": AMCL_PARAMS},
                          np.random.default_rng(1))
    tm.on_odometry(odometry(1.0, 0.0))
    tm.on_scan(dataclasses.replace(scan, header=Header(Time.from_seconds(1.0), scan.header.frame_id)))

    def setup():
        tm.visit = [(2.0, "505"), (2.5, "505"), (3.0, "504")]
        return (), {}

    benchmark.pedantic(tm._close_visit, setup=setup, rounds=200, iterations=1)
    assert tm.reseeds and tm.reseeds[-1][1] == "505" and len(tm.amcl.particles) == PARTICLES
    record("Text-MCL re-seeding at a read plate (vote + lookup + 100 particles)")
