"""Scripted events change the twin and only the twin: dropouts, noise bursts, camera off,
odometry slip, kidnaps triggered by time or by distance."""

import math

import numpy as np
import pytest

from harness.scenario.loader import load_scenario
from harness.scenario.runner import run_scenario

BASE = """
name: events
world: {preset: paper001_corridor}
robot: {name: kobuki, camera: CAMERA}
stack: {method: dead_reckoning}
start: {pose: {x: 2.0, y: 0.925, yaw_deg: 0}, initial_pose_known: true}
script:
  - drive: {distance: 4.0, speed: 0.5}
events:
EVENTS
expect:
  run: [{metric: iterations, ">=": 1, source: "the run is scored"}]
"""


def run_with(tmp_path, events, camera="false"):
    path = tmp_path / "events.yaml"
    path.write_text(BASE.replace("CAMERA", camera).replace("EVENTS", events))
    return run_scenario(load_scenario(path), seed=0)


def sample_times(result):
    return np.array([s.time for s in result.record.samples])


def test_lidar_dropout_stops_the_scans_for_its_interval(tmp_path):
    result = run_with(tmp_path, "  - lidar_dropout: {at_time: 2.0, duration: 1.5}")
    t = sample_times(result)
    assert not np.any((t > 2.05) & (t < 3.4))  # scans stamped in the gap never arrived
    assert np.any(t > 3.6) and np.any(t < 1.9)
    kinds = [(e.kind, e.detail) for e in result.record.events]
    assert kinds == [("lidar_dropout", "start"), ("lidar_dropout", "end")]


def test_odometry_slip_inflates_the_odometry(tmp_path):
    clean = run_with(tmp_path, "  []").metrics["final_position_error"]
    slipped = run_with(tmp_path, "  - odometry_slip: {at_time: 1.0, duration: 2.0, factor: 1.2}")
    # 2 s at 0.5 m/s read 20 % long: about 0.2 m of extra error for dead reckoning
    assert slipped.metrics["final_position_error"] - clean == pytest.approx(0.2, abs=0.05)


def test_noise_burst_raises_the_range_noise(tmp_path, monkeypatch):
    from twin import lidar as lidar_module

    seen = []
    original = lidar_module.SimulatedLidar._finish_scan

    def spy(self, true):
        scan = original(self, true)
        seen.append((self.noise_scale, float(np.nanstd(scan.ranges[np.isfinite(scan.ranges)] -
                                                        true[np.isfinite(scan.ranges)]))))
        return scan

    monkeypatch.setattr(lidar_module.SimulatedLidar, "_finish_scan", spy)
    run_with(tmp_path, "  - lidar_noise_burst: {at_time: 1.0, duration: 1.0, scale: 10}")
    calm = [s for k, s in seen if k == 1.0]
    burst = [s for k, s in seen if k == 10]
    assert len(burst) >= 8
    assert np.median(burst) > 5 * np.median(calm)


def test_camera_off_stops_the_images(tmp_path, monkeypatch):
    from stack import dead_reckoning

    stamps = []
    monkeypatch.setattr(dead_reckoning.DeadReckoning, "on_image",
                        lambda self, image, info: stamps.append(image.header.stamp.to_seconds()))
    run_with(tmp_path, "  - camera_off: {at_time: 3.0, duration: 2.0}", camera="true")
    stamps = np.array(stamps)
    assert np.any(stamps < 3.0) and np.any(stamps > 5.0)
    assert not np.any((stamps > 3.0) & (stamps < 5.0))


def test_kidnap_after_a_distance(tmp_path):
    result = run_with(tmp_path, "  - kidnap: {after_distance: 2.0, x: 30.0, y: 0.925, yaw_deg: 0}")
    kidnap = result.record.events[0]
    assert kidnap.kind == "kidnap" and kidnap.travelled == pytest.approx(2.0, abs=0.02)
    assert result.record.distance_travelled == pytest.approx(4.0, abs=0.05)  # the carry is not driving
    assert result.metrics["final_position_error"] == pytest.approx(30.0 - 4.0, abs=0.3)
    assert math.isinf(result.metrics["recovered_after_kidnap_distance"])
