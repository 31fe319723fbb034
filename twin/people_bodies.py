"""The walkers of twin/people.py as PyBullet bodies, moved kinematically every physics step.

Each walker is one static (mass 0) body with a collision shape and a coloured visual: a
cylinder for a person, a box for a cart. It is in the ray-target group, so the lidar's
rays hit it, and in the solid group, so the robot's bumper touches it; the camera renders
its visual. `advance` places every body at its walker's new pose with
resetBasePositionAndOrientation before the physics step.
"""

from __future__ import annotations

import math

from twin.bullet import pybullet as p

from twin.collision import RAY_TARGET_GROUP, RAY_TARGET_MASK, SOLID_GROUP, SOLID_MASK
from twin.people import CART_RGBA, CART_SIZE, PERSON_RGBA, STOP_GAP, PeopleError, Walker, WalkerMotion
from twin.random_streams import stream


class People:
    def __init__(self, client: int, walkers: tuple[Walker, ...], floors: dict, floor_z, start_floor: int,
                 robot: tuple[float, float, float], seed: int):
        """`floors`: floor number -> twin.geometry.FloorGeometry; `floor_z(floor)`: its height;
        `robot`: (x, y, footprint radius) of the robot's start on `start_floor`."""
        self.client = client
        self.floors = []
        self.motions: list[WalkerMotion] = []
        self.bodies: list[int] = []
        self._z: list[float] = []
        placed: dict[int, list[tuple[float, float, float]]] = {}
        for w in walkers:
            floor = w.floor if w.floor is not None else start_floor
            avoid = placed.setdefault(floor, [robot] if floor == start_floor else [])
            motion = WalkerMotion(w, floors[floor], stream(seed, f"people {w.name}"), list(avoid))
            if w.path and floor == start_floor and math.hypot(motion.xy[0] - robot[0], motion.xy[1] - robot[1]) \
                    < w.radius + robot[2] + STOP_GAP:  # a random start drawn onto a scripted walker
                raise PeopleError(f"{w.name}: its path starts at ({motion.xy[0]:g}, {motion.xy[1]:g}), on the robot's "
                                  f"start ({robot[0]:.2f}, {robot[1]:.2f})", field=f"{w.name}.path[0]")
            avoid.append((float(motion.xy[0]), float(motion.xy[1]), w.radius))
            self.floors.append(floor)
            self.motions.append(motion)
            self._z.append(floor_z(floor) + w.height / 2)
            self.bodies.append(_add_body(client, w))
            self._place(len(self.bodies) - 1)

    def advance(self, dt: float, robot_xy: tuple[float, float], robot_radius: float, robot_floor: int) -> None:
        for i, motion in enumerate(self.motions):
            motion.advance(dt, (*robot_xy, robot_radius) if self.floors[i] == robot_floor else None)
            self._place(i)

    def poses(self) -> list[tuple[float, float, float, int]]:
        """(x, y, heading, floor) of every walker."""
        return [(float(m.xy[0]), float(m.xy[1]), m.heading, f) for m, f in zip(self.motions, self.floors, strict=True)]

    def _place(self, i: int) -> None:
        m = self.motions[i]
        p.resetBasePositionAndOrientation(self.bodies[i], (float(m.xy[0]), float(m.xy[1]), self._z[i]),
                                          p.getQuaternionFromEuler((0.0, 0.0, m.heading)),
                                          physicsClientId=self.client)


def _add_body(client: int, w: Walker) -> int:
    if w.shape == "person":
        col = p.createCollisionShape(p.GEOM_CYLINDER, radius=w.radius, height=w.height, physicsClientId=client)
        vis = p.createVisualShape(p.GEOM_CYLINDER, radius=w.radius, length=w.height, rgbaColor=PERSON_RGBA,
                                  physicsClientId=client)
    else:
        half = (CART_SIZE[0] / 2, CART_SIZE[1] / 2, w.height / 2)
        col = p.createCollisionShape(p.GEOM_BOX, halfExtents=half, physicsClientId=client)
        vis = p.createVisualShape(p.GEOM_BOX, halfExtents=half, rgbaColor=CART_RGBA, physicsClientId=client)
    body = p.createMultiBody(baseMass=0.0, baseCollisionShapeIndex=col, baseVisualShapeIndex=vis,
                             physicsClientId=client)
    p.setCollisionFilterGroupMask(body, -1, RAY_TARGET_GROUP | SOLID_GROUP, RAY_TARGET_MASK | SOLID_MASK,
                                  physicsClientId=client)
    return body

