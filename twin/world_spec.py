"""The world spec: a typed description of a building, loadable from YAML.

A world is a straight corridor with recessed doors in either wall (paper 001's building,
possibly several identical floors), a rectangular outline with interior walls and
furniture (paper 000's lab and corridor), or a nav2 occupancy map whose occupied cells
are the walls (a robot team's own map, twin/map_world.py); any of them can hold clutter.
Every number that shapes a world lives here or in `presets.py`, never inside the builder
or the map exporter. Every field, with its unit, default and bound: docs/worlds.md.

Coordinates: x, y in metres on each floor's plane, z up from that floor's surface.
In a corridor world the corridor runs along +x from x = 0 to x = length, its walls'
inner faces are at y = 0 and y = width, and each door is recessed into the wall on its
`side`, by default the corridor's `door_side` ("left" = the y = width wall, seen when
driving along +x). A map world's coordinates are its map's.

`load_world_spec` and `world_spec_from_dict` refuse impossible specs with a
`WorldSpecError` naming the offending field, e.g. "corridor.doors[3].position".

Bounds (a world sizes the simulator's bodies and the map the stack gets): every number is
finite; every length and coordinate is at most MAX_WORLD_EXTENT (1000 m) in magnitude; a
floor's map (its bounding box with the exporter's 0.5 m margin, at the runner's 0.05 m per
cell) is at most stack.maps.occupancy_grid.MAX_CELLS (25 M cells, i.e. 62 500 m^2); at
most MAX_FLOORS floors numbered 1 to MAX_FLOOR_NUMBER, MAX_DOORS doors, MAX_WALLS interior
walls, MAX_FURNITURE pieces of furniture, MAX_CLUTTER clutter objects and MAX_MAP_PLATES
plates of a map world (whose map has the bounds of twin/map_world.py).
"""

from __future__ import annotations

import itertools
import math
from dataclasses import MISSING, dataclass, fields, is_dataclass
from pathlib import Path
from typing import Any

import yaml

from stack.core.yaml_input import YamlInputError, load_yaml

MAX_WORLD_EXTENT = 1_000.0  # m: |any length or coordinate| (paper 001's corridor: 53.2 m)
MAX_FLOORS = 20  # floors of one world (paper 001: 3); each is built in the simulator
MAX_FLOOR_NUMBER = 99  # room numbers are three digits below floor ten, four from ten up
MAX_DOORS = 200  # doors of a corridor (paper 001: 10), each with a rendered plate
MAX_WALLS = 500  # interior walls (paper 000's lab: 4)
MAX_FURNITURE = 500  # pieces of furniture (paper 000's lab: 10)
MAX_CLUTTER = 500  # clutter objects
MAX_MAP_PLATES = 500  # plates of a map world
WALL_COLOUR = (0.85, 0.85, 0.82)  # off-white paint
SIDES = ("left", "right")  # corridor walls: left = y = width, seen driving along +x
HINGES = ("start", "end")
MAX_OPEN_DEG = 180.0
CHECK_RESOLUTION = 0.05  # m per cell at which a floor's map size is checked (the runner's map)
CHECK_MARGIN = 0.5  # m of unknown border the map exporter adds around the building (twin.map_export)


class WorldSpecError(ValueError):
    """An impossible or malformed world spec; the message names the field."""


@dataclass(frozen=True)
class PlateSpec:
    """A text plate on a door leaf (room number) or on the elevator door (floor sign)."""

    centre_height: float = 1.40  # plate centre above the floor [m]; a typical doorplate height
    width: float = 0.20
    height: float = 0.10
    offset: float = 0.0  # plate centre along the wall, from the opening's centre [m]


