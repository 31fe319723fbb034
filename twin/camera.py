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

`render_columns` cuts the band's columns the same way. Unlike the rows, a column window is
not always pixel for pixel the full render: TinyRenderer's edge tests round differently in a
narrower viewport, and about a capture in fifty differs from the full render in a pixel or
two on a triangle's edge (Table 3's centred half: 13 of 600 captures). A scenario renders a
column window only for a reader that searches no wider and reads the same from it
(docs/sweeps.md: Table 3's doorplate reader, every capture of a sample of its runs).

The noise of a capture is a function of the camera generator's state alone and is kept by
that state (NOISE_CACHE_BYTES): a sweep worker's runs of one seed draw it once per capture.
"""

from __future__ import annotations

from collections import OrderedDict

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
        self._columns = spec.rendered_columns
        self._projection = projection(spec, *self._rows, *self._columns)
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
        (first, end), (left, right) = self._rows, self._columns
        _, _, rgba, _, _ = p.getCameraImage(right - left, end - first, viewMatrix=view,
                                            projectionMatrix=self._projection, renderer=p.ER_TINY_RENDERER,
                                            flags=p.ER_NO_SEGMENTATION_MASK, physicsClientId=self.client)
        band = np.asarray(rgba, dtype=np.uint8).reshape(end - first, right - left, 4)[:, :, :3]
        if s.pixel_noise_sigma > 0:
            band = self._add_noise(band, first, end, left, right)
        if (first, end, left, right) == (0, s.height, 0, s.width):
            rgb = band
        else:
            rgb = np.full((s.height, s.width, 3), RENDER_FILL, dtype=np.uint8)
            rgb[first:end, left:right] = band
        header = Header(stamp=Time.from_seconds(stamp), frame_id=s.frame_id)
        image = Image(header=header, height=s.height, width=s.width, encoding="rgb8", is_bigendian=0,
                      step=3 * s.width, data=np.ascontiguousarray(rgb))
        return image, camera_info(s, stamp)

    def _add_noise(self, band: np.ndarray, first: int, end: int, left: int = 0, right: int | None = None) -> np.ndarray:
        """The band (rows first..end, columns left..right) plus its pixels of a whole frame's
        Gaussian noise (drawn for the whole frame, so the band's is what a full render's would
        be)."""
        out = self._window_noise(first, end, left, right) + band
        np.rint(out, out=out)
        np.clip(out, 0, 255, out=out)
        return out.astype(np.uint8)

    def _window_noise(self, first: int, end: int, left: int, right: int | None) -> np.ndarray:
        """The window's noise (float32, read-only) and the generator advanced past a whole frame's
        draws. The values are rng.normal(0, sigma)'s (loc + scale * a standard normal draw) drawn
        into a buffer kept between captures, and only the window's are scaled. They are a function
        of the generator's state alone, so they are kept (NOISE_CACHE_BYTES) by that state: the
        runs of one seed in a sweep worker (its camera stream starts the same in every run) draw
        each capture's noise once."""
        s = self.spec
        bits = self.rng.bit_generator
        key = (_frozen(bits.state), s.height, s.width, s.pixel_noise_sigma, first, end, left, right)
        kept = _NOISE.get(key)
        if kept is not None:
            _NOISE.move_to_end(key)
            bits.state = kept[1]
            return kept[0]
        if self._noise is None:
            self._noise = np.empty((s.height, s.width, 3))
        self.rng.standard_normal(out=self._noise)
        window = self._noise[first:end, left:right]
        noise = np.multiply(window, s.pixel_noise_sigma, out=window).astype(np.float32)
        noise.flags.writeable = False
        _keep(key, noise, bits.state)
        return noise


NOISE_CACHE_BYTES = 64 * 2 ** 20  # about 17 captures of Table 3's 640 x 480 window, 4 full 1280 x 960 frames
_NOISE: OrderedDict = OrderedDict()  # generator state and window -> (noise, the state after the draws)


def _keep(key, noise: np.ndarray, after: dict) -> None:
    if noise.nbytes > NOISE_CACHE_BYTES:
        return
    _NOISE[key] = (noise, after)
    while sum(n.nbytes for n, _ in _NOISE.values()) > NOISE_CACHE_BYTES:
        _NOISE.popitem(last=False)


def _frozen(state):
    """A bit generator's state (nested dicts of ints, arrays for some generators) as a hashable key."""
    if isinstance(state, dict):
        return tuple((k, _frozen(v)) for k, v in sorted(state.items()))
    if isinstance(state, np.ndarray):
        return state.dtype.str, state.tobytes()
    return state


def projection(spec: CameraSpec, first: int, end: int, left: int = 0, right: int | None = None) -> list[float]:
    """The OpenGL projection (column-major, as PyBullet takes it) of image rows [first, end)
    and columns [left, right) (None: the width): the frustum of the full frame's intrinsics
    cut to them (off-centre unless they are the whole frame, which gives
    computeProjectionMatrixFOV's matrix)."""
    n, f = spec.near, spec.far
    fx, _, cx, cy = intrinsics(spec)
    right = spec.width if right is None else right
    top, bottom = (cy + 0.5 - first) / fx * n, (cy + 0.5 - end) / fx * n
    lo, hi = (left - (cx + 0.5)) / fx * n, (right - (cx + 0.5)) / fx * n
    m = np.array([[2.0 * n / (hi - lo), 0.0, (hi + lo) / (hi - lo), 0.0],
                  [0.0, 2.0 * n / (top - bottom), (top + bottom) / (top - bottom), 0.0],
                  [0.0, 0.0, -(f + n) / (f - n), -2.0 * f * n / (f - n)],
                  [0.0, 0.0, -1.0, 0.0]])
    return m.T.ravel().tolist()
