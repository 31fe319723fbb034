"""A robot loaded from its URDF into PyBullet: joints, frames and ground truth."""

from __future__ import annotations

import math
from dataclasses import dataclass

from twin.bullet import pybullet as p

from stack.msgs import positional
from twin.collision import ROBOT_GROUP, ROBOT_MASK
from twin.quiet import quiet_stdout
from twin.urdf_frames import ContactSettings, UrdfModel
from twin.robots import RobotProfile, RobotProfileError

LOAD_FLAGS = p.URDF_USE_INERTIA_FROM_FILE | p.URDF_USE_IMPLICIT_CYLINDER | p.URDF_MERGE_FIXED_LINKS
SPAWN_LIFT = 0.002  # drop the robot from 2 mm so it never starts interpenetrating the floor


@dataclass(frozen=True)
class TruePose:
    x: float
    y: float
    yaw: float
    floor: int


true_pose = positional(TruePose)  # made once a physics step


class SimRobot:
    """The robot in PyBullet: its fixed links merged into the base, its wheels driven.

    Frames that were merged away (laser, camera, gyro) are recovered from the URDF's fixed
    transforms; the casters' sprung contact (see the URDF header) is applied to the merged
    base, which is then the only part of the body that touches the floor besides the wheels.
    """

    def __init__(self, client: int, profile: RobotProfile, x: float, y: float, yaw: float, z_floor: float):
        self.client = client
        self.profile = profile
        self.model = UrdfModel(profile.urdf)
        with quiet_stdout():  # the fixed-link merge prints a line per link on the C stdout
            try:
                self.body = p.loadURDF(str(profile.urdf), basePosition=(x, y, z_floor + SPAWN_LIFT),
                                       baseOrientation=p.getQuaternionFromEuler((0, 0, yaw)),
                                       flags=LOAD_FLAGS, physicsClientId=client)
            except p.error as err:
                raise RobotProfileError(f"{profile.urdf}: PyBullet cannot load this URDF ({err})") from None
        self.joints = {p.getJointInfo(self.body, j, physicsClientId=client)[1].decode(): j
                       for j in range(p.getNumJoints(self.body, physicsClientId=client))}
        for needed in ("wheel_left_joint", "wheel_right_joint"):
            if needed not in self.joints:
                raise RobotProfileError(f"{profile.urdf}: joint {needed!r} is missing")
        self.wheels = [self.joints["wheel_left_joint"], self.joints["wheel_right_joint"]]
        self.frames = {}  # mounted frame -> (translation, quaternion) from the root link
        self._poses: dict = {}  # frame (None: the root link) -> world pose since the last moved()
        sensors = tuple(sensor.frame_id for sensor in profile.lidars + profile.cameras)
        for name in (profile.base_frame,) + sensors:
            offset = self.model.fixed_transform(name)
            self.frames[name] = (offset.t.tolist(), offset.quaternion())
        dyn = p.getDynamicsInfo(self.body, -1, physicsClientId=client)
        self._inertial = (dyn[3], dyn[4])  # the merged base's COM frame in the root link's frame
        self._inertial_inv = p.invertTransform(*self._inertial)
        caster = self.model.contact(profile.caster_link) if profile.caster_link else ContactSettings(None, None, None)
        base_dynamics = {"lateralFriction": caster.lateral_friction if caster.lateral_friction is not None else 0.0}
        if caster.stiffness is not None and caster.damping is not None:
            base_dynamics.update(contactStiffness=caster.stiffness, contactDamping=caster.damping)
        p.changeDynamics(self.body, -1, physicsClientId=client, **base_dynamics)
        for link in [-1] + list(self.joints.values()):
            p.setCollisionFilterGroupMask(self.body, link, ROBOT_GROUP, ROBOT_MASK, physicsClientId=client)
        if profile.drive.wheel_armature > 0:
            for w in self.wheels:
                _add_armature(client, self.body, w, profile.drive.wheel_armature, profile.urdf)
        for w in self.wheels:
            p.setJointMotorControl2(self.body, w, p.VELOCITY_CONTROL, targetVelocity=0.0,
                                    force=profile.drive.wheel_max_torque, physicsClientId=client)
        self._wheel_targets = (0.0, 0.0)  # what the wheel motors were last told

    def moved(self) -> None:
        """The body's pose may have changed (a physics step, a teleport): forget the poses read."""
        self._poses.clear()

    def root_pose(self):
        """(position, quaternion) of the URDF's root link (not the merged base's COM)."""
        pose = self._poses.get(None)
        if pose is None:
            # the client positionally in the per-step reads: pybullet's keyword parsing costs more
            pos, orn = p.getBasePositionAndOrientation(self.body, self.client)
            pose = self._poses[None] = p.multiplyTransforms(pos, orn, *self._inertial_inv)
        return pose

    def link_pose(self, name: str):
        """(position, quaternion) of a rigidly mounted frame in the world (read once per step:
        the lidar, the ground truth and the operator all ask for the same poses)."""
        pose = self._poses.get(name)
        if pose is None:
            pose = self._poses[name] = p.multiplyTransforms(*self.root_pose(), *self.frames[name])
        return pose

    def set_wheel_speeds(self, left: float, right: float) -> None:
        # a velocity motor keeps its target between steps: a repeated command changes nothing
        # (tests/test_twin_step_speed.py checks the run against sending it every step)
        if (left, right) == self._wheel_targets:
            return
        self._wheel_targets = (left, right)
        p.setJointMotorControlArray(self.body, self.wheels, p.VELOCITY_CONTROL, targetVelocities=[left, right],
                                    forces=[self.profile.drive.wheel_max_torque] * 2, physicsClientId=self.client)

    def wheel_angles(self) -> tuple[float, float]:
        left, right = p.getJointStates(self.body, self.wheels, self.client)
        return left[0], right[0]

    def yaw_rate(self) -> float:
        return p.getBaseVelocity(self.body, self.client)[1][2]

    def planar_pose(self) -> tuple[float, float, float, float]:
        """(x, y, yaw, z) of the base frame."""
        pos, quat = self.link_pose(self.profile.base_frame)
        yaw = p.getEulerFromQuaternion(quat)[2]
        return pos[0], pos[1], yaw, pos[2]

    def teleport(self, x: float, y: float, yaw: float, z_floor: float) -> None:
        """Move the robot by hand (a kidnap): its wheels and encoders are not told."""
        com_pos, com_orn = p.multiplyTransforms((x, y, z_floor + SPAWN_LIFT), p.getQuaternionFromEuler((0, 0, yaw)),
                                                *self._inertial)
        p.resetBasePositionAndOrientation(self.body, com_pos, com_orn, physicsClientId=self.client)
        self.moved()
        p.resetBaseVelocity(self.body, (0, 0, 0), (0, 0, 0), physicsClientId=self.client)


