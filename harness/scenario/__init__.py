"""Scenario files: the typed model (`model.py`) and the validating loader (`loader.py`).

    from harness.scenario import load_scenario
    scenario = load_scenario("scenarios/corridor_dead_reckoning.yaml")
    world = scenario.world.build()              # twin.world_spec.WorldSpec
    profile, calibration = scenario.robot.build()

The format is described field by field in docs/scenarios.md.
"""

import importlib

# what each name is imported from, when first asked for (PEP 562): the loader pulls in the
# twin's robot, world and people modules, which `twin replay` (harness.scenario.metrics,
# .model) never needs (docs/amcl_speed.md)
_FROM = {"load_scenario": "harness.scenario.loader"}


def __getattr__(name: str):
    if name in __all__:
        value = getattr(importlib.import_module(_FROM.get(name, "harness.scenario.model")), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'harness.scenario' has no attribute {name!r}")


__all__ = [
    "load_scenario", "ScenarioError", "Scenario", "WorldRef", "RobotRef", "StackRef", "StartSpec", "NamedPose",
    "Region", "Step", "DriveStep", "RotateStep", "GotoStep", "WaitStep", "StrategyStep", "Event", "Trigger",
    "Kidnap", "LidarDropout", "LidarNoiseBurst", "CameraOff", "OdometrySlip", "Expectations", "Expectation",
    "SuccessCriterion", "Metric", "RUN_METRICS", "SWEEP_METRICS", "OPERATORS", "STEP_KINDS", "EVENT_KINDS",
]
