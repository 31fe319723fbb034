"""SE(2) poses (x, y, yaw): composition, inverse, relative pose, points, and the angle wrap.

A pose is a sequence (x, y, yaw), or an (N, 3) array of N poses; the yaw in radians. Each
function takes scalars or arrays and returns the same kind: a tuple of floats for one pose,
an (N, 3) array when a pose argument was one (or a tuple of arrays when the components
were). Scalars go through `math`, arrays through numpy, so a caller gets exactly the
arithmetic it had before these functions existed.

Angle wraps. `wrap_angle` is the stack's wrap: atan2(sin a, cos a), in [-pi, pi] (+pi
stays +pi). `wrap_angle_mod` is the arithmetic one, (a + pi) mod 2 pi - pi, in [-pi, pi)
(+pi becomes -pi). The two differ in the last bits as well as at +-pi (the sum a + pi drops
the bits of a small angle below pi's last bit), so they are not interchangeable where
results are compared bit for bit: AMCL (`stack.amcl`: motion model, Gaussian sampling,
nav2's odometry delta) and full grid Markov (`stack.grid.markov`) keep `wrap_angle_mod`,
with which their results were measured; everything else uses `wrap_angle`.

`compose` and `relative` wrap the yaw with `wrap_angle` unless told otherwise (`wrap=`
another function, or None for the plain sum / difference).
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

Wrap = Callable | None


def wrap_angle(a):
    """`a` wrapped to [-pi, pi] as atan2(sin a, cos a): a float for a scalar, else an array."""
    if _is_array(a):
        return np.arctan2(np.sin(a), np.cos(a))
    return math.atan2(math.sin(a), math.cos(a))


def wrap_angle_mod(a):
    """`a` wrapped to [-pi, pi) as (a + pi) mod 2 pi - pi (see the module docstring for
    where it is used instead of `wrap_angle`): a float for a scalar, else an array."""
    if isinstance(a, (float, int)):  # Python's float % is numpy's (fmod, then the divisor's sign): the same bits
        return (a + math.pi) % (2.0 * math.pi) - math.pi
    out = (np.asarray(a) + math.pi) % (2.0 * math.pi) - math.pi
    return out if _is_array(a) else float(out)


def rotate(yaw, x, y):
    """The vector (x, y) rotated by `yaw`: (c x - s y, s x + c y)."""
    c, s = _cos_sin(yaw)
    return c * x - s * y, s * x + c * y


def transform_point(pose, x, y):
    """The point (x, y) given in the frame of `pose`, expressed in the pose's parent frame."""
    px, py, yaw = _split(pose)
    c, s = _cos_sin(yaw)
    return px + c * x - s * y, py + s * x + c * y


def compose(a, b, wrap: Wrap = wrap_angle):
    """a * b: pose `b` (given in the frame of pose `a`) in a's parent frame."""
    bx, by, byaw = _split(b)
    x, y = transform_point(a, bx, by)
    yaw = _split(a)[2] + byaw
    return _join(x, y, wrap(yaw) if wrap else yaw, a, b)


def inverse(a):
    """a^-1: the parent frame's origin seen from pose `a` (its yaw -yaw, not re-wrapped)."""
    x, y, yaw = _split(a)
    c, s = _cos_sin(yaw)
    return _join(-(c * x + s * y), s * x - c * y, -yaw, a)


def relative(a, b, wrap: Wrap = wrap_angle):
    """a^-1 * b, computed directly: pose `b` expressed in the frame of pose `a`."""
    ax, ay, ayaw = _split(a)
    bx, by, byaw = _split(b)
    c, s = _cos_sin(ayaw)
    dx, dy = bx - ax, by - ay
    yaw = byaw - ayaw
    return _join(c * dx + s * dy, -s * dx + c * dy, wrap(yaw) if wrap else yaw, a, b)


def odometry_delta(old, new) -> tuple[float, float, float]:
    """nav2 AMCL's `delta` between two odometry poses: dx, dy in the odom frame (not the
    robot's) and the heading change, wrapped with `wrap_angle_mod`."""
    return new[0] - old[0], new[1] - old[1], float(wrap_angle_mod(new[2] - old[2]))


# ---------------------------------------------------------------------------- helpers
def _is_array(a) -> bool:
    return isinstance(a, np.ndarray) and a.ndim > 0


def _cos_sin(yaw):
    if _is_array(yaw):
        return np.cos(yaw), np.sin(yaw)
    return math.cos(yaw), math.sin(yaw)


def _split(p):
    if isinstance(p, np.ndarray) and p.ndim == 2:
        return p[:, 0], p[:, 1], p[:, 2]
    return p[0], p[1], p[2]


def _join(x, y, yaw, *inputs):
    if any(isinstance(p, np.ndarray) and p.ndim == 2 for p in inputs):
        if isinstance(x, np.ndarray) and isinstance(y, np.ndarray) and isinstance(yaw, np.ndarray) \
                and x.shape == y.shape == yaw.shape:
            out = np.empty((len(x), 3), dtype=np.result_type(x, y, yaw))  # column_stack without broadcasting
            out[:, 0], out[:, 1], out[:, 2] = x, y, yaw
            return out
        return np.column_stack(np.broadcast_arrays(x, y, yaw))
    return x, y, yaw
