"""Changes made to the world after it was mapped (`changes:` in a scenario file).

The stack keeps what was mapped: the occupancy map rasterised from the world as written
(or the scenario's own `stack.map`) and the text landmark file it names. The twin
simulates the world with the changes applied, so a scenario can test a localizer against
a map that is no longer true (plates swapped or taken down after mapping).

The world spec gives every floor the same doors with the floor as the room number's
prefix (twin/world_spec.py `room_number`), so a plate change applies to that door on
every floor: swapping 504 and 506 on a world of floors 5 and 6 swaps 604 and 606 too.

A door opened or closed, or an object moved, after mapping changes the simulated world
only: the map still shows the door as it was mapped (its `leaf_in_map`) and the object
where it stood.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import ClassVar

import math

from yaml.nodes import MappingNode, ScalarNode, SequenceNode

from twin.world_spec import MAX_OPEN_DEG, WorldSpec, WorldSpecError, validate

NOT_YET: dict[str, str] = {}  # kinds the loader knows but the world cannot take yet, with the reason


class ChangeError(ValueError):
    """A change the world cannot take; the message says why (the caller names the field)."""


def parse_room(f) -> str:
    """A room number as a plate shows it: 504 or '504' (a file field, harness.scenario.fields.Field)."""
    v = f.value() if isinstance(f.node, ScalarNode) else None
    if isinstance(v, int) and not isinstance(v, bool) and v >= 0:
        return str(v)
    if isinstance(v, str) and v.strip():
        return v.strip()
    f.fail(f"must be a room number as its plate shows it (504), got {f.describe()}")


def door_of(world: WorldSpec, room: str) -> tuple[int, int]:
    """(floor, door index) of the door whose plate shows `room`."""
    corridor = world.corridor
    if corridor is None:
        raise ChangeError(f"the world {world.name!r} has no corridor with doorplates")
    for floor in world.floors:
        for i, door in enumerate(corridor.doors):
            if door.has_plate and world.room_number(floor, i) == room:
                return floor, i
    shown = [world.room_number(f, i) for f in world.floors for i, d in enumerate(corridor.doors) if d.has_plate]
    raise ChangeError(f"no door shows plate {room!r}; the world's plates are {', '.join(shown) or 'none'}")


def _change_door(world: WorldSpec, room: str, **fields) -> WorldSpec:
    """The world with the door that shows plate `room` changed by `fields` (DoorSpec's)."""
    _, i = door_of(world, room)
    return _with_doors(world, {i: replace(world.corridor.doors[i], **fields)})


def _suffix(world: WorldSpec, index: int) -> str:
    door = world.corridor.doors[index]
    return door.room if door.room is not None else f"{index + 1:02d}"


def _with_doors(world: WorldSpec, doors: dict) -> WorldSpec:
    """The world with some of its corridor's doors replaced (index -> DoorSpec), validated."""
    new = tuple(doors.get(i, d) for i, d in enumerate(world.corridor.doors))
    try:
        return validate(replace(world, corridor=replace(world.corridor, doors=new)))
    except WorldSpecError as err:
        raise ChangeError(f"the changed world is impossible: {err}") from None


@dataclass(frozen=True)
class SwapPlates:
    """The plates of two doors on one floor trade places (files: swap_plates: [504, 506])."""

    kind: ClassVar[str] = "swap_plates"
    rooms: tuple[str, str]

    @classmethod
    def parse(cls, body) -> SwapPlates:
        items = body.sequence("a pair of room numbers like [504, 506]") if isinstance(body.node, SequenceNode) \
            else None
        if items is None or len(items) != 2:
            body.fail(f"must be a pair of room numbers like [504, 506], got {body.describe()}")
        return cls((parse_room(items[0]), parse_room(items[1])))

    def apply(self, world: WorldSpec) -> WorldSpec:
        a, b = self.rooms
        if a == b:
            raise ChangeError(f"swaps plate {a!r} with itself; name two different plates")
        (floor_a, i), (floor_b, j) = door_of(world, a), door_of(world, b)
        if floor_a != floor_b:
            raise ChangeError(f"plates {a!r} (floor {floor_a}) and {b!r} (floor {floor_b}) are on different "
                              "floors; a swap moves plates between doors of one floor")
        doors = world.corridor.doors
        return _with_doors(world, {i: replace(doors[i], room=_suffix(world, j)),
                                   j: replace(doors[j], room=_suffix(world, i))})

    def describe(self) -> str:
        return f"plates {self.rooms[0]} and {self.rooms[1]} swapped"


@dataclass(frozen=True)
class RemovePlate:
    """A door's plate is taken down (files: remove_plate: 508)."""

    kind: ClassVar[str] = "remove_plate"
    room: str

    @classmethod
    def parse(cls, body) -> RemovePlate:
        return cls(parse_room(body))

    def apply(self, world: WorldSpec) -> WorldSpec:
        return _change_door(world, self.room, has_plate=False)

    def describe(self) -> str:
        return f"plate {self.room} removed"


OPEN_DEG = 90.0  # an opened door stands at right angles to its wall unless the change says how far


@dataclass(frozen=True)
class OpenDoor:
    """A door is opened (files: open_door: 504, or open_door: {room: 504, open_deg: 175}):
    its leaf swings into the corridor about its hinge, its plate with it."""

    kind: ClassVar[str] = "open_door"
    room: str
    open_deg: float = OPEN_DEG

    @classmethod
    def parse(cls, body) -> OpenDoor:
        if not isinstance(body.node, MappingNode):
            return cls(parse_room(body))
        f = body.mapping(("room", "open_deg"), required=("room",))
        deg = f["open_deg"].number() if "open_deg" in f else OPEN_DEG
        if not 0.0 < deg <= MAX_OPEN_DEG:
            f["open_deg"].fail(f"must be above 0 and at most {MAX_OPEN_DEG:g} deg (close_door closes it), got {deg:g}")
        return cls(parse_room(f["room"]), deg)

    def apply(self, world: WorldSpec) -> WorldSpec:
        return _change_door(world, self.room, open_deg=self.open_deg)

    def describe(self) -> str:
        return f"door {self.room} opened to {self.open_deg:g} deg"


@dataclass(frozen=True)
class CloseDoor:
    """A door is closed (files: close_door: 504)."""

    kind: ClassVar[str] = "close_door"
    room: str

    @classmethod
    def parse(cls, body) -> CloseDoor:
        return cls(parse_room(body))

    def apply(self, world: WorldSpec) -> WorldSpec:
        _, i = door_of(world, self.room)
        if world.corridor.doors[i].open_deg == 0:
            raise ChangeError(f"door {self.room} is closed already")
        return _change_door(world, self.room, open_deg=0.0)

    def describe(self) -> str:
        return f"door {self.room} closed"


@dataclass(frozen=True)
class MoveClutter:
    """An object of the world's `clutter` list is moved (files: move_clutter: {index: 0,
    centre: [x, y], yaw_deg: 90}; yaw kept when not given)."""

    kind: ClassVar[str] = "move_clutter"
    index: int
    centre: tuple[float, float]
    yaw: float | None = None

    @classmethod
    def parse(cls, body) -> MoveClutter:
        f = body.mapping(("index", "centre", "yaw_deg"), required=("index", "centre"))
        items = f["centre"].sequence("[x, y] in m")
        if len(items) != 2:
            f["centre"].fail(f"must be [x, y] in m, got {f['centre'].describe()}")
        yaw = math.radians(f["yaw_deg"].number()) if "yaw_deg" in f else None
        return cls(f["index"].integer(0, "an index into the world's clutter list"),
                   (items[0].number(), items[1].number()), yaw)

    def apply(self, world: WorldSpec) -> WorldSpec:
        if self.index >= len(world.clutter):
            raise ChangeError(f"index {self.index}: the world has {len(world.clutter)} clutter object(s)")
        clutter = list(world.clutter)
        item = clutter[self.index]
        clutter[self.index] = replace(item, centre=self.centre, yaw=item.yaw if self.yaw is None else self.yaw)
        try:
            return validate(replace(world, clutter=tuple(clutter)))
        except WorldSpecError as err:
            raise ChangeError(f"the changed world is impossible: {err}") from None

    def describe(self) -> str:
        return f"clutter[{self.index}] moved to ({self.centre[0]:g}, {self.centre[1]:g})"


Change = SwapPlates | RemovePlate | OpenDoor | CloseDoor | MoveClutter
CHANGE_KINDS: dict[str, type] = {c.kind: c for c in (SwapPlates, RemovePlate, OpenDoor, CloseDoor, MoveClutter)}


def apply_changes(world: WorldSpec, changes) -> WorldSpec:
    """The world after `changes`, in order. Raises ChangeError with the failing change's
    index (`changes[i].kind: why`)."""
    for i, change in enumerate(changes):
        try:
            world = change.apply(world)
        except ChangeError as err:
            raise ChangeError(f"changes[{i}].{change.kind}: {err}") from None
    return world


def check_changes(scenario) -> None:
    """Raise the scenario's ScenarioError, at the change's line, when the world cannot take it."""
    world = scenario.world.build()
    for i, change in enumerate(scenario.changes):
        try:
            world = change.apply(world)
        except ChangeError as err:
            raise scenario.error(f"changes[{i}].{change.kind}", str(err)) from None
    for i, event in enumerate(scenario.events):  # a door event needs a closed door of the simulated world
        if event.kind == "door_open":
            where = f"events[{i}].door_open.room"
            try:
                _, index = door_of(world, event.room)
            except ChangeError as err:
                raise scenario.error(where, str(err)) from None
            if world.corridor.doors[index].open_deg != 0:
                raise scenario.error(where, f"door {event.room} is open in the world as simulated; door_open "
                                            "swings a closed door (use changes: open_door for a door open all run)")
