"""The buildings of both papers as world specs.

paper001_corridor follows paper 001 sec. 4 (and FACTS): a straight corridor 53.20 m long
and 1.85 m wide, one row of doors recessed 0.15 m at 5.15 m spacing, and an elevator
entrance; the paper's experiment captured eleven text regions (ten doors and the
elevator). Where the paper is silent (door width 0.90 m, where the first door starts,
the elevator's width) the values are ours and stated in world_spec.py / here.

paper000_lab and paper000_corridor are the simulated environments of paper 000 sec. 5.1
(15 m x 15 m and 25 m x 7 m). The paper shows them only as figures, so the layouts
below are ours: orthogonal walls and furniture parallel to the walls, as the paper
assumes, and deliberately not symmetric so a global localizer has a unique answer.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from twin.world_spec import (CorridorSpec, DoorSpec, ElevatorSpec, FurnitureSpec, WallSpec,
                             WorldSpec, WorldSpecError, validate, world_spec_from_dict,
                             spec_to_dict)

PAPER001_CORRIDOR_LENGTH = 53.20
PAPER001_CORRIDOR_WIDTH = 1.85
PAPER001_DOOR_DEPTH = 0.15
PAPER001_DOOR_SPACING = 5.15
PAPER001_DOOR_COUNT = 10
PAPER001_FIRST_DOOR_X = 3.00  # ours
PAPER001_ELEVATOR_X = 51.60  # ours: near the far end, as location #12 of the paper's fig. 9


def paper001_corridor(floors: tuple[int, ...] = (5,)) -> WorldSpec:
    doors = tuple(DoorSpec(position=round(PAPER001_FIRST_DOOR_X + k * PAPER001_DOOR_SPACING, 6),
                           depth=PAPER001_DOOR_DEPTH)
                  for k in range(PAPER001_DOOR_COUNT))
    return WorldSpec(
        name="paper001_corridor",
        floors=floors,
        corridor=CorridorSpec(
            length=PAPER001_CORRIDOR_LENGTH,
            width=PAPER001_CORRIDOR_WIDTH,
            doors=doors,
            elevator=ElevatorSpec(position=PAPER001_ELEVATOR_X, depth=2 * PAPER001_DOOR_DEPTH),
        ),
    )


def paper000_lab() -> WorldSpec:
    """15 m x 15 m: a 2.5 m corridor along the south wall, the lab (west) and an office
    (east) north of it, cabinets and bookshelves along the walls."""
    return WorldSpec(
        name="paper000_lab",
        outline=(15.0, 15.0),
        wall_thickness=0.20,
        walls=(
            WallSpec((0.0, 2.5), (9.0, 2.5)),     # corridor / lab, lab door 9.0-10.2
            WallSpec((10.2, 2.5), (15.0, 2.5)),   # corridor / office
            WallSpec((9.6, 2.5), (9.6, 6.0)),     # lab / office, door 6.0-7.0
            WallSpec((9.6, 7.0), (9.6, 15.0)),
        ),
        furniture=(
            FurnitureSpec((1.2, 14.6), (2.0, 0.6), 1.8),   # lab cabinet, north wall
            FurnitureSpec((0.35, 9.0), (0.5, 2.4), 1.9),   # bookshelf, west wall
            FurnitureSpec((4.5, 8.5), (3.0, 1.4), 0.9),    # lab bench block
            FurnitureSpec((3.0, 4.0), (1.2, 0.6), 0.9),    # desk block
            FurnitureSpec((7.9, 12.0), (0.6, 3.0), 1.8),   # lab cabinet row
            FurnitureSpec((13.8, 12.5), (2.0, 1.0), 0.9),  # office desk block
            FurnitureSpec((11.2, 4.2), (0.8, 0.8), 2.6),   # pillar in the office
            FurnitureSpec((14.7, 8.0), (0.5, 2.0), 1.9),   # office bookshelf
            FurnitureSpec((4.0, 0.25), (1.2, 0.4), 1.2),   # corridor cabinet
            FurnitureSpec((12.0, 2.25), (0.5, 0.5), 2.6),  # corridor pillar
        ),
    )


def paper000_corridor() -> WorldSpec:
    """25 m x 7 m corridor hall with pillars and cabinets along its walls."""
    return WorldSpec(
        name="paper000_corridor",
        outline=(25.0, 7.0),
        wall_thickness=0.20,
        walls=(
            WallSpec((21.0, 0.0), (21.0, 2.2)),  # a wall stub closing a bay at the east end
        ),
        furniture=(
            FurnitureSpec((3.0, 6.7), (1.6, 0.6), 1.8),   # cabinet, north wall
            FurnitureSpec((7.5, 0.3), (0.6, 0.6), 2.6),   # pillar, south wall
            FurnitureSpec((15.5, 0.3), (0.6, 0.6), 2.6),  # pillar, south wall
            FurnitureSpec((11.0, 6.75), (2.4, 0.5), 1.2), # low cabinet row, north wall
            FurnitureSpec((18.5, 4.0), (1.0, 1.0), 1.1),  # information desk block
            FurnitureSpec((0.4, 2.0), (0.8, 1.2), 1.5),   # cabinet, west wall
            FurnitureSpec((23.5, 6.6), (1.4, 0.8), 1.8),  # cabinet, north-east corner
        ),
    )


PRESETS = {
    "paper001_corridor": paper001_corridor,
    "paper000_lab": paper000_lab,
    "paper000_corridor": paper000_corridor,
}


def preset(name: str, overrides: dict[str, Any] | None = None) -> WorldSpec:
    """A preset world, optionally with fields overridden (nested mappings merge)."""
    if name not in PRESETS:
        raise WorldSpecError(f"unknown world preset {name!r}; known: {', '.join(sorted(PRESETS))}")
    spec = PRESETS[name]()
    if not overrides:
        return validate(spec)
    merged = _merge(spec_to_dict(spec), overrides)
    return world_spec_from_dict(merged, source=f"preset {name} with overrides")


def map_world(path: str, overrides: dict[str, Any] | None = None) -> WorldSpec:
    """A world built from a nav2 map YAML, optionally with fields overridden as for a preset:
    wall_height, wall_colour, floors, clutter, map.plates. Named after the file, or after its
    directory when the file is map_saver's default map.yaml."""
    name = Path(path).stem if Path(path).stem != "map" else Path(path).resolve().parent.name or "map"
    base = {"name": name, "map": {"file": str(path)}}
    return world_spec_from_dict(_merge(base, overrides or {}), source=f"map {path} with overrides")


def _merge(base: Any, over: Any) -> Any:
    if isinstance(base, dict) and isinstance(over, dict):
        out = dict(base)
        for k, v in over.items():
            out[k] = _merge(base[k], v) if k in base else v
        return out
    return over


__all__ = ["PRESETS", "preset", "map_world", "paper001_corridor", "paper000_lab", "paper000_corridor"]