@dataclass(frozen=True)
class DoorSpec:
    position: float  # centre of the opening along the corridor (x) [m]
    width: float = 0.90
    depth: float = 0.15  # recess of the closed door behind the wall face (paper 001: 0.15 m)
    height: float = 2.05
    room: str | None = None  # two-digit room suffix; default: its index from 01
    has_plate: bool = True
    side: str | None = None  # left | right wall; None: the corridor's door_side
    open_deg: float = 0.0  # 0: closed in its recess; else the leaf swung this far into the corridor
    hinge: str = "start"  # start | end: the jamb (smaller | larger x) the leaf turns about
    leaf_in_map: bool = True  # an open leaf is in the exported map (false: mapped with the door closed)


@dataclass(frozen=True)
class ElevatorSpec:
    position: float
    width: float = 1.60
    depth: float = 0.30  # twice the door recess, so eq. 5 of paper 001 holds (w + 2 d_door)
    height: float = 2.10
    sign: PlateSpec = PlateSpec(centre_height=1.60, width=0.30, height=0.20)
    side: str | None = None  # left | right wall; None: the corridor's door_side


@dataclass(frozen=True)
class CorridorSpec:
    length: float
    width: float
    doors: tuple[DoorSpec, ...] = ()
    elevator: ElevatorSpec | None = None
    door_side: str = "left"
    plate: PlateSpec = PlateSpec()
    door_thickness: float = 0.04


@dataclass(frozen=True)
class WallSpec:
    """An interior wall from `start` to `end` (its centre line), full wall height."""

    start: tuple[float, float]
    end: tuple[float, float]
    thickness: float = 0.10


@dataclass(frozen=True)
class FurnitureSpec:
    """A solid box standing on the floor: cabinet, desk block, bookshelf, pillar."""

    centre: tuple[float, float]
    size: tuple[float, float]
    height: float
    yaw: float = 0.0  # radians; YAML takes yaw_deg


# Clutter kinds: default footprint (x, y) and height [m], each a common size (ours).
CLUTTER_KINDS: dict[str, tuple[tuple[float, float], float]] = {
    "box": ((0.50, 0.50), 0.50),    # a moving carton
    "bin": ((0.58, 0.73), 1.07),    # a 240 l wheelie bin (EN 840)
    "bench": ((1.50, 0.40), 0.45),  # a bench, modelled solid down to the floor
    "door": ((0.90, 0.04), 2.05),   # a free-standing door leaf (a corridor door's own leaf: doors[i].open_deg)
}


@dataclass(frozen=True)
class ClutterSpec:
    """A loose object on the floor, placed by position / yaw / size: seen by the lidar and the
    camera, and in the exported map unless `in_map` is false."""

    kind: str
    centre: tuple[float, float]
    size: tuple[float, float] | None = None  # None: the kind's default (CLUTTER_KINDS)
    height: float | None = None
    yaw: float = 0.0  # radians; YAML takes yaw_deg
    in_map: bool = True

    @property
    def dimensions(self) -> tuple[tuple[float, float], float]:
        size, height = CLUTTER_KINDS[self.kind]
        return (self.size or size), (self.height if self.height is not None else height)


@dataclass(frozen=True)
class MapPlateSpec:
    """A text plate on a map world's wall: where it is and the way its face points."""

    text: str
    x: float
    y: float
    yaw: float  # the direction its readable face points [rad]; YAML takes yaw_deg
    centre_height: float = 1.40
    width: float = 0.20
    height: float = 0.10


@dataclass(frozen=True)
class MapWorldSpec:
    """A building built from a nav2 occupancy map (map_server YAML + PGM / PNG): every
    occupied cell is a wall of the world's wall_height, the free cells are the floor."""

    file: str  # the map YAML; relative to the world spec file or scenario that names it
    plates: tuple[MapPlateSpec, ...] = ()


