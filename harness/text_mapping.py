"""A text-mapping run (paper 001, sec. 3.3): the Kobuki twin drives a corridor once with
paper 001's moving strategy, reads every doorplate, and builds the text landmark map
from known poses (the twin's truth stands in for the SLAM poses of a real mapping run).

Any world: a spec world or a map world (whose plates are its `map.plates`; a map world
without plates has no text landmarks). A building of several floors is mapped floor by
floor into one map (`map_text_floors`), and per-floor files merge into one (`merge_files`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

from stack.text.doorplate_reader import DoorplateReader
from stack.text.landmark_map import TextLandmark, TextLandmarkMap, front_range, front_wall
from stack.text.moving_strategy import MovingStrategy, StrategyParams
from twin.geometry import floor_geometry
from twin.random_streams import stream
from twin.robots import robot_profile, with_lidar
from twin.sim import Simulation
from twin.urdf_frames import UrdfModel
from twin.world_spec import WorldSpec

START_X = 1.0  # m from a corridor world's west end, facing along it
MIN_RUN = 2.0  # m of odometry before a corridor end ends the run (the end ahead, not the one behind)


class TextMappingError(ValueError):
    """A text-mapping run that cannot be made as asked; the message says why."""


@dataclass
class MappingResult:
    landmarks: TextLandmarkMap
    visits: int
    readings: list[list[str | None]]
    sim_time: float
    floors: tuple[int, ...] = ()
    gave_up: str | None = None  # the moving strategy's reason, when it stopped before a corridor end


def default_start(world: WorldSpec) -> tuple[float, float, float]:
    """Where a run starts when not told: a corridor world's west end, on its centre line."""
    if world.corridor is None:
        raise TextMappingError(f"world {world.name!r} is not a corridor world: give the start pose (x, y, yaw) "
                               "of a run along the corridor whose plates are to be mapped")
    return START_X, world.corridor.width / 2, 0.0


def strategy_params(world: WorldSpec) -> StrategyParams:
    """A corridor world's width and door depth are given to the strategy, as paper 001 ran it
    (eqs. 3 to 5 with the building's 1.85 m and 0.15 m); in any other world it measures them."""
    c = world.corridor
    if c is None:
        return StrategyParams()
    return StrategyParams(corridor_width=c.width, door_depth=min([d.depth for d in c.doors] or [0.15]))


def map_text(world: WorldSpec, floor: int | None = None, seed: int = 0, lidar_range: float = 8.0,
             time_limit: float = 600.0, start: tuple[float, float, float] | None = None) -> MappingResult:
    """One run along one floor's corridor, from `start` (default: default_start) until the
    moving strategy reaches the corridor's far end (strategy_params: outside a corridor world
    the strategy measures the corridor and its doors with the laser, so any world can be mapped)."""
    floor = world.floors[0] if floor is None else floor
    world.floor_z(floor)
    start = default_start(world) if start is None else start
    profile = with_lidar(robot_profile("kobuki"), range_max=lidar_range)
    mount = UrdfModel(profile.urdf).fixed_transform(profile.lidar.frame_id)
    laser, laser_yaw = mount.t, math.atan2(mount.r[1, 0], mount.r[0, 0])
    strategy = MovingStrategy(strategy_params(world), stream(seed, "strategy"))
    reader = DoorplateReader()
    landmarks = TextLandmarkMap()
    readings: list[list[str | None]] = []
    visit: list[str | None] = []
    facing_pose = None
    last_scan = None
    command = (0.0, 0.0)
    try:
        with Simulation(world, profile, start, floor=floor, seed=seed) as sim:
            while sim.time < time_limit and strategy.gave_up is None:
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
                if strategy.s.mode == "turn_around" and strategy.travelled > MIN_RUN:
                    break  # reached the far end: every plate has been passed once
            sim_time = sim.time
    finally:
        reader.close()
    return MappingResult(landmarks, len(readings), readings, sim_time, (floor,), strategy.gave_up)


def map_text_floors(world: WorldSpec, floors: tuple[int, ...] | None = None, seed: int = 0,
                    start: tuple[float, float, float] | None = None, **kwargs) -> MappingResult:
    """One run per floor (each from the same start on its own floor), merged into one map."""
    floors = tuple(world.floors) if floors is None else tuple(floors)
    runs = [map_text(world, f, seed=seed, start=start, **kwargs) for f in floors]
    merged = merge([(f"floor {f}", r.landmarks) for f, r in zip(floors, runs, strict=True)])
    gave_up = "; ".join(f"floor {f}: {r.gave_up}" for f, r in zip(floors, runs, strict=True) if r.gave_up) or None
    return MappingResult(merged, sum(r.visits for r in runs), [v for r in runs for v in r.readings],
                         sum(r.sim_time for r in runs), floors, gave_up)


def merge(maps: list[tuple[str, TextLandmarkMap]]) -> TextLandmarkMap:
    """One landmark map from several (per-floor files, runs): each text once."""
    out: dict[str, TextLandmark] = {}
    where: dict[str, str] = {}
    for name, lm_map in maps:
        for text, lm in lm_map.landmarks.items():
            if text in out:
                raise TextMappingError(f"{name}: text {text!r} is also in {where[text]}; a landmark map holds each "
                                       "text once (map each floor once, or drop the duplicate)")
            out[text], where[text] = lm, name
    return TextLandmarkMap(list(out.values()))


def merge_files(paths: list[Path]) -> TextLandmarkMap:
    """Merge landmark files (stack.text.landmark_map's format); LandmarkMapError names a bad file."""
    return merge([(str(p), TextLandmarkMap.load(p)) for p in paths])


def map_floor_of(lm_map: TextLandmarkMap) -> int | None:
    """The file's map_floor: the one floor of its landmarks, None when they span several."""
    floors = {lm.floor for lm in lm_map.landmarks.values()}
    return floors.pop() if len(floors) == 1 else None


def compare(found: TextLandmarkMap, world: WorldSpec, floors: tuple[int, ...] | int) -> dict[str, float | None]:
    """Distance of each plate of the world's floors to the mapped landmark of the same text
    (None when it was not found)."""
    out = {}
    for floor in (floors,) if isinstance(floors, int) else floors:
        for t in floor_geometry(world, floor).texts:
            lm = found.get(t.text)
            out[t.text] = None if lm is None else math.hypot(lm.x - t.centre[0], lm.y - t.centre[1])
    return out
