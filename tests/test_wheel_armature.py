"""A robot profile's drive.wheel_armature: the drive train's inertia at the axle (docs/physics.md).

Bullet's sequential-impulse solver converges a drive of a light-wheeled robot only when the wheel
joint carries the inertia a geared drive reflects there; these check that the twin adds it where
the joint turns and that it is what makes the 50-iteration solve agree with a 200-iteration one.
"""

import math
from dataclasses import replace

import pytest

from twin.bullet import pybullet as p
from twin.presets import preset
from twin.robot import SimRobot
from twin.robots import robot_profile
from twin.sim import SOLVER_RESIDUAL_THRESHOLD, Simulation


def _kobuki(armature: float):
    profile = robot_profile("kobuki")
    return replace(profile, drive=replace(profile.drive, wheel_armature=armature))


def test_the_armature_is_added_about_the_wheel_axle_only():
    client = p.connect(p.DIRECT)
    try:
        plain = SimRobot(client, _kobuki(0.0), 0.0, 0.0, 0.0, 0.0)
        geared = SimRobot(client, _kobuki(2.5e-4), 2.0, 0.0, 0.0, 0.0)
        for w_plain, w_geared in zip(plain.wheels, geared.wheels, strict=True):
            before = p.getDynamicsInfo(plain.body, w_plain, physicsClientId=client)[2]
            after = p.getDynamicsInfo(geared.body, w_geared, physicsClientId=client)[2]
            axis = p.getJointInfo(geared.body, w_geared, physicsClientId=client)[13]
            assert axis == (0.0, 1.0, 0.0)  # the Kobuki's wheel joints turn about their link's y
            assert after[1] == pytest.approx(before[1] + 2.5e-4)
            assert (after[0], after[2]) == (before[0], before[2])
    finally:
        p.disconnect(client)


def _drive_end(armature: float, iterations: int, threshold: float = SOLVER_RESIDUAL_THRESHOLD):
    """Where the Kobuki ends after 20 m at 0.5 m/s down paper 001's corridor (physics only)."""
    with Simulation(preset("paper001_corridor"), _kobuki(armature), (1.0, 0.925, 0.0), with_plates=False) as sim:
        p.setPhysicsEngineParameter(numSolverIterations=iterations, solverResidualThreshold=threshold,
                                    physicsClientId=sim.client)
        for _ in range(4000):
            sim.robot.set_wheel_speeds(*sim.controller.wheel_speeds(0.5, 0.0, sim.dt))
            p.stepSimulation(sim.client)
            sim.robot.moved()
        pose = sim.true_pose()
    return pose.x, pose.y


def test_with_the_armature_the_twins_solver_settings_converge_a_drive():
    """docs/physics.md: the twin's settings (50 iterations at most, SOLVER_RESIDUAL_THRESHOLD) end a
    20 m drive ~4 mm from a tightly converged run (400 iterations, residual 1e-10) with the Kobuki's
    armature, ~140 mm without it. Goal (the issue-14 rule, with margin): within a centimetre, and
    at least ten times closer than without."""
    converged = _drive_end(2.5e-4, 400, 1e-10)
    geared = math.dist(_drive_end(2.5e-4, 50), converged)
    plain = math.dist(_drive_end(0.0, 50), _drive_end(0.0, 400, 1e-10))
    assert geared < 0.01, geared
    assert geared < plain / 10, (geared, plain)
