"""A text-mapping run (paper 001, sec. 3.3): the Kobuki twin drives the corridor once with
paper 001's moving strategy, reads every doorplate, and builds the text landmark map
from known poses (the twin's truth stands in for the SLAM poses of a real mapping run).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from stack.text.doorplate_reader import DoorplateReader
from stack.text.landmark_map import TextLandmarkMap, front_range, front_wall
from stack.text.moving_strategy import MovingStrategy, StrategyParams
from twin.geometry import floor_geometry
from twin.random_streams import stream
from twin.robots import robot_profile, with_lidar
from twin.sim import Simulation
from twin.urdf_frames import UrdfModel
from twin.world_spec import WorldSpec

START_X = 1.0  # m from the corridor's west end, facing along it


@dataclass
class MappingResult:
    landmarks: TextLandmarkMap
    visits: int
    readings: list[list[str | None]]
    sim_time: float


def map_text(world: WorldSpec, floor: int | None = None, seed: int = 0, lidar_range: float = 8.0,
             time_limit: float = 600.0) -> MappingResult:
    if world.corridor is None:
        raise ValueError(f"world {world.name!r}: text mapping needs a corridor world")
    floor = world.floors[0] if floor is None else floor
    c = world.corridor
    profile = with_lidar(robot_profile("kobuki"), range_max=lidar_range)
    mount = UrdfModel(profile.urdf).fixed_transform(profile.lidar.frame_id)
    laser, laser_yaw = mount.t, math.atan2(mount.r[1, 0], mount.r[0, 0])
    depth = min([d.depth for d in c.doors] or [0.15])
    strategy = MovingStrategy(StrategyParams(corridor_width=c.width, door_depth=depth), stream(seed, "strategy"))
    reader = DoorplateReader()
    landmarks = TextLandmarkMap()
    readings: list[list[str | None]] = []
    visit: list[str | None] = []
    facing_pose = None
    last_scan = None
    command = (0.0, 0.0)
    try:
        with Simulation(world, profile, (START_X, c.width / 2, 0.0), floor=floor, seed=seed) as sim:
            while sim.time < time_limit:
                out = sim.step(*command)
                for odom in out.odometry:
                    strategy.on_odometry(odom)
                for scan in out.scans:
                    last_scan = scan
                    cmd = strategy.on_scan(scan)
                    command = (cmd.v, cmd.omega)
                    if cmd.capture:
                        image, _ = sim.capture_image()
                        visit.append(reader.read(image).text)
                        truth = sim.true_pose()
                        if len(visit) == 2:  # the middle capture faces the plate squarely
                            wall = front_wall(last_scan)  # the plate faces back along the wall's normal
                            facing = None if wall is None else truth.yaw + laser_yaw + wall[1] + math.pi
                            facing_pose = ((truth.x, truth.y, truth.yaw), front_range(last_scan), facing)
                        if len(visit) == len(strategy.p.capture_offsets_deg):
                            readings.append(visit)
                            pose, rng, facing = facing_pose
                            landmarks.add_visit(visit, pose, rng, laser_offset=(float(laser[0]), float(laser[1])),
                                                facing_yaw=facing)
                            visit = []
                if strategy.s.mode == "turn_around" and sim.true_pose().x > c.length / 2:
                    break  # reached the far end: every plate has been passed once
            sim_time = sim.time
    finally:
        reader.close()
    return MappingResult(landmarks, len(readings), readings, sim_time)


def compare(found: TextLandmarkMap, world: WorldSpec, floor: int) -> dict[str, float | None]:
    """Distance of each plate of the world's floor to the mapped landmark of the same text
    (None when it was not found)."""
    out = {}
    for t in floor_geometry(world, floor).texts:
        lm = found.get(t.text)
        out[t.text] = None if lm is None else math.hypot(lm.x - t.centre[0], lm.y - t.centre[1])
    return out