def wrap_angle(a: float) -> float:
    return math.atan2(math.sin(a), math.cos(a))


def _add_armature(client: int, body: int, joint: int, armature: float, urdf) -> None:
    """Add `armature` (kg m^2) to the wheel link's inertia about its joint axis.

    PyBullet has no joint armature; a wheel's axle is a principal axis of its inertia (PyBullet
    keeps a link's inertia diagonal in the frame its joint axis is given in), so the axial term
    of the diagonal is the joint-space inertia. What differs from a true rotor: the base's
    inertia about axes parallel to the axle (pitch) grows by the same amount, and the wheel's
    gyroscopic moment is the full armature's, not the rotor's (a gear ratio smaller): both
    negligible for a robot on a floor (docs/physics.md)."""
    axis = p.getJointInfo(body, joint, physicsClientId=client)[13]
    principal = [k for k in range(3) if abs(abs(axis[k]) - 1.0) < 1e-6]
    if not principal:
        name = p.getJointInfo(body, joint, physicsClientId=client)[1].decode()
        raise RobotProfileError(f"{urdf}: drive.wheel_armature needs joint {name!r}'s axis {tuple(axis)} along an "
                                f"axis of the wheel link's inertial frame")
    inertia = list(p.getDynamicsInfo(body, joint, physicsClientId=client)[2])
    inertia[principal[0]] += armature
    p.changeDynamics(body, joint, localInertiaDiagonal=inertia, physicsClientId=client)
