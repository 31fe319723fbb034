"""A simulated pinhole camera rendered by PyBullet's TinyRenderer (headless, DIRECT mode).

The image is taken from the optical frame's pose (z forward, x right, y down). The
intrinsics are square pixels with the principal point at the image centre; in ROS's
pixel-centre convention that is cx = width/2 - 0.5, cy = height/2 - 0.5, and
`CameraInfo.k` / `.p` state it for any consumer.
"""

from __future__ import annotations

import math

import numpy as np
from twin.bullet import pybullet as p

from stack.msgs import CameraInfo, Header, Image, Time
from twin.robots import CameraSpec


def intrinsics(spec: CameraSpec) -> tuple[float, float, float, float]:
    """(fx, fy, cx, cy) in pixels."""
    f = spec.fx
    return f, f, spec.width / 2.0 - 0.5, spec.height / 2.0 - 0.5


def camera_info(spec: CameraSpec, stamp: float) -> CameraInfo:
    fx, fy, cx, cy = intrinsics(spec)
    return CameraInfo(
        header=Header(stamp=Time.from_seconds(stamp), frame_id=spec.frame_id),
        height=spec.height, width=spec.width, distortion_model="plumb_bob",
        d=(0.0, 0.0, 0.0, 0.0, 0.0),
        k=(fx, 0.0, cx, 0.0, fy, cy, 0.0, 0.0, 1.0),
        r=(1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0),
        p=(fx, 0.0, cx, 0.0, 0.0, fy, cy, 0.0, 0.0, 0.0, 1.0, 0.0))


class SimulatedCamera:
    def __init__(self, client: int, spec: CameraSpec, rng: np.random.Generator):
        self.client = client
        self.spec = spec
        self.rng = rng
        self.enabled = True
        vfov = 2.0 * math.degrees(math.atan((spec.height / 2.0) / spec.fx))
        self._projection = p.computeProjectionMatrixFOV(
            fov=vfov, aspect=spec.width / spec.height, nearVal=spec.near, farVal=spec.far,
            physicsClientId=client)

    def capture(self, optical_pose, stamp: float) -> tuple[Image, CameraInfo] | None:
        """Render from the optical frame's (position, quaternion); None when the camera is off."""
        if not self.enabled:
            return None
        s = self.spec
        pos = np.asarray(optical_pose[0])
        rot = np.asarray(p.getMatrixFromQuaternion(optical_pose[1], physicsClientId=self.client)).reshape(3, 3)
        forward, down = rot[:, 2], rot[:, 1]
        view = p.computeViewMatrix(cameraEyePosition=pos.tolist(), cameraTargetPosition=(pos + forward).tolist(),
                                   cameraUpVector=(-down).tolist(), physicsClientId=self.client)
        _, _, rgba, _, _ = p.getCameraImage(s.width, s.height, viewMatrix=view, projectionMatrix=self._projection,
                                            renderer=p.ER_TINY_RENDERER, flags=p.ER_NO_SEGMENTATION_MASK,
                                            physicsClientId=self.client)
        rgb = np.asarray(rgba, dtype=np.uint8).reshape(s.height, s.width, 4)[:, :, :3]
        if s.pixel_noise_sigma > 0:
            noisy = rgb.astype(np.float32) + self.rng.normal(0.0, s.pixel_noise_sigma, rgb.shape).astype(np.float32)
            rgb = np.clip(np.rint(noisy), 0, 255).astype(np.uint8)
        header = Header(stamp=Time.from_seconds(stamp), frame_id=s.frame_id)
        image = Image(header=header, height=s.height, width=s.width, encoding="rgb8", is_bigendian=0,
                      step=3 * s.width, data=np.ascontiguousarray(rgb))
        return image, camera_info(s, stamp)
