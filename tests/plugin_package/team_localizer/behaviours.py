"""A behaviour of the team's own: drive straight on at a fixed speed for a number of scans."""

from __future__ import annotations

from harness.scenario.behaviours import BehaviourBase, BehaviourCommand


class DriveScans(BehaviourBase):
    def __init__(self, params: dict, rng) -> None:
        self.speed = float(params.get("speed", 0.3))
        self.left = int(params.get("scans", 20))

    def on_odometry(self, msg) -> None:
        pass

    def on_scan(self, msg) -> BehaviourCommand:
        self.left -= 1
        return BehaviourCommand(self.speed if self.left > 0 else 0.0, 0.0)

    @property
    def finished(self) -> bool:
        return self.left <= 0
