"""The occupancy map handed to the stack: the scenario's own (`stack.map`, a nav2 map YAML)
or, without one, the map rasterised from the world as written (as mapped: `changes:` made
after mapping do not reach it; harness/scenario/changes.py)."""

from __future__ import annotations

from stack.maps import OccupancyGrid
from stack.maps.occupancy_grid import MapFormatError
from twin.map_export import floor_map

MAP_RESOLUTION = 0.05  # m per cell of the map exported from the world for the stack


def load_stack_map(path: str, field) -> OccupancyGrid:
    """The map file of `stack.map`; a missing or malformed one fails naming file and field
    (`field`: the file's harness.scenario.fields.Field)."""
    try:
        return OccupancyGrid.load(path)
    except (MapFormatError, OSError, ValueError) as err:
        field.fail(f"cannot use the map {path}: {err}")


def stack_grid(scenario, world, floor: int, laser_height: float) -> OccupancyGrid:
    """The map the run's stack gets (`world`: the world as mapped)."""
    if scenario.stack.map is not None:
        return OccupancyGrid.load(scenario.stack.map)
    return floor_map(world, floor, MAP_RESOLUTION, laser_height)


def _start_points(scenario):
    """(field path, x, y) of every start the stack must find on its map."""
    s = scenario.start
    if s.kind == "random":
        r = s.region
        for x in (r.x_min, r.x_max):
            for y in (r.y_min, r.y_max):
                yield "start.random", x, y
        return
    for i, p in enumerate(s.poses):
        yield ("start.pose" if s.kind == "pose" else f"start.named[{i}]"), p.x, p.y


def check_stack_maps(scenario) -> None:
    """Each stack's own map must cover every start on a free cell: a map in another frame,
    or of another building, is refused at load time, not scored as a localization failure."""
    stacks = [("stack", scenario.stack)] + [(f"{v.field_path}.stack", v.stack) for v in scenario.variants]
    for where, stack in stacks:
        if stack.map is None:
            continue
        grid = OccupancyGrid.load(stack.map)  # read once already by the loader: a bad file failed there
        for start, x, y in _start_points(scenario):
            cell = grid.world_to_cell([[x, y]])
            if not grid.contains(cell)[0]:
                problem = "outside its extent"
            elif not grid.is_free(cell)[0]:
                problem = "on a cell that is not free (occupied or unknown)"
            else:
                continue
            x0, y0 = grid.origin_xy
            raise scenario.error(
                f"{where}.map",
                f"the map {stack.map} ({grid.width} x {grid.height} cells of {grid.resolution:g} m, origin "
                f"({x0:g}, {y0:g}), so x {x0:g} to {x0 + grid.width * grid.resolution:g} m, y {y0:g} to "
                f"{y0 + grid.height * grid.resolution:g} m) does not cover the world's start ({start}, x={x:g} "
                f"y={y:g}): it is {problem}. A stack's map must be of this world, in the world's frame")
