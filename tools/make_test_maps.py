"""Write the test maps of scenarios/maps/ (deterministic: no randomness, the same bytes each run).

    python tools/make_test_maps.py [--out scenarios/maps]

- office/map.yaml + map.pgm (0.05 m, 24 m x 12 m): a 1.85 m corridor along x; north of it
  five rooms behind open doorways at uneven places (so no two stretches of the corridor look
  alike), with desks; south of it four closed doors recessed 0.15 m into the wall (the rooms
  behind them were never seen: unknown), as paper 001's doors.
- warehouse/map.yaml + map.png (0.05 m, 30 m x 14 m): four rows of shelving 20 m long and
  1.0 m deep with 2.4 m aisles between them, a cross aisle at each end, pillars along the
  walls. Written as PNG to exercise the other image format.

Both are nav2 map_server files as map_saver writes them (trinary; occupied 0, free 254,
unknown 205; free_thresh 0.196 so that 205 stays unknown).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import cv2
import numpy as np
import yaml

from stack.maps.occupancy_grid import (PIXEL_FREE, PIXEL_OCCUPIED, PIXEL_UNKNOWN, SAVE_FREE_THRESH,
                                       SAVE_OCCUPIED_THRESH, OccupancyGrid)

RESOLUTION = 0.05
WALL = 0.20  # m, outer and corridor walls


class Plan:
    """A map drawn in metres: rectangles of free / occupied / unknown, later ones on top."""

    def __init__(self, size_x: float, size_y: float):
        self.occ = np.zeros((round(size_y / RESOLUTION), round(size_x / RESOLUTION)), dtype=np.int8)
        self.occ[:] = -1

    def fill(self, x0: float, y0: float, x1: float, y1: float, value: int) -> None:
        i0, i1 = round(x0 / RESOLUTION), round(x1 / RESOLUTION)
        j0, j1 = round(y0 / RESOLUTION), round(y1 / RESOLUTION)
        self.occ[j0:j1, i0:i1] = value

    def wall(self, x0, y0, x1, y1):
        self.fill(x0, y0, x1, y1, 100)

    def free(self, x0, y0, x1, y1):
        self.fill(x0, y0, x1, y1, 0)

    def grid(self) -> OccupancyGrid:
        return OccupancyGrid(self.occ, RESOLUTION, (0.0, 0.0, 0.0))


def office() -> OccupancyGrid:
    p = Plan(24.0, 12.0)
    corridor_y0, corridor_y1 = 5.0, 6.85
    p.free(WALL, corridor_y0, 24.0 - WALL, corridor_y1)  # the corridor
    rooms = [(WALL, 4.0), (4.0, 9.5), (9.5, 13.0), (13.0, 18.5), (18.5, 24.0 - WALL)]
    doorway_x = [1.6, 6.9, 11.9, 14.1, 22.3]  # doorway centres, uneven on purpose
    for (x0, x1), _ in zip(rooms, doorway_x, strict=True):
        p.free(x0, corridor_y1 + WALL, x1, 12.0 - WALL)
    p.wall(0.0, 0.0, 24.0, WALL)  # never seen from inside, but the building's outline
    p.wall(0.0, 12.0 - WALL, 24.0, 12.0)
    p.wall(0.0, corridor_y0 - WALL, WALL, 12.0)
    p.wall(24.0 - WALL, corridor_y0 - WALL, 24.0, 12.0)
    p.wall(WALL, corridor_y0 - WALL, 24.0 - WALL, corridor_y0)  # south corridor wall
    p.wall(WALL, corridor_y1, 24.0 - WALL, corridor_y1 + WALL)  # north corridor wall
    for x0, _ in rooms[1:]:  # partitions between the rooms
        p.wall(x0 - 0.05, corridor_y1 + WALL, x0 + 0.05, 12.0 - WALL)
    for x in doorway_x:  # open doorways, 0.9 m
        p.free(x - 0.45, corridor_y1, x + 0.45, corridor_y1 + WALL)
    for x in (3.0, 8.15, 13.3, 18.45):  # closed doors recessed 0.15 m, 0.9 m wide (paper 001's doors)
        p.free(x - 0.45, corridor_y0 - 0.15, x + 0.45, corridor_y0)
    for x0, y0, x1, y1 in ((1.0, 10.5, 2.6, 11.3), (5.0, 8.2, 6.4, 9.0), (7.6, 10.8, 9.2, 11.6),
                           (10.2, 9.0, 11.0, 10.6), (14.0, 10.9, 17.0, 11.6), (19.5, 8.0, 20.3, 8.8),
                           (21.0, 10.0, 23.0, 10.8)):  # desks and cabinets in the rooms
        p.wall(x0, y0, x1, y1)
    return p.grid()


def warehouse() -> OccupancyGrid:
    p = Plan(30.0, 14.0)
    p.free(WALL, WALL, 30.0 - WALL, 14.0 - WALL)
    p.wall(0.0, 0.0, 30.0, WALL)
    p.wall(0.0, 14.0 - WALL, 30.0, 14.0)
    p.wall(0.0, 0.0, WALL, 14.0)
    p.wall(30.0 - WALL, 0.0, 30.0, 14.0)
    for k in range(4):  # shelving rows, 1.0 m deep, aisles of 2.4 m
        y0 = 1.6 + k * 3.4
        p.wall(5.0, y0, 25.0, y0 + 1.0)
    for x in (2.5, 10.0, 17.5, 27.5):  # pillars along the north and south walls
        p.wall(x - 0.2, WALL, x + 0.2, WALL + 0.4)
        p.wall(x - 0.2, 14.0 - WALL - 0.4, x + 0.2, 14.0 - WALL)
    return p.grid()


def write_png(grid: OccupancyGrid, yaml_path: Path) -> None:
    """As map_saver's trinary output, but as PNG."""
    pixels = np.full(grid.data.shape, PIXEL_UNKNOWN, dtype=np.uint8)
    pixels[grid.data == 0] = PIXEL_FREE
    pixels[grid.data == 100] = PIXEL_OCCUPIED
    image = yaml_path.with_suffix(".png")
    cv2.imwrite(str(image), np.flipud(pixels))
    meta = {"image": image.name, "mode": "trinary", "resolution": grid.resolution,
            "origin": [grid.origin[0], grid.origin[1], 0.0], "negate": 0,
            "occupied_thresh": SAVE_OCCUPIED_THRESH, "free_thresh": SAVE_FREE_THRESH}
    yaml_path.write_text(yaml.safe_dump(meta, sort_keys=False, default_flow_style=None))


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--out", type=Path, default=Path(__file__).resolve().parents[1] / "scenarios" / "maps")
    args = parser.parse_args(argv)
    (args.out / "office").mkdir(parents=True, exist_ok=True)
    (args.out / "warehouse").mkdir(parents=True, exist_ok=True)
    office().save(args.out / "office" / "map.yaml")
    write_png(warehouse(), args.out / "warehouse" / "map.yaml")
    print(f"wrote {args.out / 'office'} and {args.out / 'warehouse'}")


if __name__ == "__main__":
    main()
