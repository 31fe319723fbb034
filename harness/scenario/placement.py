"""Every pose a scenario puts the robot at must leave its footprint on free floor: the
start (or every point of a random start region), each kidnap target and each goto target.

Checked at load time against the world's geometry (the same boxes the simulator builds),
so a start inside a wall is refused with file:line:field instead of being pushed out by
the physics and scored as if nothing happened. The footprint is the circle that holds the
robot's collision shapes (twin.urdf_frames.UrdfModel.footprint).
"""

from __future__ import annotations

import math

import numpy as np

from harness.scenario.events import Kidnap
from harness.scenario.model import GotoStep, Scenario
from twin.geometry import Box, FloorGeometry, floor_geometry
from twin.urdf_frames import UrdfModel

REGION_STEP = 0.25  # m between the points checked over a random start region
REGION_POINTS_MAX = 400  # a larger region is checked on a coarser lattice
CLEARANCE = 0.01  # m: what the footprint must keep from a wall (the physics needs a gap)
RIM_POINTS = 16  # points of the footprint's circle that must lie on the free floor


def check_placements(scenario: Scenario) -> None:
    """Raise the scenario's ScenarioError for the first pose that puts the robot in a wall,
    on an obstacle or off the floor."""
    world = scenario.world.build()
    profile, _ = scenario.robot.build()
    radius, height = UrdfModel(profile.urdf).footprint(profile.base_frame)
    start_floor = scenario.world.floor or world.floors[0]
    floors: dict[int, FloorGeometry] = {}

    def check(field: str, x: float, y: float, floor: int | None) -> None:
        f = floor if floor is not None else start_floor
        if f not in floors:
            if f not in world.floors:
                return  # a floor the world does not have: the run reports it
            floors[f] = floor_geometry(world, f)
        problem = _placement_problem(floors[f], x, y, radius + CLEARANCE, height)
        if problem:
            raise scenario.error(field, f"the robot (footprint radius {radius:.3f} m) at x={x:.3f} y={y:.3f} "
                                 f"on floor {f} {problem}; choose a pose on the free floor")

    for path, x, y, floor in _poses(scenario):
        check(path, x, y, floor)


def _poses(scenario: Scenario):
    """(field path, x, y, floor) of every pose the scenario asks the robot to be at."""
    s = scenario.start
    if s.kind == "pose":
        p = s.poses[0]
        yield "start.pose", p.x, p.y, p.floor
    elif s.kind == "named":
        for i, p in enumerate(s.poses):
            yield f"start.named[{i}]", p.x, p.y, p.floor
    else:
        r = s.region
        for x, y in _lattice(r.x_min, r.x_max, r.y_min, r.y_max):
            yield "start.random", x, y, r.floor
    for i, event in enumerate(scenario.events):
        if isinstance(event, Kidnap):
            yield f"events[{i}].kidnap", event.x, event.y, event.floor
    scripts = [("script", scenario.script)] + [(f"{v.field_path}.script", v.script) for v in scenario.variants
                                               if v.script is not None]
    for prefix, script in scripts:
        for i, step in enumerate(script):
            if isinstance(step, GotoStep):
                yield f"{prefix}[{i}].goto", step.x, step.y, None


def _lattice(x0: float, x1: float, y0: float, y1: float):
    step = REGION_STEP
    while ((x1 - x0) / step + 1) * ((y1 - y0) / step + 1) > REGION_POINTS_MAX:
        step *= 2
    nx, ny = int((x1 - x0) / step) + 1, int((y1 - y0) / step) + 1
    for i in range(nx + 1):
        for j in range(ny + 1):
            yield min(x0 + i * step, x1), min(y0 + j * step, y1)


def _placement_problem(geometry: FloorGeometry, x: float, y: float, radius: float, height: float) -> str | None:
    angles = 2 * np.pi * np.arange(RIM_POINTS) / RIM_POINTS
    points = np.vstack([[x, y], np.column_stack([x + radius * np.cos(angles), y + radius * np.sin(angles)])])
    free = _rect_array(geometry.free)  # a map world has hundreds of rectangles: one numpy test for all
    inside = ((points[:, None, 0] >= free[:, 0]) & (points[:, None, 0] <= free[:, 2])
              & (points[:, None, 1] >= free[:, 1]) & (points[:, None, 1] <= free[:, 3]))
    if not inside.any(axis=1).all():
        return "is not on the free floor (outside the building, or in a wall)"
    for box in geometry.boxes:
        if box.kind != "slab" and _blocks(box, height) and _circle_hits_box(x, y, radius, box):
            return f"overlaps a {box.kind} at x={box.centre[0]:.2f} y={box.centre[1]:.2f}"
    return None


def _rect_array(rects) -> np.ndarray:
    return np.array([(r.x0, r.y0, r.x1, r.y1) for r in rects], dtype=float).reshape(-1, 4)


def _blocks(box: Box, height: float) -> bool:
    """A box the robot's body would run into: it reaches down below the robot's top."""
    return box.centre[2] - box.half_extents[2] < height and box.centre[2] + box.half_extents[2] > 0.0


def _circle_hits_box(x: float, y: float, radius: float, box: Box) -> bool:
    c, s = math.cos(box.yaw), math.sin(box.yaw)
    dx, dy = x - box.centre[0], y - box.centre[1]
    along, across = c * dx + s * dy, -s * dx + c * dy
    hx, hy = box.half_extents[0], box.half_extents[1]
    nearest = math.hypot(max(abs(along) - hx, 0.0), max(abs(across) - hy, 0.0))
    return nearest < radius
