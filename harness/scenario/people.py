"""The scenario's `people:` field: walkers (twin/people.py) read from the file and checked
against the world at load time, so a path through a wall is refused with file:line:field
instead of being walked through.

    people:
      - {path: [[5.0, 0.35], [30.0, 0.35]], speed: 1.0, loop: true}     # scripted
      - {random: {count: 3, region: {x: [10, 40], y: [0.3, 0.45]}}, speed: 0.8, shape: cart}

Bounds: at most MAX_PEOPLE walkers in all, MAX_WAYPOINTS waypoints a path, speeds in
(0, MAX_WALKER_SPEED] m/s.
"""

from __future__ import annotations

import itertools

import numpy as np

from harness.scenario.fields import COORDINATE, Field
from twin.people import SHAPES, STOP_GAP, WALL_CLEARANCE, Walker, discs_free, leg_problem

PEOPLE_KEYS = ("path", "random", "speed", "loop", "shape", "floor")
RANDOM_KEYS = ("count", "region")
MAX_PEOPLE = 20  # walkers of one scenario (each is a body moved every physics step)
MAX_WAYPOINTS = 200  # waypoints of one path
MAX_WALKER_SPEED = 2.0  # m/s: brisk walking is 1.5 m/s; nobody runs in these corridors
DEFAULT_SPEED = 1.0  # m/s: a comfortable walking pace is 1.2 to 1.4 m/s; people in a building amble
REGION_CHECK_STEP = 0.05  # m between the points of a random region tried for a free place
REGION_POINTS_MAX = 20_000  # a larger region is tried on a coarser lattice


def parse_people(node: Field) -> tuple[list[Walker], dict[str, Field]]:
    """The walkers of `people:` and, by walker name, the field each came from."""
    walkers: list[Walker] = []
    where: dict[str, Field] = {}
    for item in ([] if node.is_null else node.sequence("a list of people, each {path: ...} or {random: ...}")):
        f = item.mapping(PEOPLE_KEYS, what=" with path (waypoints) or random (a random walk), and speed, loop, "
                                           "shape, floor")
        kinds = [k for k in ("path", "random") if k in f]
        if len(kinds) != 1:
            item.fail("give exactly one of path (a list of [x, y] waypoints) or random ({count, region}); got "
                      + (" and ".join(kinds) if kinds else "neither"))
        speed = f["speed"].number("positive") if "speed" in f else DEFAULT_SPEED
        if speed > MAX_WALKER_SPEED:
            f["speed"].fail(f"must be at most {MAX_WALKER_SPEED:g} m/s (MAX_WALKER_SPEED: people walk), got {speed:g}")
        shape = f["shape"].text(SHAPES) if "shape" in f else "person"
        floor = f["floor"].floor() if "floor" in f else None
        if "path" in f:
            path = _path(f["path"])
            walker = Walker(item.path, shape, speed, path, f["loop"].boolean() if "loop" in f else False, None, floor)
            walkers.append(walker)
            where[walker.name] = item
        else:
            if "loop" in f:
                f["loop"].fail("applies to a path; a random walk goes on to the end of the run")
            r = f["random"].mapping(RANDOM_KEYS, RANDOM_KEYS)
            count = r["count"].integer(1, "a positive integer", MAX_PEOPLE, "MAX_PEOPLE")
            region = r["region"].mapping(("x", "y"), ("x", "y"))
            (x0, x1), (y0, y1) = region["x"].pair("m", COORDINATE), region["y"].pair("m", COORDINATE)
            for k in range(count):
                walker = Walker(f"{item.path} #{k}", shape, speed, (), False, (x0, y0, x1, y1), floor)
                walkers.append(walker)
                where[walker.name] = item
        if len(walkers) > MAX_PEOPLE:
            item.fail(f"at most {MAX_PEOPLE} walkers in a scenario (MAX_PEOPLE), got {len(walkers)} so far")
    return walkers, where


