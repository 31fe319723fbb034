"""The simulated lidars against paper 001's corridor geometry, REP 117, and scan timing.

Distances are measured by the twin's lidar in PyBullet; the expected values come from
paper 001 (corridor 1.85 m wide, doors recessed 0.15 m, eqs. 3 to 5) and from the
noise model of the RPLIDAR A2 profile.
"""

import math

import numpy as np
import pytest

from twin.presets import preset
from twin.robots import robot_profile
from twin.sim import Simulation

W_CORRIDOR = 1.85  # paper 001
D_DOOR = 0.15  # paper 001
SETTLE_STEPS = 30


def settled_scan(world, robot, start, seed=0):
    with Simulation(world, robot, start, seed=seed) as sim:
        scans = []
        for _ in range(SETTLE_STEPS):
            scans += sim.step(0.0, 0.0).scans
        while len(scans) < 2:
            scans += sim.step(0.0, 0.0).scans
        return scans[-1], sim.true_pose()


def beam(scan, degrees):
    i = int(round((math.radians(degrees) - scan.angle_min) / scan.angle_increment))
    # the message's angles are float32 (sensor_msgs/LaserScan): exact to ~1e-6 rad, beams are 4e-3 apart
    assert abs(scan.angle_min + i * scan.angle_increment - math.radians(degrees)) < 1e-5
    return float(scan.ranges[i])


@pytest.fixture(scope="module")
def corridor():
    return preset("paper001_corridor")


@pytest.fixture(scope="module")
def kobuki():
    return robot_profile("kobuki")


def test_side_beams_read_half_the_corridor_between_doors(corridor, kobuki):
    # x = 5.575 is midway between the first two doors (3.00 and 8.15 m).
    scan, pose = settled_scan(corridor, kobuki, (5.575, W_CORRIDOR / 2, 0.0))
    sigma = float(kobuki.lidar.noise_sigma(W_CORRIDOR / 2))
    left, right = beam(scan, 90.0), beam(scan, -90.0)
    # the truth is the laser's distance to each wall: the robot settles within a fraction of a mm
    assert abs(left - (W_CORRIDOR - pose.y)) < 3 * sigma + 1e-4
    assert abs(right - pose.y) < 3 * sigma + 1e-4
    assert abs(left - W_CORRIDOR / 2) < 3 * sigma + 5e-4
    assert abs(right - W_CORRIDOR / 2) < 3 * sigma + 5e-4


@pytest.mark.parametrize("door_x", [3.00, 8.15, 49.35])
def test_door_area_test_of_paper001_eq4(corridor, kobuki, door_x):
    scan, _ = settled_scan(corridor, kobuki, (door_x, W_CORRIDOR / 2, 0.0))
    total = beam(scan, 90.0) + beam(scan, -90.0)
    assert abs(total - (W_CORRIDOR + D_DOOR)) < 0.02


def test_elevator_area_test_of_paper001_eq5(corridor, kobuki):
    elevator_x = corridor.corridor.elevator.position
    scan, _ = settled_scan(corridor, kobuki, (elevator_x, W_CORRIDOR / 2, 0.0))
    total = beam(scan, 90.0) + beam(scan, -90.0)
    assert abs(total - (W_CORRIDOR + 2 * D_DOOR)) < 0.02
    # and no door reading: the elevator is told apart from a door by eq. 5's threshold
    assert abs(total - (W_CORRIDOR + D_DOOR)) > D_DOOR / 4


def test_laserscan_fields_and_rep117(corridor, kobuki):
    scan, _ = settled_scan(corridor, kobuki, (5.575, W_CORRIDOR / 2, 0.0))
    assert len(scan.ranges) == 800
    assert scan.angle_increment == pytest.approx(math.radians(0.45))
    assert scan.angle_max == pytest.approx(scan.angle_min + 799 * scan.angle_increment)
    assert scan.scan_time == pytest.approx(0.1)
    assert scan.time_increment == pytest.approx(0.1 / 800)
    assert scan.header.frame_id == "laser_link"
    assert (scan.range_min, scan.range_max) == pytest.approx((0.15, 12.0))  # float32 fields
    # Straight down the corridor (47 m of it ahead) there is no return within 12 m: +inf.
    assert beam(scan, 0.0) == math.inf
    finite = np.isfinite(scan.ranges)
    assert finite.sum() > 300
    assert np.all((scan.ranges[finite] >= scan.range_min) & (scan.ranges[finite] <= scan.range_max))
    assert not np.isnan(scan.ranges).any()
    assert np.all(scan.intensities[~finite] == 0) and np.all(scan.intensities[finite] > 0)


def test_kara_sick_scan_covers_the_front_half(kobuki):
    lab = preset("paper000_lab")
    kara = robot_profile("kara")
    scan, pose = settled_scan(lab, kara, (5.0, 1.25, 0.0))
    assert len(scan.ranges) == 361
    assert scan.angle_min == pytest.approx(-math.pi / 2)
    assert scan.angle_max == pytest.approx(math.pi / 2)
    assert scan.range_max == 4.0
    # Facing +x in the 2.5 m corridor of the lab at y = 1.25: the side beams see the walls
    # (the south wall face at y = 0 and the lab wall's face at y = 2.45).
    sigma, bias = kara.lidar.noise_sigma(1.0), kara.lidar.systematic_error
    assert abs(beam(scan, -90.0) - pose.y) < 3 * sigma + bias + 1e-3
    assert abs(beam(scan, 90.0) - (2.45 - pose.y)) < 3 * sigma + bias + 1e-3


def test_each_beam_is_cast_at_its_own_moment(corridor, kobuki):
    """Driving at the end wall: the beam straight ahead is measured half a revolution after
    the beam straight behind, and reads the distance at that later moment."""
    world = corridor
    end_wall = world.corridor.length
    with Simulation(world, kobuki, (end_wall - 6.0, W_CORRIDOR / 2, 0.0), seed=3) as sim:
        truth = []  # (time, x)
        scans = []
        for _ in range(300):
            out = sim.step(0.6, 0.0)
            truth.append((sim.time, sim.true_pose().x))
            scans += out.scans
        times, xs = np.array(truth).T
        checked = 0
        for scan in scans[-10:]:
            t0 = scan.header.stamp.to_seconds()
            i_ahead = int(round((0.0 - scan.angle_min) / scan.angle_increment))
            t_ahead = t0 + i_ahead * scan.time_increment
            if t_ahead > times[-1]:
                continue
            expected = end_wall - np.interp(t_ahead, times, xs)
            at_scan_start = end_wall - np.interp(t0, times, xs)
            sigma = float(kobuki.lidar.noise_sigma(expected))
            assert abs(scan.ranges[i_ahead] - expected) < 3 * sigma + 2e-3
            # the robot moved ~3 cm during those 50 ms: an all-at-once scan would show it
            assert abs(at_scan_start - expected) > 0.02
            checked += 1
        assert checked >= 5


def test_dropout_gives_no_return(corridor):
    from dataclasses import replace
    kobuki = robot_profile("kobuki")
    lossy = replace(kobuki, lidar=replace(kobuki.lidar, dropout_prob=0.3))
    scan, _ = settled_scan(corridor, lossy, (5.575, W_CORRIDOR / 2, 0.0))
    clean, _ = settled_scan(corridor, kobuki, (5.575, W_CORRIDOR / 2, 0.0))
    lost = np.isinf(scan.ranges) & np.isfinite(clean.ranges)
    share = lost.sum() / np.isfinite(clean.ranges).sum()
    assert 0.2 < share < 0.4
