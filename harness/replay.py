"""Replay a recorded trace through the stack: `twin replay TRACE.mcap --map map.yaml`.

The trace may come from the twin or from a real robot's ROS 2 bag (MCAP) with the same
message types: /scan (sensor_msgs/msg/LaserScan), /odom (nav_msgs/msg/Odometry) and,
when present, /camera/image_raw[/compressed] with /camera/camera_info, and /initialpose
to start tracking from. Messages are delivered in the order they were logged (receive
time), odometry before images before scans at equal times, exactly as the live runner
delivers them. When /ground_truth is present the estimates are scored against it.
"""

from __future__ import annotations

import math
import time as wallclock
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from stack.localizer import create_localizer
from stack.maps import OccupancyGrid
from stack.msgs import Quaternion
from twin.random_streams import stream
from harness.scenario.metrics import RunRecord, Sample, run_metrics
from harness.trace.reader import (read_trace, to_camera_info, to_image, to_laser_scan, to_odometry,
                               to_pose_with_covariance)

DELIVERY_ORDER = {"/tf_static": -1, "/initialpose": 0, "/odom": 1, "/camera/camera_info": 2, "/camera/image_raw": 3,
                  "/camera/image_raw/compressed": 3, "/scan": 4}
SUCCESS_POSITION, SUCCESS_HEADING = 0.05, math.radians(0.5)  # paper 001's criterion


@dataclass
class ReplayResult:
    trace: Path
    method: str
    estimates: list[tuple[float, tuple[float, float, float], int]] = field(default_factory=list)  # (t, pose, hyp)
    metrics: dict[str, float] = field(default_factory=dict)
    scored: bool = False
    truncated: bool = False
    messages: int = 0


def replay(trace: Path, grid: OccupancyGrid, method: str = "dead_reckoning", params: dict | None = None,
           seed: int = 0, topics: dict[str, str] | None = None) -> ReplayResult:
    """`topics` renames a bag's topics to the harness's, e.g. {"/base_scan": "/scan"}."""
    localizer = create_localizer(method, grid, params, stream(seed, "stack"))
    it = read_trace(trace)
    rename = topics or {}
    messages = [m._replace(topic=rename.get(m.topic, m.topic)) for m in it]
    messages.sort(key=lambda m: (m.log_time_ns, DELIVERY_ORDER.get(m.topic, 9)))
    truth = [(m.log_time_ns * 1e-9, m.ros_msg) for m in messages if m.topic == "/ground_truth"]
    truth_t = np.array([_stamp(msg.header.stamp) for _, msg in truth])
    result = ReplayResult(trace=Path(trace), method=method, truncated=bool(it.truncated), messages=len(messages))
    record = RunRecord()
    initialized = False
    last_info = None
    last_truth_xy = None
    for m in messages:
        if m.topic == "/tf_static" and hasattr(localizer, "on_static_transform"):
            for tf in m.ros_msg.transforms:
                q, t = tf.transform.rotation, tf.transform.translation
                yaw = Quaternion(q.x, q.y, q.z, q.w).yaw()
                localizer.on_static_transform(tf.header.frame_id, tf.child_frame_id, t.x, t.y, yaw)
        elif m.topic == "/initialpose" and not initialized:
            localizer.initialize(to_pose_with_covariance(m.ros_msg.pose))  # the Stamped message's pose
            initialized = True
        elif m.topic == "/odom":
            if not initialized:
                localizer.initialize(None)
                initialized = True
            localizer.on_odometry(to_odometry(m.ros_msg))
        elif m.topic == "/camera/camera_info":
            last_info = to_camera_info(m.ros_msg)
        elif m.topic in ("/camera/image_raw", "/camera/image_raw/compressed") and last_info is not None:
            localizer.on_image(to_image(m.ros_msg), last_info)
        elif m.topic == "/scan":
            if not initialized:
                localizer.initialize(None)
                initialized = True
            t0 = wallclock.perf_counter()
            est = localizer.on_scan(to_laser_scan(m.ros_msg))
            spent = wallclock.perf_counter() - t0
            if est is None:
                continue
            t = est.stamp.to_seconds()
            pose = est.pose.pose.xyyaw()
            result.estimates.append((t, pose, est.hypotheses))
            if len(truth_t):
                k = min(int(np.searchsorted(truth_t, t - 1e-9)), len(truth_t) - 1)
                gt = truth[k][1].pose
                o = gt.orientation
                yaw = Quaternion(o.x, o.y, o.z, o.w).yaw()
                true_pose = (gt.position.x, gt.position.y, yaw)
                if last_truth_xy is not None and math.dist(last_truth_xy, true_pose[:2]) < 1.0:
                    record.distance_travelled += math.dist(last_truth_xy, true_pose[:2])
                last_truth_xy = true_pose[:2]
                cov = np.asarray(est.pose.covariance).reshape(6, 6)
                record.samples.append(Sample(t, record.distance_travelled, true_pose, 0, pose,
                                             float(math.sqrt(max(np.linalg.eigvalsh(cov[:2, :2]).max(), 0.0))),
                                             est.hypotheses, spent))
    if record.samples:
        result.metrics = run_metrics(record, SUCCESS_POSITION, SUCCESS_HEADING)
        result.scored = True
    else:
        result.metrics = {"iterations": float(len(result.estimates))}
    return result


def _stamp(t) -> float:
    return t.sec + t.nanosec * 1e-9