def _path(node: Field) -> tuple[tuple[float, float], ...]:
    items = node.sequence("a list of [x, y] waypoints")
    if not 2 <= len(items) <= MAX_WAYPOINTS:
        node.fail(f"a path has 2 to {MAX_WAYPOINTS} waypoints (MAX_WAYPOINTS), got {len(items)}")
    out = []
    for item in items:
        xy = item.sequence("[x, y] in m")
        if len(xy) != 2:
            item.fail(f"a waypoint is [x, y] in m, got {item.describe()}")
        out.append((xy[0].number(bound=COORDINATE), xy[1].number(bound=COORDINATE)))
    return tuple(out)


def check_people(scenario, walkers: list[Walker], where: dict[str, Field]) -> None:
    """Refuse a walker the world cannot hold: on a floor it does not have, a path leg
    through a wall or off the floor, a path starting on the robot's start, a random
    region with no free place for it."""
    if not walkers:
        return
    from twin.geometry import floor_geometry
    from twin.urdf_frames import UrdfModel

    world = scenario.world.build()
    start_floor = scenario.world.floor or world.floors[0]
    profile, _ = scenario.robot.build()
    radius_robot, _ = UrdfModel(profile.urdf).footprint(profile.base_frame)
    geometries = {}
    for w in walkers:
        item = where[w.name]
        floor = w.floor if w.floor is not None else start_floor
        if floor not in world.floors:
            item.fail(f"floor {floor} is not in the world; its floors are {list(world.floors)}",
                      path=item.child("floor"))
        geometry = geometries.setdefault(floor, floor_geometry(world, floor))
        if w.path:
            legs = list(itertools.pairwise(w.path)) + ([(w.path[-1], w.path[0])] if w.loop else [])
            for i, (a, b) in enumerate(legs):
                hit = leg_problem(geometry, a, b, w.radius, w.height)
                if hit is not None:
                    leg = f"path[{i}] -> path[{(i + 1) % len(w.path)}]"
                    item.fail(f"the {w.shape} (radius {w.radius:.2f} m, {WALL_CLEARANCE:g} m clearance) on leg {leg} "
                              f"({a[0]:g}, {a[1]:g}) -> ({b[0]:g}, {b[1]:g}) touches a wall or leaves the free floor "
                              f"at x={hit[0]:.2f} y={hit[1]:.2f}; choose waypoints on the free floor",
                              path=f"{item.path}.path[{i}]")
            for name, x, y, f in _robot_starts(scenario):
                if (f or start_floor) == floor and np.hypot(w.path[0][0] - x, w.path[0][1] - y) \
                        < w.radius + radius_robot + STOP_GAP:
                    item.fail(f"the path starts at ({w.path[0][0]:g}, {w.path[0][1]:g}), on the robot's start "
                              f"{name} ({x:g}, {y:g}); start it at least {w.radius + radius_robot + STOP_GAP:.2f} m away",
                              path=f"{item.path}.path[0]")
        else:
            x0, y0, x1, y1 = w.region
            step = REGION_CHECK_STEP
            while ((x1 - x0) / step + 1) * ((y1 - y0) / step + 1) > REGION_POINTS_MAX:
                step *= 2  # a large region is checked on a coarser lattice
            xs, ys = np.arange(x0, x1 + 1e-9, step), np.arange(y0, y1 + 1e-9, step)
            grid = np.stack(np.meshgrid(xs, ys), axis=-1).reshape(-1, 2)
            if not discs_free(geometry, grid, w.radius + WALL_CLEARANCE, w.height).any():
                item.fail(f"region x [{x0:g}, {x1:g}] y [{y0:g}, {y1:g}] has no place for a {w.shape} (radius "
                          f"{w.radius:.2f} m, {WALL_CLEARANCE:g} m clearance) clear of the walls on floor {floor}",
                          path=f"{item.path}.random.region")


def _robot_starts(scenario):
    s = scenario.start
    return [(p.name, p.x, p.y, p.floor) for p in s.poses]
