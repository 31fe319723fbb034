"""The world spec: a typed description of a building, loadable from YAML.

A world is either a straight corridor with a row of recessed doors (paper 001's
building, possibly several identical floors) or a rectangular outline with interior
walls and furniture (paper 000's lab and corridor). Every number that shapes a world
lives here or in `presets.py`, never inside the builder or the map exporter.

Coordinates: x, y in metres on each floor's plane, z up from that floor's surface.
In a corridor world the corridor runs along +x from x = 0 to x = length, its walls'
inner faces are at y = 0 and y = width, and doors are recessed into the wall on
`door_side` ("left" = the y = width wall, seen when driving along +x).

`load_world_spec` and `world_spec_from_dict` refuse impossible specs with a
`WorldSpecError` naming the offending field, e.g. "corridor.doors[3].position".
"""

from __future__ import annotations

import itertools
import math
from dataclasses import MISSING, dataclass, fields, is_dataclass
from pathlib import Path
from typing import Any

import yaml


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


@dataclass(frozen=True)
class ElevatorSpec:
    position: float
    width: float = 1.60
    depth: float = 0.30  # twice the door recess, so eq. 5 of paper 001 holds (w + 2 d_door)
    height: float = 2.10
    sign: PlateSpec = PlateSpec(centre_height=1.60, width=0.30, height=0.20)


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


def _positive(value: float, where: str) -> None:
    if not isinstance(value, (int, float)) or isinstance(value, bool) or not value > 0:
        raise WorldSpecError(f"field '{where}': must be a positive number, got {value!r}")


def _non_negative(value: float, where: str) -> None:
    if not isinstance(value, (int, float)) or isinstance(value, bool) or not value >= 0:
        raise WorldSpecError(f"field '{where}': must be a number >= 0, got {value!r}")


def validate(spec: WorldSpec) -> WorldSpec:
    """Raise WorldSpecError naming the first impossible field; return the spec."""
    if not spec.floors:
        raise WorldSpecError("field 'floors': at least one floor is needed")
    for i, f in enumerate(spec.floors):
        if not isinstance(f, int) or isinstance(f, bool) or f < 1:
            raise WorldSpecError(f"field 'floors[{i}]': a floor number is an integer >= 1, got {f!r}")
    if len(set(spec.floors)) != len(spec.floors) or list(spec.floors) != sorted(spec.floors):
        raise WorldSpecError(f"field 'floors': must be distinct and increasing, got {list(spec.floors)}")
    for name in ("floor_height", "wall_height", "wall_thickness"):
        _positive(getattr(spec, name), name)
    if spec.floor_height <= spec.wall_height:
        raise WorldSpecError(f"field 'floor_height': {spec.floor_height} m leaves no slab above walls of {spec.wall_height} m")
    if (spec.corridor is None) == (spec.outline is None):
        raise WorldSpecError("fields 'corridor' / 'outline': give exactly one of them")
    if spec.outline is not None:
        if len(spec.outline) != 2:
            raise WorldSpecError(f"field 'outline': expected [size_x, size_y], got {spec.outline!r}")
        _positive(spec.outline[0], "outline[0]")
        _positive(spec.outline[1], "outline[1]")
    if spec.corridor is not None:
        _validate_corridor(spec.corridor, spec)
    for i, w in enumerate(spec.walls):
        _positive(w.thickness, f"walls[{i}].thickness")
        if tuple(w.start) == tuple(w.end):
            raise WorldSpecError(f"field 'walls[{i}]': start and end are the same point")
    for i, fur in enumerate(spec.furniture):
        _positive(fur.size[0], f"furniture[{i}].size[0]")
        _positive(fur.size[1], f"furniture[{i}].size[1]")
        _positive(fur.height, f"furniture[{i}].height")
    return spec


