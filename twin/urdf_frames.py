"""Read a URDF's fixed frames and contact settings without a simulator.

The twin loads robots with their fixed links merged into the base (3.6 x faster physics
steps: the Kobuki is then three bodies, not twelve). The merged links' frames (laser,
camera, optical frame, gyro) are recovered here as fixed transforms from the root link,
and the casters' sprung contact is read so it can be applied to the merged base.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import numpy as np


class UrdfError(ValueError):
    """A URDF that cannot be used; the message names the file and the element."""


@dataclass(frozen=True)
class Transform:
    """A rigid transform: translation (3,) and rotation matrix (3, 3)."""

    t: np.ndarray
    r: np.ndarray

    @staticmethod
    def identity() -> Transform:
        return Transform(np.zeros(3), np.eye(3))

    def __matmul__(self, other: Transform) -> Transform:
        return Transform(self.t + self.r @ other.t, self.r @ other.r)

    def quaternion(self) -> tuple[float, float, float, float]:
        """(x, y, z, w), as PyBullet takes it."""
        m = self.r
        w = math.sqrt(max(0.0, 1.0 + m[0, 0] + m[1, 1] + m[2, 2])) / 2.0
        x = math.copysign(math.sqrt(max(0.0, 1.0 + m[0, 0] - m[1, 1] - m[2, 2])) / 2.0, m[2, 1] - m[1, 2])
        y = math.copysign(math.sqrt(max(0.0, 1.0 - m[0, 0] + m[1, 1] - m[2, 2])) / 2.0, m[0, 2] - m[2, 0])
        z = math.copysign(math.sqrt(max(0.0, 1.0 - m[0, 0] - m[1, 1] + m[2, 2])) / 2.0, m[1, 0] - m[0, 1])
        return x, y, z, w


def rpy_matrix(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """URDF's fixed-axis roll, pitch, yaw: R = Rz(yaw) Ry(pitch) Rx(roll)."""
    cr, sr, cp, sp, cy, sy = (math.cos(roll), math.sin(roll), math.cos(pitch), math.sin(pitch),
                              math.cos(yaw), math.sin(yaw))
    return np.array([[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
                     [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
                     [-sp, cp * sr, cp * cr]])


@dataclass(frozen=True)
class ContactSettings:
    stiffness: float | None
    damping: float | None
    lateral_friction: float | None


class UrdfModel:
    def __init__(self, path: Path):
        self.path = Path(path)
        try:
            self.root = ET.parse(self.path).getroot()
        except OSError as err:
            raise UrdfError(f"{self.path}: cannot read URDF: {err.strerror}") from None
        except ET.ParseError as err:
            raise UrdfError(f"{self.path}: not valid XML: {err}") from None
        self.links = {link.get("name"): link for link in self.root.iter("link")}
        self.joints = {}
        self.parent_joint = {}
        for joint in self.root.iter("joint"):
            self.joints[joint.get("name")] = joint
            child = joint.find("child")
            if child is None or joint.find("parent") is None:
                raise UrdfError(f"{self.path}: joint {joint.get('name')!r} lacks <parent> or <child>")
            self.parent_joint[child.get("link")] = joint
        roots = [name for name in self.links if name not in self.parent_joint]
        if len(roots) != 1:
            raise UrdfError(f"{self.path}: expected one root link, found {roots}")
        self.root_link = roots[0]

    def _origin(self, element) -> Transform:
        origin = element.find("origin")
        if origin is None:
            return Transform.identity()
        try:
            xyz = [float(v) for v in origin.get("xyz", "0 0 0").split()]
            rpy = [float(v) for v in origin.get("rpy", "0 0 0").split()]
        except ValueError:
            raise UrdfError(f"{self.path}: bad <origin> numbers in {element.get('name')!r}") from None
        return Transform(np.array(xyz), rpy_matrix(*rpy))

    def fixed_transform(self, link: str) -> Transform:
        """Pose of `link` in the root link's frame, through fixed joints only."""
        return self._chain(link, fixed_only=True)

    def rest_transform(self, link: str) -> Transform:
        """Pose of `link` in the root link's frame with every joint at zero (wheels at rest)."""
        return self._chain(link, fixed_only=False)

    def _chain(self, link: str, fixed_only: bool) -> Transform:
        if link not in self.links:
            raise UrdfError(f"{self.path}: link {link!r} is missing")
        chain = Transform.identity()
        name = link
        while name != self.root_link:
            joint = self.parent_joint[name]
            if fixed_only and joint.get("type") != "fixed":
                raise UrdfError(f"{self.path}: link {link!r} moves with joint {joint.get('name')!r}; "
                                "only rigidly mounted frames are supported")
            chain = self._origin(joint) @ chain
            name = joint.find("parent").get("link")
        return chain

    def footprint(self, base: str) -> tuple[float, float]:
        """(radius, height) of the robot seen from above, about `base`'s origin: the circle
        that holds every link's collision geometry, and the highest point of it [m]."""
        to_base = self.rest_transform(base)
        inverse = Transform(-to_base.r.T @ to_base.t, to_base.r.T)
        radius, height = 0.0, 0.0
        for name, link in self.links.items():
            at = inverse @ self.rest_transform(name)
            for collision in link.iter("collision"):
                pose = at @ self._origin(collision)
                reach, top = _shape_extent(collision.find("geometry"), pose)
                radius, height = max(radius, reach), max(height, top)
        return radius, height

    def contact(self, link: str) -> ContactSettings:
        element = self.links[link].find("contact") if link in self.links else None

        def value(tag: str) -> float | None:
            node = element.find(tag) if element is not None else None
            return float(node.get("value")) if node is not None else None

        return ContactSettings(value("stiffness"), value("damping"), value("lateral_friction"))


def _shape_extent(geometry, pose: Transform) -> tuple[float, float]:
    """Planar reach from the base origin and top height of one collision shape (its bounding
    points: box corners, a cylinder's rim, a sphere's extremes; meshes count as their origin)."""
    shape = next(iter(geometry), None) if geometry is not None else None
    if shape is None:
        return 0.0, 0.0
    if shape.tag == "box":
        hx, hy, hz = (float(v) / 2 for v in shape.get("size", "0 0 0").split())
        points = np.array([(sx * hx, sy * hy, sz * hz) for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
    elif shape.tag == "cylinder":
        r, half = float(shape.get("radius", 0)), float(shape.get("length", 0)) / 2
        a = np.linspace(0, 2 * np.pi, 16, endpoint=False)
        points = np.array([(r * np.cos(t), r * np.sin(t), z) for t in a for z in (-half, half)])
    elif shape.tag == "sphere":
        r = float(shape.get("radius", 0))
        points = np.array([(sx * r, sy * r, sz * r) for sx, sy, sz in np.vstack([np.eye(3), -np.eye(3)])])
    else:
        points = np.zeros((1, 3))
    world = points @ pose.r.T + pose.t
    return float(np.hypot(world[:, 0], world[:, 1]).max()), float(world[:, 2].max())
