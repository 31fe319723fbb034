"""Corridor doors that open or close during a run, as PyBullet bodies of their own.

A door named by a door event (harness/scenario/events.py `door_open`) is left out of the
floor's static solids (twin/world_builder.py keeps a wall where its leaf stands closed: the
room behind is not modelled) and becomes one static body here, in the lidar's and the
bumper's collision groups, turned about its hinge at a constant rate while it swings; its
plate turns with it. The exported map keeps the door as the world spec has it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from twin.bullet import pybullet as p

from twin.collision import RAY_TARGET_GROUP, RAY_TARGET_MASK, SOLID_GROUP, SOLID_MASK
from twin.geometry import Box, door_swing, rotate_about, turned
from twin.world_spec import WorldSpec


@dataclass
class _Door:
    body: int
    closed: Box  # the leaf standing closed, in its floor's frame
    hinge: tuple[float, float, float]  # hinge x, y and the turn of 1 rad (+-1: the way it opens)
    z0: float
    plate: tuple[int, tuple[float, float, float], float] | None  # body, closed centre, facing yaw
    angle: float = 0.0  # rad open now
    target: float = 0.0
    rate: float = 0.0  # rad/s while swinging


class SwingingDoors:
    def __init__(self, client: int, spec: WorldSpec, floors: dict, plate_ids: dict, doors: frozenset):
        """`floors`: floor -> twin.geometry.FloorGeometry as built; `plate_ids`: (floor, text) -> body."""
        self.client = client
        self.doors: dict[tuple[int, int], _Door] = {}
        c = spec.corridor
        for floor, index in sorted(doors):
            leaf = next(b for b in floors[floor].boxes if b.door == index)
            hx, hy, unit = door_swing(c, index, math.degrees(1.0))
            plate = None
            if c.doors[index].has_plate:
                text = next(t for t in floors[floor].texts if t.text == spec.room_number(floor, index))
                body = plate_ids.get((floor, text.text))
                plate = None if body is None else (body, text.centre, text.facing_yaw)
            door = _Door(_add_leaf(client, leaf, spec.floor_z(floor)), leaf, (hx, hy, unit), spec.floor_z(floor),
                         plate)
            self.doors[(floor, index)] = door
            self._place(door)

    def swing(self, floor: int, index: int, open_deg: float, seconds: float) -> None:
        """Start turning the door to open_deg (0: closed) over `seconds`."""
        door = self.doors[(floor, index)]
        door.target = math.radians(open_deg)
        door.rate = abs(door.target - door.angle) / seconds if seconds > 0 else math.inf

    def advance(self, dt: float) -> None:
        for door in self.doors.values():
            if door.angle != door.target:
                step = door.rate * dt
                door.angle = door.target if abs(door.target - door.angle) <= step else \
                    door.angle + math.copysign(step, door.target - door.angle)
                self._place(door)

    def _place(self, door: _Door) -> None:
        hx, hy, unit = door.hinge
        swing = (hx, hy, unit * door.angle)
        leaf = turned(door.closed, swing, in_map=True)
        p.resetBasePositionAndOrientation(door.body, (leaf.centre[0], leaf.centre[1], leaf.centre[2] + door.z0),
                                          p.getQuaternionFromEuler((0.0, 0.0, leaf.yaw)), physicsClientId=self.client)
        if door.plate is not None:
            body, (cx, cy, cz), facing = door.plate
            x, y = rotate_about(cx, cy, swing)
            p.resetBasePositionAndOrientation(body, (x, y, cz + door.z0), p.getQuaternionFromEuler(
                (0.0, 0.0, facing + swing[2])), physicsClientId=self.client)


def _add_leaf(client: int, leaf: Box, z0: float) -> int:
    col = p.createCollisionShape(p.GEOM_BOX, halfExtents=leaf.half_extents, physicsClientId=client)
    vis = p.createVisualShape(p.GEOM_BOX, halfExtents=leaf.half_extents, rgbaColor=leaf.rgba, physicsClientId=client)
    body = p.createMultiBody(baseMass=0.0, baseCollisionShapeIndex=col, baseVisualShapeIndex=vis,
                             basePosition=(leaf.centre[0], leaf.centre[1], leaf.centre[2] + z0),
                             baseOrientation=p.getQuaternionFromEuler((0.0, 0.0, leaf.yaw)), physicsClientId=client)
    p.setCollisionFilterGroupMask(body, -1, RAY_TARGET_GROUP | SOLID_GROUP, RAY_TARGET_MASK | SOLID_MASK,
                                  physicsClientId=client)
    return body