def _validate_corridor(c: CorridorSpec, spec: WorldSpec) -> None:
    _positive(c.length, "corridor.length")
    _positive(c.width, "corridor.width")
    _positive(c.door_thickness, "corridor.door_thickness")
    if c.door_side not in ("left", "right"):
        raise WorldSpecError(f"field 'corridor.door_side': must be 'left' or 'right', got {c.door_side!r}")
    _validate_plate(c.plate, "corridor.plate")
    openings: list[tuple[float, float, str]] = []
    for i, d in enumerate(c.doors):
        where = f"corridor.doors[{i}]"
        for name in ("width", "depth", "height"):
            _positive(getattr(d, name), f"{where}.{name}")
        if d.height > spec.wall_height:
            raise WorldSpecError(f"field '{where}.height': {d.height} m is above the wall height {spec.wall_height} m")
        if d.room is not None and not (isinstance(d.room, str) and d.room.isdigit() and len(d.room) == 2):
            raise WorldSpecError(f"field '{where}.room': a two-digit room suffix such as '07', got {d.room!r}")
        if d.has_plate:
            _plate_on_opening(c.plate, d.width, d.height, "corridor.plate", where)
        openings.append((d.position - d.width / 2, d.position + d.width / 2, where))
    if c.elevator is not None:
        e = c.elevator
        for name in ("width", "depth", "height"):
            _positive(getattr(e, name), f"corridor.elevator.{name}")
        if e.height > spec.wall_height:
            raise WorldSpecError(f"field 'corridor.elevator.height': {e.height} m is above the wall height {spec.wall_height} m")
        _validate_plate(e.sign, "corridor.elevator.sign")
        _plate_on_opening(e.sign, e.width, e.height, "corridor.elevator.sign", "corridor.elevator")
        openings.append((e.position - e.width / 2, e.position + e.width / 2, "corridor.elevator"))
    for lo, hi, where in openings:
        if lo < 0 or hi > c.length:
            raise WorldSpecError(f"field '{where}.position': the opening [{lo:.3f}, {hi:.3f}] m runs past "
                                 f"the corridor ends [0, {c.length}] m")
    openings.sort()
    for (lo1, hi1, w1), (lo2, hi2, w2) in itertools.pairwise(openings):
        if lo2 < hi1:
            raise WorldSpecError(f"field '{w2}.position': overlaps {w1} ([{lo1:.3f}, {hi1:.3f}] and [{lo2:.3f}, {hi2:.3f}] m)")


def _validate_plate(p: PlateSpec, where: str) -> None:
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
        data = yaml.safe_load(path.read_text())
    except OSError as err:
        raise WorldSpecError(f"{path}: cannot read: {err.strerror}") from None
    except yaml.YAMLError as err:
        raise WorldSpecError(f"{path}: not valid YAML: {err}") from None
    if not isinstance(data, dict):
        raise WorldSpecError(f"{path}: a world spec is a mapping of fields, got {type(data).__name__}")
    return world_spec_from_dict(data, str(path))


_NESTED = {
    ("WorldSpec", "corridor"): CorridorSpec,
    ("WorldSpec", "walls"): WallSpec,
    ("WorldSpec", "furniture"): FurnitureSpec,
    ("CorridorSpec", "doors"): DoorSpec,
    ("CorridorSpec", "elevator"): ElevatorSpec,
    ("CorridorSpec", "plate"): PlateSpec,
    ("ElevatorSpec", "sign"): PlateSpec,
}
_FLOAT_PAIRS = {"outline", "start", "end", "centre", "size"}


def _build(cls: type, data: Any, prefix: str) -> Any:
    if not isinstance(data, dict):
        raise WorldSpecError(f"field '{prefix or cls.__name__}': expected a mapping, got {data!r}")
    data = dict(data)
    if cls is FurnitureSpec and "yaw_deg" in data:
        data["yaw"] = math.radians(float(data.pop("yaw_deg")))
    known = {f.name: f for f in fields(cls)}
    unknown = sorted(set(data) - set(known))
    if unknown:
        raise WorldSpecError(f"field '{prefix}{unknown[0]}': unknown; allowed: {', '.join(sorted(known))}")
    kwargs = {}
    for name, value in data.items():
        where = f"{prefix}{name}"
        nested = _NESTED.get((cls.__name__, name))
        if nested is not None and value is not None:
            if isinstance(value, list):
                kwargs[name] = tuple(_build(nested, v, f"{where}[{i}].") for i, v in enumerate(value))
            else:
                kwargs[name] = _build(nested, value, f"{where}.")
        elif name in _FLOAT_PAIRS and value is not None:
            if not (isinstance(value, (list, tuple)) and len(value) == 2
                    and all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in value)):
                raise WorldSpecError(f"field '{where}': expected two numbers [a, b], got {value!r}")
            kwargs[name] = (float(value[0]), float(value[1]))
        elif name == "floors":
            kwargs[name] = tuple(value) if isinstance(value, (list, tuple)) else (value,)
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
