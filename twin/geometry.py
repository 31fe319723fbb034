"""A world spec turned into geometry: static boxes, text regions and the free floor area.

The PyBullet builder and the map exporter both draw from `floor_geometry`, so the map a
localizer gets is rasterised from exactly the solids the simulated lidar hits.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

from twin.world_spec import WALL_COLOUR, CorridorSpec, WorldSpec

SLAB_THICKNESS = 0.20  # floor slab under each floor; ceiling of the floor below [m]
PLATE_STANDOFF = 0.002  # plates float 2 mm proud of their door so the renderer shows them

WALL_RGBA = (*WALL_COLOUR, 1.0)  # the default wall_colour
DOOR_RGBA = (0.55, 0.36, 0.20, 1.0)
ELEVATOR_RGBA = (0.70, 0.72, 0.75, 1.0)
FURNITURE_RGBA = (0.45, 0.50, 0.60, 1.0)
SLAB_RGBA = (0.60, 0.60, 0.58, 1.0)
CLUTTER_RGBA = {"box": (0.66, 0.52, 0.34, 1.0), "bin": (0.20, 0.35, 0.25, 1.0), "bench": (0.50, 0.38, 0.26, 1.0),
                "door": DOOR_RGBA}


@dataclass(frozen=True)
class Box:
    """A static solid: centre (x, y, z) on its floor's frame, half extents, yaw about z."""

    centre: tuple[float, float, float]
    half_extents: tuple[float, float, float]
    yaw: float = 0.0
    kind: str = "wall"  # wall | door | elevator | furniture | clutter | slab
    rgba: tuple[float, float, float, float] = WALL_RGBA
    in_map: bool = True  # rasterised into the exported map (clutter and open leaves may say no)
    door: int | None = None  # a corridor door's leaf: that door's index (a door event swings it)

    def corners_xy(self) -> list[tuple[float, float]]:
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        hx, hy = self.half_extents[0], self.half_extents[1]
        return [(self.centre[0] + c * dx - s * dy, self.centre[1] + s * dx + c * dy)
                for dx, dy in ((-hx, -hy), (hx, -hy), (hx, hy), (-hx, hy))]

    def spans_height(self, z: float) -> bool:
        return self.centre[2] - self.half_extents[2] <= z <= self.centre[2] + self.half_extents[2]


@dataclass(frozen=True)
class TextRegion:
    """A doorplate or a floor sign. `centre` is the plate's centre (z above its floor);
    `facing_yaw` is the direction its readable face points (into the corridor)."""

    text: str
    floor: int
    kind: str  # door | elevator
    centre: tuple[float, float, float]
    facing_yaw: float
    size: tuple[float, float]  # width, height [m]
    big: bool = False


@dataclass(frozen=True)
class Rect:
    """Axis-aligned free floor area: x0 <= x <= x1, y0 <= y <= y1."""

    x0: float
    y0: float
    x1: float
    y1: float


@dataclass(frozen=True)
class FloorGeometry:
    boxes: tuple[Box, ...]
    free: tuple[Rect, ...]
    texts: tuple[TextRegion, ...]
    bounds: Rect  # everything built on the floor, walls included


def _box_between(x0: float, y0: float, x1: float, y1: float, z0: float, z1: float, kind: str, rgba) -> Box:
    return Box(centre=((x0 + x1) / 2, (y0 + y1) / 2, (z0 + z1) / 2),
               half_extents=(abs(x1 - x0) / 2, abs(y1 - y0) / 2, abs(z1 - z0) / 2), kind=kind, rgba=rgba)


def floor_geometry(spec: WorldSpec, floor: int) -> FloorGeometry:
    spec.floor_z(floor)  # refuses a floor the world does not have
    if spec.corridor is not None:
        return _corridor_geometry(spec, spec.corridor, floor)
    if spec.map is not None:
        return _map_geometry(spec, floor)
    return _outline_geometry(spec)


