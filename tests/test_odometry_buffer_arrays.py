"""OdometryBuffer.poses_at reads append-only arrays (amortised) instead of rebuilding them
from its lists after every message: its answers must be those of the rebuild, to the bit."""

import math

import numpy as np
import pytest

from stack.core.odometry_buffer import OdometryBuffer, _unwrap


def rebuilt_poses_at(buf: OdometryBuffer, times) -> np.ndarray:
    """The replaced code: the arrays built from the buffer's lists at each query."""
    p = np.array(buf.poses, dtype=np.float64).T.copy()
    p[2] = _unwrap(p[2])
    t = np.array(buf.t, dtype=np.float64)
    times = np.atleast_1d(np.asarray(times, dtype=np.float64))
    out = np.empty((len(times), 3))
    for k in range(3):
        out[:, k] = np.interp(times, t, p[k])
    return out


@pytest.mark.parametrize("keep,rate", [(2.0, 50.0), (0.05, 50.0), (30.0, 100.0)])  # trimmed; two kept; grown
def test_poses_at_equals_rebuilt_arrays(keep, rate):
    rng = np.random.default_rng(7)
    buf = OdometryBuffer(keep_seconds=keep)
    t, yaw, queries = 0.0, 3.0, 0
    for i in range(2000):
        t += rng.uniform(0.2, 1.8) / rate
        yaw = math.remainder(yaw + rng.normal(0.0, 0.3), 2 * math.pi)  # crosses the wrap often
        stamp = t - 0.5 if i % 97 == 5 else t  # now and then an old message, dropped
        buf.add_pose(stamp, (rng.normal() * 10, rng.normal() * 10, yaw), 0.5, 0.1)
        if i % 3 == 0 or i % 7 == 0:  # asked after some messages, twice after others
            times = t + rng.uniform(-keep - 0.1, 0.05, size=int(rng.integers(1, 40)))
            np.testing.assert_array_equal(buf.poses_at(times), rebuilt_poses_at(buf, times))
            assert buf.poses_at(times).tobytes() == rebuilt_poses_at(buf, times).tobytes()
            queries += 1
    assert queries > 500
    assert len(buf.t) == buf._hi - buf._lo