@dataclass(frozen=True)
class WorldSpec:
    name: str
    floors: tuple[int, ...] = (1,)
    floor_height: float = 3.50  # floor-to-floor distance when floors are stacked [m]
    wall_height: float = 2.60
    wall_thickness: float = 0.25
    corridor: CorridorSpec | None = None
    outline: tuple[float, float] | None = None  # inner size (x, y) of a rectangular building
    walls: tuple[WallSpec, ...] = ()
    furniture: tuple[FurnitureSpec, ...] = ()
    clutter: tuple[ClutterSpec, ...] = ()
    map: MapWorldSpec | None = None  # a building from an occupancy map, instead of corridor / outline
    wall_colour: tuple[float, float, float] = WALL_COLOUR  # RGB in [0, 1], what the camera sees

    def floor_z(self, floor: int) -> float:
        """Height of a floor's surface in the simulated world."""
        if floor not in self.floors:
            raise WorldSpecError(f"floor {floor} is not in this world; floors are {list(self.floors)}")
        return (floor - self.floors[0]) * self.floor_height

    def room_number(self, floor: int, door_index: int) -> str:
        """Paper 001: three digits below floor ten (first digit = floor), four from ten up."""
        door = self.corridor.doors[door_index]
        suffix = door.room if door.room is not None else f"{door_index + 1:02d}"
        return f"{floor}{suffix}"


def _number(value: Any, where: str, wanted: str = "a number") -> float:
    """A finite number of at most MAX_WORLD_EXTENT in magnitude."""
    if not isinstance(value, (int, float)) or isinstance(value, bool):
        raise WorldSpecError(f"field '{where}': must be {wanted}, got {_short(value)}")
    if not math.isfinite(value):
        raise WorldSpecError(f"field '{where}': must be {wanted} (finite), got {value!r}")
    if abs(value) > MAX_WORLD_EXTENT:
        raise WorldSpecError(f"field '{where}': must be {wanted} of at most {MAX_WORLD_EXTENT:g} m in magnitude "
                             f"(MAX_WORLD_EXTENT), got {value!r}")
    return value