def _corridor_geometry(spec: WorldSpec, c: CorridorSpec, floor: int) -> FloorGeometry:
    """Both walls along +x, each with its openings (doors and elevator on their own side),
    the end walls closing them; the default door side is built first, as one door wall
    always was."""
    t, h, wall = spec.wall_thickness, spec.wall_height, wall_rgba(spec)
    openings: dict[str, list] = {"left": [], "right": []}
    for i, d in enumerate(c.doors):
        openings[d.side or c.door_side].append((d.position, d.width, d.depth, d.height, "door", i))
    if c.elevator is not None:
        e = c.elevator
        openings[e.side or c.door_side].append((e.position, e.width, e.depth, e.height, "elevator", -1))
    sides = [c.door_side] + [s for s in ("left", "right") if s != c.door_side]
    segmented = [s for s in sides if s == c.door_side or openings[s]]

    def back(side: str) -> float:  # wall thickness behind its face: deep enough for every recess
        if side not in segmented:
            return t
        return max(t, max([o[2] for o in openings[side]], default=0.0) + c.door_thickness)

    outer = {"left": c.width + back("left"), "right": -back("right")}
    boxes: list[Box] = []
    free: list[Rect] = [Rect(0.0, 0.0, c.length, c.width)]
    texts: list[TextRegion] = []
    for side in sides:
        if side not in segmented:  # a plain wall, running past both ends
            face = 0.0 if side == "right" else c.width
            boxes.append(_box_between(-t, face, c.length + t, outer[side], 0, h, "wall", wall))
    for x_end in (-t / 2, c.length + t / 2):  # end walls, closing both wall lines
        boxes.append(_box_between(x_end - t / 2, outer["right"], x_end + t / 2, outer["left"], 0, h, "wall", wall))
    for side in segmented:
        _door_wall(spec, c, floor, side, sorted(openings[side]), back(side), boxes, free, texts)
    bounds = Rect(-t, outer["right"], c.length + t, outer["left"])
    boxes.extend(_clutter(spec))
    boxes.extend(_slabs(spec, bounds))
    return FloorGeometry(tuple(boxes), tuple(free), tuple(texts), bounds)


def _door_wall(spec: WorldSpec, c: CorridorSpec, floor: int, side: str, openings: list, back: float,
               boxes: list[Box], free: list[Rect], texts: list[TextRegion]) -> None:
    """One wall with its openings: wall between them, a lintel above each, the leaf in its
    recess (or swung open into the corridor), the plate on the leaf."""
    h, wall = spec.wall_height, wall_rgba(spec)
    door_sign = 1.0 if side == "left" else -1.0
    wall_face = c.width if door_sign > 0 else 0.0  # inner face of this wall
    facing = -door_sign * math.pi / 2  # plates face across the corridor

    def across(depth: float) -> float:
        return wall_face + door_sign * depth  # y at `depth` behind the wall's face

    x = 0.0
    for pos, width, depth, height, kind, index in openings:
        lo, hi = pos - width / 2, pos + width / 2
        if lo > x:
            boxes.append(_box_between(x, wall_face, lo, across(back), 0, h, "wall", wall))
        boxes.append(_box_between(lo, wall_face, hi, across(back), height, h, "wall", wall))  # lintel
        rgba = DOOR_RGBA if kind == "door" else ELEVATOR_RGBA
        door = c.doors[index] if kind == "door" else None
        leaf_face = across(depth)
        leaf = _box_between(lo, leaf_face, hi, across(depth + c.door_thickness), 0, height, kind, rgba)
        swing = None
        if door is not None:
            leaf = replace(leaf, door=index)
        if door is not None and door.open_deg > 0:  # the room is not modelled: a wall closes the recess
            boxes.append(_box_between(lo, leaf_face, hi, across(depth + c.door_thickness), 0, height, "wall", wall))
            swing = door_swing(c, index, door.open_deg)
            leaf = turned(leaf, swing, in_map=door.leaf_in_map)
        boxes.append(leaf)
        if depth + c.door_thickness < back:  # wall behind a shallow leaf
            boxes.append(_box_between(lo, across(depth + c.door_thickness), hi, across(back), 0, height, "wall", wall))
        y_lo, y_hi = sorted((wall_face, leaf_face))
        free.append(Rect(lo, y_lo, hi, y_hi))
        plate = c.plate if kind == "door" else c.elevator.sign
        has_plate = kind == "elevator" or door.has_plate
        if has_plate:
            text = spec.room_number(floor, index) if kind == "door" else f"{floor}F"
            cx, cy, yaw = pos + plate.offset, leaf_face - door_sign * PLATE_STANDOFF, facing
            if swing is not None:
                cx, cy = rotate_about(cx, cy, swing)
                yaw = facing + swing[2]
            texts.append(TextRegion(text=text, floor=floor, kind=kind, centre=(cx, cy, plate.centre_height),
                                    facing_yaw=yaw, size=(plate.width, plate.height), big=(kind == "elevator")))
        x = hi
    if x < c.length:
        boxes.append(_box_between(x, wall_face, c.length, across(back), 0, h, "wall", wall))


def door_swing(c: CorridorSpec, index: int, open_deg: float) -> tuple[float, float, float]:
    """(hinge x, hinge y, turn [rad]) of door `index` swung open_deg into the corridor about
    its hinge: the jamb at its leaf's face."""
    door = c.doors[index]
    door_sign = 1.0 if (door.side or c.door_side) == "left" else -1.0
    leaf_face = (c.width if door_sign > 0 else 0.0) + door_sign * door.depth
    hinge_x = door.position - door.width / 2 if door.hinge == "start" else door.position + door.width / 2
    return hinge_x, leaf_face, math.radians(open_deg) * (-door_sign if door.hinge == "start" else door_sign)


