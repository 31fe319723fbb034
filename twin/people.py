"""People and carts that walk the floor while the robot drives: what they are and how they move.

A walker follows a scripted path (waypoints at a constant speed, once or looping) or a
random walk (straight legs to points drawn on the free floor of a region, from the run's
seed). Walkers are not part of the world spec, so the map the stack gets never shows
them; the simulator builds them as bodies the lidar and the camera see
(twin/people_bodies.py) and moves them kinematically every physics step.

Meeting the robot: a walker whose next step would bring it closer to the robot than
`radius + robot radius + STOP_GAP` (or, a cart, turn it that close) stops and waits where
it is, as people do, and walks on once the robot has moved away (or its next step leads
away from the robot). A cart is kept clear of walls by its bounding circle (`radius`,
0.54 m), so it needs 1.1 m of free width. A walker never
pushes into the robot; the robot driving into a waiting walker is the robot's contact
(its bumper), counted like a contact with a wall. Walkers pass through each other.

No PyBullet here: the harness checks scenario paths with the same functions at load time.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from twin.geometry import FloorGeometry

PERSON_RADIUS = 0.22  # m: an adult's shoulder width is about 0.45 m
PERSON_HEIGHT = 1.70  # m
CART_SIZE = (0.90, 0.60)  # m, length along its travel x width: a hospital / trolley cart
CART_HEIGHT = 1.00  # m
SHAPES = ("person", "cart")
PERSON_RGBA = (0.85, 0.25, 0.15, 1.0)  # red clothes: unlike every colour of the building
CART_RGBA = (0.20, 0.45, 0.80, 1.0)

STOP_GAP = 0.05  # m between a walker and the robot's footprint at which the walker waits
WALL_CLEARANCE = 0.02  # m a walker keeps from walls, doors and furniture
SEGMENT_STEP = 0.05  # m between the points checked along a leg
RIM_POINTS = 16  # points of a walker's circle that must lie on the free floor
RANDOM_DRAWS = 50  # points drawn for the next leg of a random walk before waiting
WAIT_AFTER_NO_LEG = 1.0  # s a random walker stands when no drawn leg was free
START_DRAWS = 1000  # points drawn for a random walker's start before the run is refused


class PeopleError(ValueError):
    """People that cannot be placed as asked (the message says which and why); `field` is
    the scenario field of the walker's entry."""

    def __init__(self, message: str, field: str = "people"):
        super().__init__(message)
        self.field = field


@dataclass(frozen=True)
class Walker:
    """One walker. Scripted: `path` (two or more waypoints, first = start) at `speed`,
    back to the first waypoint and round again when `loop`, else it stays at the last.
    Random: `region` (x0, y0, x1, y1) where its start and every leg's end are drawn."""

    name: str  # its field in the scenario (people[1] #2): names its random stream and its errors
    shape: str = "person"
    speed: float = 1.0  # m/s
    path: tuple[tuple[float, float], ...] = ()
    loop: bool = False
    region: tuple[float, float, float, float] | None = None
    floor: int | None = None  # None: the floor the robot starts on

    def __post_init__(self):
        if self.shape not in SHAPES:
            raise PeopleError(f"{self.name}: shape must be one of {', '.join(SHAPES)}, got {self.shape!r}")
        if not (isinstance(self.speed, (int, float)) and math.isfinite(self.speed) and self.speed > 0):
            raise PeopleError(f"{self.name}: speed must be a positive number of m/s, got {self.speed!r}")
        if (len(self.path) >= 2) == (self.region is not None):
            raise PeopleError(f"{self.name}: give a path of at least two waypoints or a region, not both or neither")

    @property
    def radius(self) -> float:
        """The circle that holds the walker seen from above."""
        return PERSON_RADIUS if self.shape == "person" else math.hypot(*CART_SIZE) / 2

    @property
    def height(self) -> float:
        return PERSON_HEIGHT if self.shape == "person" else CART_HEIGHT


def discs_free(geometry: FloorGeometry, xy: np.ndarray, radius: float, height: float) -> np.ndarray:
    """For each point (N, 2): whether a disc of `radius` there lies on the free floor and
    touches no wall, door or furniture below `height` (the boxes the simulator builds)."""
    xy = np.atleast_2d(np.asarray(xy, dtype=float))
    angles = 2 * np.pi * np.arange(RIM_POINTS) / RIM_POINTS
    rim = np.concatenate([np.zeros((1, 2)), radius * np.stack([np.cos(angles), np.sin(angles)], axis=1)])
    pts = xy[:, None, :] + rim[None, :, :]  # (N, 1 + RIM_POINTS, 2)
    inside = np.zeros(pts.shape[:2], dtype=bool)
    for r in geometry.free:
        inside |= (pts[..., 0] >= r.x0) & (pts[..., 0] <= r.x1) & (pts[..., 1] >= r.y0) & (pts[..., 1] <= r.y1)
    ok = inside.all(axis=1)
    for box in geometry.boxes:
        if box.kind == "slab" or box.centre[2] - box.half_extents[2] >= height:
            continue
        c, s = math.cos(box.yaw), math.sin(box.yaw)
        dx, dy = xy[:, 0] - box.centre[0], xy[:, 1] - box.centre[1]
        along, across = np.abs(c * dx + s * dy) - box.half_extents[0], np.abs(-s * dx + c * dy) - box.half_extents[1]
        ok &= np.hypot(np.maximum(along, 0.0), np.maximum(across, 0.0)) >= radius
    return ok


