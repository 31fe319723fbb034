"""A simulated pinhole camera rendered by PyBullet's TinyRenderer (headless, DIRECT mode).

The image is taken from the optical frame's pose (z forward, x right, y down). The
intrinsics are square pixels with the principal point at the image centre; in ROS's
pixel-centre convention that is cx = width/2 - 0.5, cy = height/2 - 0.5, and
`CameraInfo.k` / `.p` state it for any consumer.

A camera whose spec has a `render_band` narrower than the frame renders only those rows,
through an off-centre frustum with the same focal length and principal point (the rows are
pixel for pixel the full render's; tests/test_camera_band.py), and ships the full-size image
with the other rows RENDER_FILL and noiseless. The noise of the rendered rows is the full
frame's (the whole frame's noise is drawn), so a reader of those rows sees exactly what it
would in a full render: Table 3's sweep renders only the doorplate reader's band.
"""

from __future__ import annotations

import numpy as np
from twin.bullet import pybullet as p

from stack.msgs import CameraInfo, Header, Image, Time
from twin.robots import CameraSpec

RENDER_FILL = 0  # intensity of the rows a camera's render_band leaves out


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
        self._rows = spec.rendered_rows
        self._projection = projection(spec, *self._rows)
        self._noise: np.ndarray | None = None  # the whole frame's noise draws, reused capture to capture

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
        first, end = self._rows
        _, _, rgba, _, _ = p.getCameraImage(s.width, end - first, viewMatrix=view, projectionMatrix=self._projection,
                                            renderer=p.ER_TINY_RENDERER, flags=p.ER_NO_SEGMENTATION_MASK,
                                            physicsClientId=self.client)
        band = np.asarray(rgba, dtype=np.uint8).reshape(end - first, s.width, 4)[:, :, :3]
        if s.pixel_noise_sigma > 0:
            band = self._add_noise(band, first, end)
        if (first, end) == (0, s.height):
            rgb = band
        else:
            rgb = np.full((s.height, s.width, 3), RENDER_FILL, dtype=np.uint8)
            rgb[first:end] = band
        header = Header(stamp=Time.from_seconds(stamp), frame_id=s.frame_id)
        image = Image(header=header, height=s.height, width=s.width, encoding="rgb8", is_bigendian=0,
                      step=3 * s.width, data=np.ascontiguousarray(rgb))
        return image, camera_info(s, stamp)

    def _add_noise(self, band: np.ndarray, first: int, end: int) -> np.ndarray:
        """The band plus its rows of a whole frame's Gaussian noise (drawn for the whole frame,
        so the band's is what a full render's would be). The values are rng.normal(0, sigma)'s
        (loc + scale * a standard normal draw) drawn into a buffer kept between captures, and
        only the band's rows are scaled and added."""
        s = self.spec
        if self._noise is None:
            self._noise = np.empty((s.height, s.width, 3))
        self.rng.standard_normal(out=self._noise)
        rows = np.multiply(self._noise[first:end], s.pixel_noise_sigma, out=self._noise[first:end])
        out = rows.astype(np.float32)
        out += band
        np.rint(out, out=out)
        np.clip(out, 0, 255, out=out)
        return out.astype(np.uint8)


def projection(spec: CameraSpec, first: int, end: int) -> list[float]:
    """The OpenGL projection (column-major, as PyBullet takes it) of image rows [first, end):
    the frustum of the full frame's intrinsics cut to those rows (off-centre unless they are
    the whole frame, which gives computeProjectionMatrixFOV's matrix)."""
    n, f = spec.near, spec.far
    fx, _, cx, cy = intrinsics(spec)
    half_w = (cx + 0.5) / fx * n
    top, bottom = (cy + 0.5 - first) / fx * n, (cy + 0.5 - end) / fx * n
    m = np.array([[n / half_w, 0.0, 0.0, 0.0],
                  [0.0, 2.0 * n / (top - bottom), (top + bottom) / (top - bottom), 0.0],
                  [0.0, 0.0, -(f + n) / (f - n), -2.0 * f * n / (f - n)],
                  [0.0, 0.0, -1.0, 0.0]])
    return m.T.ravel().tolist()