def _short(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 80 else text[:80] + "..."


def _positive(value: float, where: str) -> None:
    if not _number(value, where, "a positive number") > 0:
        raise WorldSpecError(f"field '{where}': must be a positive number, got {value!r}")


def _non_negative(value: float, where: str) -> None:
    if not _number(value, where, "a number >= 0") >= 0:
        raise WorldSpecError(f"field '{where}': must be a number >= 0, got {value!r}")


def _pair(value: Any, where: str) -> None:
    if not isinstance(value, tuple) or len(value) != 2:
        raise WorldSpecError(f"field '{where}': expected two numbers [a, b], got {_short(value)}")
    _number(value[0], f"{where}[0]")
    _number(value[1], f"{where}[1]")


def _count(items: Any, where: str, most: int, name: str) -> None:
    if not isinstance(items, tuple):
        raise WorldSpecError(f"field '{where}': expected a list, got {_short(items)}")
    if len(items) > most:
        raise WorldSpecError(f"field '{where}': at most {most} ({name}), got {len(items)}")


def validate(spec: WorldSpec) -> WorldSpec:
    """Raise WorldSpecError naming the first impossible field; return the spec."""
    if not isinstance(spec.name, str) or not spec.name:
        raise WorldSpecError(f"field 'name': must be a non-empty text, got {_short(spec.name)}")
    if not isinstance(spec.floors, tuple) or not spec.floors:
        raise WorldSpecError("field 'floors': at least one floor is needed")
    if len(spec.floors) > MAX_FLOORS:
        raise WorldSpecError(f"field 'floors': at most {MAX_FLOORS} floors (MAX_FLOORS), got {len(spec.floors)}")
    for i, f in enumerate(spec.floors):
        if not isinstance(f, int) or isinstance(f, bool) or not 1 <= f <= MAX_FLOOR_NUMBER:
            raise WorldSpecError(f"field 'floors[{i}]': a floor number is an integer from 1 to {MAX_FLOOR_NUMBER} "
                                 f"(MAX_FLOOR_NUMBER), got {_short(f)}")
    if len(set(spec.floors)) != len(spec.floors) or list(spec.floors) != sorted(spec.floors):
        raise WorldSpecError(f"field 'floors': must be distinct and increasing, got {list(spec.floors)}")
    for name in ("floor_height", "wall_height", "wall_thickness"):
        _positive(getattr(spec, name), name)
    if spec.floor_height <= spec.wall_height:
        raise WorldSpecError(f"field 'floor_height': {spec.floor_height} m leaves no slab above walls of {spec.wall_height} m")
    kinds = [k for k in ("corridor", "outline", "map") if getattr(spec, k) is not None]
    if len(kinds) != 1:
        raise WorldSpecError("fields 'corridor' / 'outline' / 'map': give exactly one of them"
                             + (f", got {' and '.join(kinds)}" if kinds else ""))
    _validate_colour(spec.wall_colour, "wall_colour")
    if spec.outline is not None:
        if not isinstance(spec.outline, tuple) or len(spec.outline) != 2:
            raise WorldSpecError(f"field 'outline': expected [size_x, size_y], got {_short(spec.outline)}")
        _positive(spec.outline[0], "outline[0]")
        _positive(spec.outline[1], "outline[1]")
    if spec.corridor is not None:
        if not isinstance(spec.corridor, CorridorSpec):
            raise WorldSpecError(f"field 'corridor': expected a mapping, got {_short(spec.corridor)}")
        _validate_corridor(spec.corridor, spec)
    for name in ("walls", "furniture"):  # the corridor builder has no place for them: refuse, never ignore
        if spec.corridor is not None and getattr(spec, name):
            raise WorldSpecError(f"field '{name}': only an outline world has {name}; in a corridor world "
                                 "put objects in clutter")
    _count(spec.walls, "walls", MAX_WALLS, "MAX_WALLS")
    for i, w in enumerate(spec.walls):
        _positive(w.thickness, f"walls[{i}].thickness")
        _pair(w.start, f"walls[{i}].start")
        _pair(w.end, f"walls[{i}].end")
        if tuple(w.start) == tuple(w.end):
            raise WorldSpecError(f"field 'walls[{i}]': start and end are the same point")
    _count(spec.furniture, "furniture", MAX_FURNITURE, "MAX_FURNITURE")
    for i, fur in enumerate(spec.furniture):
        _pair(fur.centre, f"furniture[{i}].centre")
        _pair(fur.size, f"furniture[{i}].size")
        _positive(fur.size[0], f"furniture[{i}].size[0]")
        _positive(fur.size[1], f"furniture[{i}].size[1]")
        _positive(fur.height, f"furniture[{i}].height")
        _number(fur.yaw, f"furniture[{i}].yaw")
    _count(spec.clutter, "clutter", MAX_CLUTTER, "MAX_CLUTTER")
    for i, item in enumerate(spec.clutter):
        _validate_clutter(item, f"clutter[{i}]")
    if spec.map is not None:
        _validate_map_world(spec)
        return spec
    _check_map_size(spec)
    return spec


def _validate_colour(colour: Any, where: str) -> None:
    if not (isinstance(colour, tuple) and len(colour) == 3):
        raise WorldSpecError(f"field '{where}': expected [r, g, b] with each in [0, 1], got {_short(colour)}")
    for k, v in enumerate(colour):
        if not 0.0 <= _number(v, f"{where}[{k}]") <= 1.0:
            raise WorldSpecError(f"field '{where}[{k}]': a colour channel is in [0, 1], got {v!r}")


def _validate_clutter(item: ClutterSpec, where: str) -> None:
    if not isinstance(item.kind, str) or item.kind not in CLUTTER_KINDS:
        raise WorldSpecError(f"field '{where}.kind': one of {', '.join(CLUTTER_KINDS)}, got {_short(item.kind)}")
    _pair(item.centre, f"{where}.centre")
    if item.size is not None:
        _pair(item.size, f"{where}.size")
        _positive(item.size[0], f"{where}.size[0]")
        _positive(item.size[1], f"{where}.size[1]")
    if item.height is not None:
        _positive(item.height, f"{where}.height")
    _number(item.yaw, f"{where}.yaw")
    if not isinstance(item.in_map, bool):
        raise WorldSpecError(f"field '{where}.in_map': must be true or false, got {_short(item.in_map)}")


def _validate_map_world(spec: WorldSpec) -> None:
    """The map file must load (stack.maps.occupancy_grid's reader and bounds) and fit the
    world's bounds; a map world is one floor of walls, plus clutter and plates."""
    from twin.map_world import MapWorldError, map_cells

    m = spec.map
    if not isinstance(m, MapWorldSpec):
        raise WorldSpecError(f"field 'map': expected a mapping {{file, plates}} or a file name, got {_short(m)}")
    if not isinstance(m.file, str) or not m.file:
        raise WorldSpecError(f"field 'map.file': must be the map YAML's file name, got {_short(m.file)}")
    if len(spec.floors) != 1:
        raise WorldSpecError(f"field 'floors': a map world is one floor (one map), got {list(spec.floors)}")
    for name in ("walls", "furniture"):
        if getattr(spec, name):
            raise WorldSpecError(f"field '{name}': a map world's walls are its map's occupied cells; "
                                 "put objects in clutter")
    try:
        cells = map_cells(m.file)
    except MapWorldError as err:
        raise WorldSpecError(f"field 'map.file': {err}") from None
    _count(m.plates, "map.plates", MAX_MAP_PLATES, "MAX_MAP_PLATES")
    for i, plate in enumerate(m.plates):
        where = f"map.plates[{i}]"
        if not isinstance(plate.text, str) or not plate.text:
            raise WorldSpecError(f"field '{where}.text': must be a non-empty text (quote a number: '301'), "
                                 f"got {_short(plate.text)}")
        _number(plate.x, f"{where}.x")
        _number(plate.y, f"{where}.y")
        _number(plate.yaw, f"{where}.yaw")
        for name in ("centre_height", "width", "height"):
            _positive(getattr(plate, name), f"{where}.{name}")
        if plate.centre_height + plate.height / 2 > spec.wall_height:
            raise WorldSpecError(f"field '{where}.centre_height': the plate reaches above the walls "
                                 f"({spec.wall_height} m)")
        if not cells.wall_behind(plate.x, plate.y, plate.yaw):
            raise WorldSpecError(f"field '{where}': no wall behind the plate at x={plate.x:g} y={plate.y:g} "
                                 f"(no occupied map cell within {cells.PLATE_REACH_CELLS} cells behind its face)")


def _check_map_size(spec: WorldSpec) -> None:
    """A floor's map at CHECK_RESOLUTION must fit stack.maps.occupancy_grid.MAX_CELLS."""
    from stack.maps.occupancy_grid import MAX_CELLS
    from twin.geometry import floor_geometry

    b = floor_geometry(spec, spec.floors[0]).bounds  # every floor of a world has the same plan
    width, height = b.x1 - b.x0 + 2 * CHECK_MARGIN, b.y1 - b.y0 + 2 * CHECK_MARGIN
    cells = math.ceil(width / CHECK_RESOLUTION) * math.ceil(height / CHECK_RESOLUTION)
    if cells > MAX_CELLS:
        field = "outline" if spec.outline is not None else "corridor.length"
        raise WorldSpecError(
            f"field '{field}': a floor of {width:g} m x {height:g} m (walls and the map's {CHECK_MARGIN:g} m margin "
            f"included) is {cells / 1e6:.1f} M map cells at {CHECK_RESOLUTION:g} m; at most {MAX_CELLS / 1e6:g} M "
            f"(stack.maps.occupancy_grid.MAX_CELLS), i.e. {MAX_CELLS * CHECK_RESOLUTION ** 2:g} m^2")


def _validate_corridor(c: CorridorSpec, spec: WorldSpec) -> None:
    _positive(c.length, "corridor.length")
    _positive(c.width, "corridor.width")
    _positive(c.door_thickness, "corridor.door_thickness")
    if not isinstance(c.door_side, str) or c.door_side not in SIDES:
        raise WorldSpecError(f"field 'corridor.door_side': must be 'left' or 'right' (the default wall of the doors; "
                             f"a door on the other wall says so by its own side), got {_short(c.door_side)}")
    if not isinstance(c.plate, PlateSpec):
        raise WorldSpecError(f"field 'corridor.plate': expected a mapping, got {_short(c.plate)}")
    _validate_plate(c.plate, "corridor.plate")
    _count(c.doors, "corridor.doors", MAX_DOORS, "MAX_DOORS")
    openings: list[tuple[float, float, str]] = []
    for i, d in enumerate(c.doors):
        where = f"corridor.doors[{i}]"
        _number(d.position, f"{where}.position")
        for name in ("width", "depth", "height"):
            _positive(getattr(d, name), f"{where}.{name}")
        if not isinstance(d.has_plate, bool):
            raise WorldSpecError(f"field '{where}.has_plate': must be true or false, got {_short(d.has_plate)}")
        if d.height > spec.wall_height:
            raise WorldSpecError(f"field '{where}.height': {d.height} m is above the wall height {spec.wall_height} m")
        if d.room is not None and not (isinstance(d.room, str) and d.room.isdigit() and len(d.room) == 2):
            raise WorldSpecError(f"field '{where}.room': a two-digit room suffix such as '07', got {d.room!r}")
        if d.has_plate:
            _plate_on_opening(c.plate, d.width, d.height, "corridor.plate", where)
        _side(d.side, f"{where}.side")
        if not 0.0 <= _number(d.open_deg, f"{where}.open_deg") <= MAX_OPEN_DEG:
            raise WorldSpecError(f"field '{where}.open_deg': from 0 (closed) to {MAX_OPEN_DEG:g} deg, got {d.open_deg!r}")
        if d.hinge not in HINGES:
            raise WorldSpecError(f"field '{where}.hinge': one of {', '.join(HINGES)}, got {_short(d.hinge)}")
        if not isinstance(d.leaf_in_map, bool):
            raise WorldSpecError(f"field '{where}.leaf_in_map': must be true or false, got {_short(d.leaf_in_map)}")
        openings.append((d.position - d.width / 2, d.position + d.width / 2, where, d.side or c.door_side))
    if c.elevator is not None:
        e = c.elevator
        if not isinstance(e, ElevatorSpec):
            raise WorldSpecError(f"field 'corridor.elevator': expected a mapping, got {_short(e)}")
        _number(e.position, "corridor.elevator.position")
        if not isinstance(e.sign, PlateSpec):
            raise WorldSpecError(f"field 'corridor.elevator.sign': expected a mapping, got {_short(e.sign)}")
        for name in ("width", "depth", "height"):
            _positive(getattr(e, name), f"corridor.elevator.{name}")
        if e.height > spec.wall_height:
            raise WorldSpecError(f"field 'corridor.elevator.height': {e.height} m is above the wall height {spec.wall_height} m")
        _validate_plate(e.sign, "corridor.elevator.sign")
        _plate_on_opening(e.sign, e.width, e.height, "corridor.elevator.sign", "corridor.elevator")
        _side(e.side, "corridor.elevator.side")
        openings.append((e.position - e.width / 2, e.position + e.width / 2, "corridor.elevator", e.side or c.door_side))
    for lo, hi, where, _ in openings:
        if lo < 0 or hi > c.length:
            raise WorldSpecError(f"field '{where}.position': the opening [{lo:.3f}, {hi:.3f}] m runs past "
                                 f"the corridor ends [0, {c.length}] m")
    for side in SIDES:  # openings in the same wall must not overlap; across the corridor they may
        same = sorted(o[:3] for o in openings if o[3] == side)
        for (lo1, hi1, w1), (lo2, hi2, w2) in itertools.pairwise(same):
            if lo2 < hi1:
                raise WorldSpecError(f"field '{w2}.position': overlaps {w1} ([{lo1:.3f}, {hi1:.3f}] and "
                                     f"[{lo2:.3f}, {hi2:.3f}] m, both in the {side} wall)")


def _side(side: Any, where: str) -> None:
    if side is not None and side not in SIDES:
        raise WorldSpecError(f"field '{where}': 'left' or 'right' (default: corridor.door_side), got {_short(side)}")


def _validate_plate(p: PlateSpec, where: str) -> None:
    _number(p.offset, f"{where}.offset")
    _positive(p.width, f"{where}.width")
    _positive(p.height, f"{where}.height")
    _positive(p.centre_height, f"{where}.centre_height")


def _plate_on_opening(p: PlateSpec, opening_width: float, opening_height: float, plate_where: str, where: str) -> None:
    """A plate must sit wholly on its door leaf: not past its edges, not above its top."""
    if abs(p.offset) + p.width / 2 > opening_width / 2:
        culprit = "width" if p.width > opening_width else "offset"  # too wide at any offset?
        raise WorldSpecError(
            f"field '{plate_where}.{culprit}': the plate ({p.width} m wide at offset {p.offset} m) "
            f"runs off the door leaf of {where} ({opening_width} m wide)")
    if p.centre_height + p.height / 2 > opening_height or p.centre_height - p.height / 2 < 0:
        raise WorldSpecError(
            f"field '{plate_where}.centre_height': the plate ({p.height} m tall at {p.centre_height} m) "
            f"runs off the door leaf of {where} (0 to {opening_height} m)")


# --- YAML loading --------------------------------------------------------------------

def world_spec_from_dict(data: dict[str, Any], source: str = "<world spec>") -> WorldSpec:
    """Build and validate a WorldSpec from plain data (as parsed from YAML)."""
    try:
        spec = _build(WorldSpec, data, "")
    except WorldSpecError as err:
        raise WorldSpecError(f"{source}: {err}") from None
    try:
        return validate(spec)
    except WorldSpecError as err:
        raise WorldSpecError(f"{source}: {err}") from None


def load_world_spec(path: str | Path) -> WorldSpec:
    path = Path(path)
    try:
        data = load_yaml(path.read_text(encoding="utf-8"))  # bounded: no alias bomb (stack.core.params)
    except OSError as err:
        raise WorldSpecError(f"{path}: cannot read: {err.strerror}") from None
    except UnicodeDecodeError:
        raise WorldSpecError(f"{path}: not a text file (UTF-8 expected)") from None
    except YamlInputError as err:
        raise WorldSpecError(f"{path}" + (f":{err.line}" if err.line else "") + f": not a usable YAML file: {err}") \
            from None
    except yaml.YAMLError as err:
        raise WorldSpecError(f"{path}: not valid YAML: {err}") from None
    if not isinstance(data, dict):
        raise WorldSpecError(f"{path}: a world spec is a mapping of fields, got {type(data).__name__}")
    return world_spec_from_dict(map_file_relative_to(data, path.parent), str(path))


def map_file_relative_to(data: dict[str, Any], base: Path) -> dict[str, Any]:
    """The spec data with a relative `map` / `map.file` made relative to `base` (the
    directory of the file that names it); anything malformed is left for validation."""
    m = data.get("map")
    name = m if isinstance(m, str) else m.get("file") if isinstance(m, dict) else None
    if not isinstance(name, str) or not name or Path(name).is_absolute():
        return data
    resolved = str(base / name)
    return {**data, "map": resolved if isinstance(m, str) else {**m, "file": resolved}}


_NESTED = {
    ("WorldSpec", "corridor"): CorridorSpec,
    ("WorldSpec", "walls"): WallSpec,
    ("WorldSpec", "furniture"): FurnitureSpec,
    ("CorridorSpec", "doors"): DoorSpec,
    ("CorridorSpec", "elevator"): ElevatorSpec,
    ("CorridorSpec", "plate"): PlateSpec,
    ("ElevatorSpec", "sign"): PlateSpec,
    ("WorldSpec", "clutter"): ClutterSpec,
    ("WorldSpec", "map"): MapWorldSpec,
    ("MapWorldSpec", "plates"): MapPlateSpec,
}
_FLOAT_PAIRS = {"outline", "start", "end", "centre", "size"}
_LISTS = {"doors", "walls", "furniture", "clutter", "plates"}  # nested fields that are lists; the others are one mapping


def _build(cls: type, data: Any, prefix: str) -> Any:
    if not isinstance(data, dict):
        raise WorldSpecError(f"field '{prefix.removesuffix('.') or cls.__name__}': expected a mapping, "
                             f"got {_short(data)}")
    data = dict(data)
    bad = [k for k in data if not isinstance(k, str)]
    if bad:
        raise WorldSpecError(f"field '{prefix.removesuffix('.') or cls.__name__}': keys are names, got {_short(bad[0])}")
    if cls in (FurnitureSpec, ClutterSpec, MapPlateSpec) and "yaw_deg" in data:
        if "yaw" in data:
            raise WorldSpecError(f"field '{prefix}yaw_deg': give yaw_deg or yaw (radians), not both")
        data["yaw"] = math.radians(_number(data.pop("yaw_deg"), f"{prefix}yaw_deg"))
    known = {f.name: f for f in fields(cls)}
    unknown = sorted(set(data) - set(known))
    if unknown:
        raise WorldSpecError(f"field '{prefix}{unknown[0]}': unknown; allowed: {', '.join(sorted(known))}")
    kwargs = {}
    for name, value in data.items():
        where = f"{prefix}{name}"
        nested = _NESTED.get((cls.__name__, name))
        if nested is MapWorldSpec and isinstance(value, str):  # map: FILE is map: {file: FILE}
            value = {"file": value}
        if name == "wall_colour" and value is not None:
            if not (isinstance(value, (list, tuple)) and len(value) == 3):
                raise WorldSpecError(f"field '{where}': expected [r, g, b] with each in [0, 1], got {_short(value)}")
            kwargs[name] = tuple(_number(v, f"{where}[{k}]") for k, v in enumerate(value))
        elif nested is not None and value is not None:
            if name in _LISTS:
                if not isinstance(value, list):
                    raise WorldSpecError(f"field '{where}': expected a list of mappings, got {_short(value)}")
                kwargs[name] = tuple(_build(nested, v, f"{where}[{i}].") for i, v in enumerate(value))
            else:
                kwargs[name] = _build(nested, value, f"{where}.")
        elif name in _FLOAT_PAIRS and value is not None:
            if not (isinstance(value, (list, tuple)) and len(value) == 2
                    and all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in value)):
                raise WorldSpecError(f"field '{where}': expected two numbers [a, b], got {_short(value)}")
            kwargs[name] = (float(_number(value[0], f"{where}[0]")), float(_number(value[1], f"{where}[1]")))
        elif name == "floors":
            kwargs[name] = tuple(value) if isinstance(value, (list, tuple)) else (value,)
        elif known[name].type == "float":
            kwargs[name] = _number(value, where)
        else:
            kwargs[name] = value
    missing = [f.name for f in known.values()
               if f.default is MISSING and f.default_factory is MISSING and f.name not in kwargs]
    if missing:
        raise WorldSpecError(f"field '{prefix}{missing[0]}': required")
    return cls(**kwargs)


def spec_to_dict(spec: Any) -> Any:
    """Plain data for YAML output; the inverse of world_spec_from_dict."""
    if is_dataclass(spec):
        return {f.name: spec_to_dict(getattr(spec, f.name)) for f in fields(spec)}
    if isinstance(spec, tuple):
        return [spec_to_dict(v) for v in spec]
    return spec
