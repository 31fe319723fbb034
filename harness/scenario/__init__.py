"""Scenario files: the typed model (`model.py`) and the validating loader (`loader.py`).

    from harness.scenario import load_scenario
    scenario = load_scenario("scenarios/corridor_dead_reckoning.yaml")
    world = scenario.world.build()              # twin.world_spec.WorldSpec
    profile, calibration = scenario.robot.build()

The format is described field by field in docs/scenarios.md.
"""

from harness.scenario.loader import load_scenario
from harness.scenario.model import (
    EVENT_KINDS, OPERATORS, RUN_METRICS, STEP_KINDS, SWEEP_METRICS, CameraOff, DriveStep, Event, Expectation,
    Expectations, GotoStep, Kidnap, LidarDropout, LidarNoiseBurst, Metric, NamedPose, OdometrySlip, Region,
    RobotRef, RotateStep, Scenario, ScenarioError, StackRef, StartSpec, Step, StrategyStep, SuccessCriterion,
    Trigger, WaitStep, WorldRef,
)

__all__ = [
    "load_scenario", "ScenarioError", "Scenario", "WorldRef", "RobotRef", "StackRef", "StartSpec", "NamedPose",
    "Region", "Step", "DriveStep", "RotateStep", "GotoStep", "WaitStep", "StrategyStep", "Event", "Trigger",
    "Kidnap", "LidarDropout", "LidarNoiseBurst", "CameraOff", "OdometrySlip", "Expectations", "Expectation",
    "SuccessCriterion", "Metric", "RUN_METRICS", "SWEEP_METRICS", "OPERATORS", "STEP_KINDS", "EVENT_KINDS",
]
