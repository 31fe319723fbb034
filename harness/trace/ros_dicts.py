"""stack.msgs -> the dicts mcap_ros2 encodes as ROS 2 messages (field for field), with the
checks that keep a wrong shape from being padded or cut silently."""

from __future__ import annotations

import math

import numpy as np

from stack.msgs import Image, PoseWithCovariance, Time


def time(t: Time) -> dict:
    return {"sec": int(t.sec), "nanosec": int(t.nanosec)}


def stamp_ns(t: Time) -> int:
    ns = int(t.sec) * 1_000_000_000 + int(t.nanosec)
    if ns < 0:
        raise ValueError(f"negative stamp {t}: MCAP log times are unsigned")
    return ns


def time_s(stamp_s: float) -> Time:
    stamp_s = float(stamp_s)
    if not math.isfinite(stamp_s) or stamp_s < 0.0:
        raise ValueError(f"stamp must be a finite, non-negative time in s, got {stamp_s}")
    return Time.from_seconds(stamp_s)


def header(header) -> dict:
    return {"stamp": time(header.stamp), "frame_id": str(header.frame_id)}


def header_at(stamp: Time, frame_id: str) -> dict:
    return {"stamp": time(stamp), "frame_id": str(frame_id)}


def point(p) -> dict:
    return {"x": float(p.x), "y": float(p.y), "z": float(p.z)}


def quat(q) -> dict:
    return {"x": float(q.x), "y": float(q.y), "z": float(q.z), "w": float(q.w)}


def pose(p) -> dict:
    return {"position": point(p.position), "orientation": quat(p.orientation)}


def fixed(values, n: int, what: str) -> list[float]:
    arr = np.asarray(values, dtype=np.float64).reshape(-1)
    if arr.size != n:
        # mcap_ros2 would silently pad or cut a fixed-size array: refuse instead
        raise ValueError(f"{what} must have {n} values, got {arr.size}")
    return arr.tolist()


def float32_list(values, what: str) -> list[float]:
    arr = np.asarray(values, dtype=np.float32)
    if arr.ndim != 1:
        raise ValueError(f"{what} must be one-dimensional, got shape {arr.shape}")
    return arr.tolist()


def pose_with_cov(p: PoseWithCovariance) -> dict:
    return {"pose": pose(p.pose), "covariance": fixed(p.covariance, 36, "pose covariance")}


def image_bytes(image: Image) -> tuple[np.ndarray, int]:
    """The image's pixels as a C-contiguous uint8 array and its channel count."""
    data = np.ascontiguousarray(image.data)
    if data.dtype != np.uint8:
        raise ValueError(f"image data must be uint8, got {data.dtype}")
    channels = {"rgb8": 3, "bgr8": 3, "mono8": 1}.get(image.encoding)
    if channels is None:
        raise ValueError(f"unsupported image encoding {image.encoding!r} "
                         "(rgb8, bgr8 or mono8)")
    expected = (image.height, image.width) + ((channels,) if channels > 1 else ())
    if data.shape != expected and data.shape != (image.height, image.width, channels):
        raise ValueError(f"image data has shape {data.shape}, expected {expected} "
                         f"for {image.width}x{image.height} {image.encoding}")
    return data, channels


def xyyaw_pose(x: float, y: float, yaw: float) -> dict:
    return {"position": {"x": float(x), "y": float(y), "z": 0.0},
            "orientation": {"x": 0.0, "y": 0.0, "z": math.sin(float(yaw) / 2.0),
                            "w": math.cos(float(yaw) / 2.0)}}
