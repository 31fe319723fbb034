"""Issue 12 part 4: people and carts walking the twin's floor (twin/people.py). They move
deterministically per seed, the lidar and the camera see them, the stack's map does not,
they never cross a wall, they wait for the robot, and a bad `people:` entry is refused with
file:line:field."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from harness.scenario.loader import ScenarioError, load_scenario
from harness.scenario.runner import run_scenario
from stack.maps import cast_rays
from twin.geometry import floor_geometry
from twin.people import CART_SIZE, PERSON_RADIUS, STOP_GAP, WALL_CLEARANCE, Walker, discs_free
from twin.presets import preset
from twin.robots import robot_profile
from twin.sim import Simulation

CORRIDOR = preset("paper001_corridor")
KOBUKI = robot_profile("kobuki")
START = (1.0, 0.925, 0.0)

SCENARIO = """\
name: people
world: {{preset: paper001_corridor}}
robot: {{name: kobuki}}
stack: {{method: dead_reckoning}}
start:
  pose: {{x: 1.0, y: 0.925, yaw_deg: 0}}
  initial_pose_known: true
script:
  - wait: {{duration: 1.0}}
people:
{people}
expect:
  run:
    - {{metric: final_position_error, "<=": 0.10, unit: m, source: "goal"}}
"""


def write(tmp_path: Path, people: str) -> Path:
    path = tmp_path / "people.yaml"
    path.write_text(SCENARIO.format(people=people))
    return path


def walk(walkers, seed: int, steps: int) -> list[list[tuple]]:
    with Simulation(CORRIDOR, KOBUKI, START, seed=seed, people=walkers) as sim:
        out = []
        for _ in range(steps):
            sim.step(0.0, 0.0)
            out.append(sim.people.poses())
        return out


def test_random_walkers_are_deterministic_per_seed_and_never_cross_a_wall():
    # the whole corridor, door recesses included: the walkers must find the walls themselves
    crowd = tuple(Walker(f"people[0] #{k}", speed=1.5, region=(0.0, 0.0, 53.2, 2.0)) for k in range(3)) \
        + (Walker("people[1]", shape="cart", speed=1.0, region=(0.0, 0.0, 20.0, 2.0)),)
    a, b, other = walk(crowd, 7, 1500), walk(crowd, 7, 1500), walk(crowd, 8, 1500)
    assert a == b
    assert a[-1] != other[-1]
    geometry = floor_geometry(CORRIDOR, CORRIDOR.floors[0])
    for k, walker in enumerate(crowd):
        xy = np.array([poses[k][:2] for poses in a])
        assert np.hypot(*(xy[-1] - xy[0])) > 1.0  # it walked
        # every pose on the free floor, its whole disc clear of the walls (less than the clearance kept)
        assert discs_free(geometry, xy, walker.radius + WALL_CLEARANCE / 2, walker.height).all()


def test_a_person_is_seen_by_lidar_and_camera_and_is_not_in_the_stacks_map(tmp_path):
    path = write(tmp_path, "  - {path: [[3.0, 0.925], [4.0, 0.925]], speed: 0.5}")
    scenario = load_scenario(path)
    result = run_scenario(scenario, seed=0)
    grid = result.grid  # the map the stack was given
    assert not grid.is_occupied(grid.world_to_cell(np.array([3.0, 0.925])))
    with Simulation(CORRIDOR, KOBUKI, START, people=scenario.people) as sim:
        scans = []
        while not scans:
            scans = sim.step(0.0, 0.0).scans
        shot = sim.capture_image()
        laser_x = sim._laser_pose[0][0]
    scan = scans[0]
    ahead = int(round((0.0 - scan.angle_min) / scan.angle_increment))
    seen = float(scan.ranges[ahead])
    mapped = float(cast_rays(grid, np.array([[laser_x, START[1], 0.0]]), np.array([0.0]), 8.0)[0, 0])
    # the front beam stops at the person's near side; the map has nothing there, up to the
    # lidar's 8 m (the corridor runs on to x = 53.2 m)
    assert seen == pytest.approx(3.0 - PERSON_RADIUS - laser_x, abs=0.05)
    assert mapped > 6.0
    rgb = shot[0].data
    h, w, _ = rgb.shape
    centre = rgb[h // 2 - 20:h // 2 + 20, w // 2 - 20:w // 2 + 20].astype(int)
    assert (centre[..., 0] > centre[..., 2] + 60).mean() > 0.9  # the person's red, not the building's greys


def test_a_person_meeting_the_robot_waits_and_never_pushes_into_it():
    toward = (Walker("people[0]", speed=1.2, path=((4.0, 0.925), (0.0, 0.925))),)
    with Simulation(CORRIDOR, KOBUKI, START, people=toward) as sim:
        gaps = []
        for _ in range(500):
            sim.step(0.0, 0.0)
            x, y, _, _ = sim.people.poses()[0]
            gaps.append(math.hypot(x - START[0], y - START[1]))
            assert sim.bumper_contact() is None
    keep = PERSON_RADIUS + sim._robot_radius + STOP_GAP
    step = toward[0].speed * sim.dt
    assert keep - 0.005 < gaps[-1] < keep + step + 0.005  # stopped a step short of the robot's footprint + gap
    assert gaps[-1] == gaps[-200]  # and waits there


@pytest.mark.parametrize("people, field, fragment", [
    ("  - {path: [[3.0, 0.925], [3.0, 5.0]]}", "people[0].path[0]", "touches a wall or leaves the free floor"),
    ("  - {path: [[3.0, 0.925], [8.0, 0.925]], speed: 5}", "people[0].speed", "at most 2 m/s"),
    ("  - {random: {count: 21, region: {x: [2, 9], y: [0.3, 1.5]}}}", "people[0].random.count", "at most 20"),
    ("  - {random: {count: 2, region: {x: [2, 9], y: [2.5, 3.0]}}}", "people[0].random.region", "no place"),
    ("  - {path: [[1.2, 0.925], [8.0, 0.925]]}", "people[0].path[0]", "on the robot's start"),
    ("  - {path: [[3.0, 0.925], [8.0, 0.925]], shape: horse}", "people[0].shape", "person, cart"),
    ("  - {path: [[3.0, 0.925], [8.0, 0.925]], floor: 7}", "people[0].floor", "not in the world"),
    ("  - {random: {count: 1, region: {x: [2, 9], y: [0.3, 1.5]}}, loop: true}", "people[0].loop", "applies to a path"),
    ("  - {path: [[3.0, 0.925]]}", "people[0].path", "2 to 200 waypoints"),
    ("  - {walk: [[3.0, 0.925], [8.0, 0.925]]}", "people[0].walk", "unknown key"),
])
def test_a_bad_people_entry_is_refused_with_file_line_field(tmp_path, people, field, fragment):
    path = write(tmp_path, people)
    with pytest.raises(ScenarioError) as err:
        load_scenario(path)
    assert err.value.field == field, str(err.value)
    assert err.value.line == 11, str(err.value)  # the entry's line in the file
    assert str(err.value).startswith(f"{path}:11: field '{field}'") and fragment in str(err.value), str(err.value)


def test_a_cart_beside_the_robot_does_not_swing_its_corners_into_it():
    # a cart side by side with the robot, 0.03 m from its footprint, whose path turns away
    # from the robot there: turning on the spot would put its corners through the robot
    hall = preset("paper000_corridor")  # 25 m x 7 m: room for a cart's 1.1 m circle
    side = 3.5 + 0.178 + CART_SIZE[1] / 2 + 0.03
    cart = (Walker("people[0]", shape="cart", speed=0.5, path=((6.0, side), (6.05, side), (6.05, 6.0))),)
    with Simulation(hall, KOBUKI, (3.0, 3.5, 0.0), people=cart) as sim:
        sim.kidnap(6.0, 3.5, 0.0)  # put down beside the cart (a path may not start on the robot)
        for _ in range(300):
            sim.step(0.0, 0.0)
            assert sim.bumper_contact() is None
        x, y, heading, _ = sim.people.poses()[0]
    assert (x, y, heading) == pytest.approx((6.05, side, 0.0))  # it waits, square to the robot


def test_random_walkers_with_no_room_left_are_a_scenario_error_not_a_traceback(tmp_path):
    # 20 people in a 1 m x 0.2 m strip fit one by one at load time, not all together at run time
    path = write(tmp_path, "  - {random: {count: 20, region: {x: [5.0, 6.0], y: [0.8, 1.0]}}}")
    with pytest.raises(ScenarioError) as err:
        run_scenario(load_scenario(path), seed=0)
    assert err.value.field == "people[0].random.region" and err.value.line == 11, str(err.value)
    assert "no free place" in str(err.value)