def leg_points(a, b) -> np.ndarray:
    """Points every SEGMENT_STEP m from a to b, both ends included."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    n = max(1, int(math.ceil(np.hypot(*(b - a)) / SEGMENT_STEP)))
    return a + (b - a) * np.linspace(0.0, 1.0, n + 1)[:, None]


def leg_problem(geometry: FloorGeometry, a, b, radius: float, height: float) -> tuple[float, float] | None:
    """The first point of the leg a -> b where the walker would touch a wall or leave the
    free floor, or None when the whole leg is clear."""
    pts = leg_points(a, b)
    bad = ~discs_free(geometry, pts, radius + WALL_CLEARANCE, height)
    if not bad.any():
        return None
    x, y = pts[int(np.argmax(bad))]
    return float(x), float(y)


class WalkerMotion:
    """Where one walker is; `advance` moves it by one physics step."""

    def __init__(self, walker: Walker, geometry: FloorGeometry, rng: np.random.Generator,
                 avoid: list[tuple[float, float, float]]):
        """`avoid`: (x, y, radius) discs its start must keep clear of (the robot, walkers
        placed before it); a scripted start is the scenario's to choose (checked at load)."""
        self.walker, self.geometry, self.rng = walker, geometry, rng
        self.waiting = 0.0  # s to stand before drawing the next random leg
        self.heading = 0.0
        if walker.path:
            self.xy = np.array(walker.path[0], dtype=float)
            self._next = 1
        else:
            self.xy = self._random_start(avoid)
            self.target = self._draw_leg_end()
        if self._goal() is not None:
            self.heading = self._heading_to(self._goal())

    def _goal(self) -> np.ndarray | None:
        w = self.walker
        if w.path:
            if self._next >= len(w.path):
                return None
            return np.array(w.path[self._next], dtype=float)
        return self.target

    def _heading_to(self, goal: np.ndarray) -> float:
        d = goal - self.xy
        return math.atan2(d[1], d[0]) if np.hypot(*d) > 1e-9 else self.heading

    def _arrived(self) -> None:
        w = self.walker
        if w.path:
            self._next += 1
            if self._next >= len(w.path) and w.loop:
                self._next = 0
        else:
            self.target = self._draw_leg_end()

    def _random_start(self, avoid) -> np.ndarray:
        w = self.walker
        x0, y0, x1, y1 = w.region
        pts = np.stack([self.rng.uniform(x0, x1, START_DRAWS), self.rng.uniform(y0, y1, START_DRAWS)], axis=1)
        ok = discs_free(self.geometry, pts, w.radius + WALL_CLEARANCE, w.height)
        for ax, ay, ar in avoid:
            ok &= np.hypot(pts[:, 0] - ax, pts[:, 1] - ay) >= w.radius + ar + STOP_GAP
        if not ok.any():
            raise PeopleError(f"{w.name}: no free place for a {w.shape} in region x [{x0:g}, {x1:g}] y [{y0:g}, "
                              f"{y1:g}] clear of the walls, the robot and the walkers placed before it "
                              f"({START_DRAWS} points drawn); make the region larger or the walkers fewer",
                              field=f"{w.name.split(' ')[0]}.random.region")
        return pts[int(np.argmax(ok))].copy()

    def _draw_leg_end(self) -> np.ndarray | None:
        """A point of the region that a straight, clear leg reaches; None: none drawn was."""
        w = self.walker
        x0, y0, x1, y1 = w.region
        for _ in range(RANDOM_DRAWS):
            end = np.array([self.rng.uniform(x0, x1), self.rng.uniform(y0, y1)])
            if leg_problem(self.geometry, self.xy, end, w.radius, w.height) is None:
                return end
        self.waiting = WAIT_AFTER_NO_LEG
        return None

    def advance(self, dt: float, robot: tuple[float, float, float] | None) -> None:
        """One physics step; `robot` = (x, y, footprint radius) when on this walker's floor."""
        if self.waiting > 0:
            self.waiting -= dt
            if self.waiting <= 0 and not self.walker.path:
                self.target = self._draw_leg_end()
            return
        goal = self._goal()
        if goal is None:
            return
        gap = goal - self.xy
        dist = float(np.hypot(*gap))
        step = self.walker.speed * dt
        new = goal.copy() if dist <= step else self.xy + gap / dist * step
        heading = math.atan2(gap[1], gap[0]) if dist > 1e-9 else self.heading
        if robot is not None:
            rx, ry, rr = robot
            keep = self.walker.radius + rr + STOP_GAP
            now, then = math.hypot(self.xy[0] - rx, self.xy[1] - ry), math.hypot(new[0] - rx, new[1] - ry)
            # a cart turning on the spot swings its corners: near the robot it waits for that too
            turns = self.walker.shape == "cart" and abs(heading - self.heading) > 1e-6
            if then < keep and (then < now or turns):
                return  # waits for the robot
        self.heading = heading
        self.xy = new
        if dist <= step:
            self._arrived()
