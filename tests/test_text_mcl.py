"""Text-MCL's decisions (paper 001 Algorithm 2): re-seed on an agreed reading of a mapped
plate; ignore readings that disagree, name no room, or name a room not in the map."""

import math
from pathlib import Path

import numpy as np
import pytest

from stack.localizer import StackConfigError, create_localizer
from stack.maps import OccupancyGrid
from stack.msgs import Header, LaserScan, Odometry, Pose, PoseWithCovariance, Time, TwistWithCovariance
from twin.geometry import floor_geometry
from twin.map_export import rasterise
from twin.presets import preset

LANDMARKS = Path(__file__).resolve().parents[1] / "scenarios" / "maps" / "paper001_text_landmarks.yaml"
KOBUKI_AMCL = LANDMARKS.parents[1] / "params" / "nav2_amcl_kobuki.yaml"  # what the scenarios run


@pytest.fixture(scope="module")
def grid():
    return rasterise(floor_geometry(preset("paper001_corridor"), 5))


def make(grid, **params):
    return create_localizer("text_mcl", grid, {"landmarks": str(LANDMARKS), **params}, np.random.default_rng(0))


def scan(t, front=1.07, turned_deg=0.0):
    """A door leaf `front` m ahead, the robot turned `turned_deg` from facing it square on."""
    n = 800
    angles = -math.pi + 2 * math.pi / n * np.arange(n)
    foot = -math.radians(turned_deg)  # where the wall's normal points, in the laser frame
    c = np.cos(angles - foot)
    ranges = np.where((np.abs(angles) < math.radians(20)) & (c > 0.5), front / np.maximum(c, 1e-9), np.inf)
    ranges = ranges.astype(np.float32)
    return LaserScan(Header(Time.from_seconds(t), "laser_link"), -math.pi, math.pi - 2 * math.pi / n, 2 * math.pi / n,
                     0.1 / n, 0.1, 0.15, 8.0, ranges)


def odom(t):
    return Odometry(Header(Time.from_seconds(t), "odom"), "base_footprint", PoseWithCovariance(Pose()),
                    TwistWithCovariance())


def visit(tm, texts, t0=10.0, turned_deg=0.0):
    tm.on_odometry(odom(t0))
    tm.on_scan(scan(t0, turned_deg=turned_deg))
    for k, text in enumerate(texts):
        tm.visit.append((t0 + 0.5 * k, text))
    tm._close_visit()


def test_an_agreed_reading_reseeds_at_its_door_and_floor(grid):
    tm = make(grid)
    tm.initialize(None)
    tm.on_odometry(odom(1.0))
    assert tm.on_scan(scan(1.0)).hypotheses == 0  # not localized before a plate
    assert tm.on_scan(scan(1.1)) is None  # standing still: no iteration (AMCL's update_min_d / _a)
    visit(tm, ["607", "607", "601"])
    assert tm.localized and tm.floor == 6 and tm.reseeds[-1][1] == "607"
    xy = tm.amcl.particles[:, :2]
    assert len(xy) == 100
    door = tm.landmarks.get("607")
    assert abs(np.average(xy[:, 0], weights=tm.amcl.weights) - door.x) < 0.1
    assert abs(np.average(xy[:, 1], weights=tm.amcl.weights) - (door.y - 1.07)) < 0.1


@pytest.mark.parametrize("texts, why", [(["507", "501", "502"], "no agreement"), (["999", "999", "999"], "not in the"),
                                        ([None, None, None], "no agreement")])
def test_bad_readings_are_ignored_and_amcl_carries_on(grid, texts, why):
    tm = make(grid)
    tm.initialize(PoseWithCovariance(Pose.from_xyyaw(10.0, 0.925, 0.0), np.diag([0.01, 0.01, 0, 0, 0, 0.01]).ravel()))
    before = tm.amcl.particles.copy()
    visit(tm, texts)
    assert why in tm.ignored[-1][1] and not tm.reseeds
    assert np.array_equal(tm.amcl.particles, before)  # no jump, no wrong floor
    assert tm.floor is None


def test_configuration_errors_name_the_parameter(grid, tmp_path):
    with pytest.raises(StackConfigError, match="landmarks: required"):
        create_localizer("text_mcl", grid, {}, np.random.default_rng(0))
    with pytest.raises(StackConfigError, match="stack.params.landmarks"):
        make(grid, landmarks=str(tmp_path / "missing.yaml"))
    with pytest.raises(StackConfigError, match="stack.params.partcles"):
        make(grid, partcles=100)


@pytest.mark.parametrize("turned_deg", [-3.0, 0.0, 3.0])
def test_seeded_headings_follow_the_laser_measured_angle_to_the_wall(grid, turned_deg):
    tm = make(grid)
    tm.initialize(None)
    visit(tm, ["505", "505", "505"], turned_deg=turned_deg)
    door = tm.landmarks.get("505")
    facing = door.yaw + math.pi
    yaw = tm.amcl.particles[:, 2]
    mean_turn = math.degrees(math.atan2(np.mean(np.sin(yaw - facing)), np.mean(np.cos(yaw - facing))))
    assert abs(mean_turn - turned_deg) < 0.3
    assert np.degrees(np.ptp(np.unwrap(yaw))) <= 2 * tm.seeding.measured_heading_spread_deg + 1e-6


def raycast_scan(grid, pose, t):
    """A noise-free 800-beam, 8 m scan from `pose` on the map."""
    from stack.maps import cast_rays
    n = 800
    angles = -math.pi + 2 * math.pi / n * np.arange(n)
    ranges = cast_rays(grid, np.array([pose]), angles, 8.0)[0].astype(np.float32)
    return LaserScan(Header(Time.from_seconds(t), "laser_link"), -math.pi, math.pi - 2 * math.pi / n, 2 * math.pi / n,
                     0.0, 0.1, 0.15, 8.0, ranges)


@pytest.mark.parametrize("candidates", [0, 5000])
def test_seeding_weighs_candidates_by_the_scan_at_the_plate(grid, candidates):
    """The laser pins y and heading far harder than x along the corridor; a denser, laser-
    weighed proposal keeps the 100 particles near the true x (paper as written: candidates 0)."""
    truth = (23.6 + 0.03, 0.93, math.radians(91.0))  # in front of door 505, 3 cm past its centre
    errors = []
    for seed in range(5):
        tm = create_localizer("text_mcl", grid, {"landmarks": str(LANDMARKS), "laser_candidates": candidates,
                                                 "amcl": {"params_file": str(KOBUKI_AMCL)}},
                              np.random.default_rng(seed))
        tm.initialize(None)
        tm.on_odometry(odom(1.0))
        tm.on_scan(raycast_scan(grid, truth, 1.0))
        for k in range(3):
            tm.visit.append((2.0 + 0.5 * k, "505"))
        tm._close_visit()
        a = tm.amcl
        x = np.average(a.particles[:, 0], weights=a.weights)
        errors.append(abs(x - truth[0]))
        assert len(a.particles) == 100
    if candidates:
        assert max(errors) <= 0.03, errors  # the goal: well inside paper 001's 0.05 m
    else:
        assert max(errors) <= 0.20, errors  # the ellipse's Gaussian alone: its sigma along is 0.20 m