def rotate_about(x: float, y: float, swing: tuple[float, float, float]) -> tuple[float, float]:
    hx, hy, turn = swing
    c, s = math.cos(turn), math.sin(turn)
    return hx + c * (x - hx) - s * (y - hy), hy + s * (x - hx) + c * (y - hy)


def turned(box: Box, swing: tuple[float, float, float], in_map: bool) -> Box:
    """A box turned by swing[2] about the vertical axis through (swing[0], swing[1])."""
    cx, cy = rotate_about(box.centre[0], box.centre[1], swing)
    return replace(box, centre=(cx, cy, box.centre[2]), yaw=box.yaw + swing[2], in_map=in_map)


def _clutter(spec: WorldSpec) -> list[Box]:
    out = []
    for item in spec.clutter:
        (sx, sy), height = item.dimensions
        out.append(Box(centre=(item.centre[0], item.centre[1], height / 2), half_extents=(sx / 2, sy / 2, height / 2),
                       yaw=item.yaw, kind="clutter", rgba=CLUTTER_RGBA[item.kind], in_map=item.in_map))
    return out


def wall_rgba(spec: WorldSpec) -> tuple[float, float, float, float]:
    return (*spec.wall_colour, 1.0)


def _outline_geometry(spec: WorldSpec) -> FloorGeometry:
    sx, sy = spec.outline
    t, h, wall = spec.wall_thickness, spec.wall_height, wall_rgba(spec)
    boxes = [
        _box_between(-t, -t, sx + t, 0.0, 0, h, "wall", wall),
        _box_between(-t, sy, sx + t, sy + t, 0, h, "wall", wall),
        _box_between(-t, 0.0, 0.0, sy, 0, h, "wall", wall),
        _box_between(sx, 0.0, sx + t, sy, 0, h, "wall", wall),
    ]
    for w in spec.walls:
        dx, dy = w.end[0] - w.start[0], w.end[1] - w.start[1]
        length = math.hypot(dx, dy)
        boxes.append(Box(centre=((w.start[0] + w.end[0]) / 2, (w.start[1] + w.end[1]) / 2, h / 2),
                         half_extents=(length / 2, w.thickness / 2, h / 2), yaw=math.atan2(dy, dx), rgba=wall))
    for f in spec.furniture:
        boxes.append(Box(centre=(f.centre[0], f.centre[1], f.height / 2),
                         half_extents=(f.size[0] / 2, f.size[1] / 2, f.height / 2), yaw=f.yaw,
                         kind="furniture", rgba=FURNITURE_RGBA))
    boxes.extend(_clutter(spec))
    bounds = Rect(-t, -t, sx + t, sy + t)
    boxes.extend(_slabs(spec, bounds))
    return FloorGeometry(tuple(boxes), (Rect(0.0, 0.0, sx, sy),), (), bounds)


def _map_geometry(spec: WorldSpec, floor: int) -> FloorGeometry:
    """A map world: a box per merged rectangle of occupied cells, the free cells' rectangles
    as the floor, the plates where the spec puts them."""
    from twin.map_world import map_cells

    cells = map_cells(spec.map.file)
    h, wall = spec.wall_height, wall_rgba(spec)
    boxes = [_box_between(x0, y0, x1, y1, 0, h, "wall", wall) for x0, y0, x1, y1 in cells.world_rects(cells.walls).tolist()]
    free = tuple(Rect(*r) for r in cells.world_rects(cells.free).tolist())
    texts = tuple(TextRegion(text=pl.text, floor=floor, kind="elevator" if pl.text.upper().endswith("F") else "door",
                             centre=(pl.x, pl.y, pl.centre_height), facing_yaw=pl.yaw, size=(pl.width, pl.height))
                  for pl in spec.map.plates)
    g = cells.grid
    ox, oy = g.origin[:2]
    bounds = Rect(ox, oy, ox + g.width * g.resolution, oy + g.height * g.resolution)
    boxes.extend(_clutter(spec))
    boxes.extend(_slabs(spec, bounds))
    return FloorGeometry(tuple(boxes), free, texts, bounds)


def _slabs(spec: WorldSpec, b: Rect) -> list[Box]:
    """The floor under the walls and the ceiling above them (the next floor's slab)."""
    floor = _box_between(b.x0, b.y0, b.x1, b.y1, -SLAB_THICKNESS, 0.0, "slab", SLAB_RGBA)
    ceiling = _box_between(b.x0, b.y0, b.x1, b.y1, spec.wall_height, spec.wall_height + SLAB_THICKNESS, "slab", SLAB_RGBA)
    return [floor, ceiling]
