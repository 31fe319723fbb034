"""The replay speed-ups of issue 14 part 9 compute what the code before them computed.

* likelihood_field_prob sums a per-cell log-pz table inside the lookup; before, it looked
  up the distance per particle x beam and took log pz of each (the path still taken with
  beam skipping): the two give the same bits.
* the collector is paused while a bag is read and its objects frozen for the pump
  (harness.gc_pause): the collector's state is restored, nothing stays frozen, and a replay
  reproduces its recorded run's estimates (tests/test_bag_traces.py, test_replay_honest.py
  check that end to end).
* TfBuffer.add checks rotations and translations with math instead of numpy: it refuses
  the same transforms.
"""

from __future__ import annotations

import gc
import math

import numpy as np
import pytest

from harness import gc_pause
from harness.trace.tf_buffer import TfBuffer, TfError
from stack.amcl.likelihood_field import LikelihoodField, LikelihoodFieldProbModel
from stack.amcl.scan import scan_beams
from stack.maps import OccupancyGrid
from stack.msgs import Header, LaserScan, Time


def _room() -> OccupancyGrid:
    occupied = np.zeros((80, 120), bool)
    occupied[0, :] = occupied[-1, :] = occupied[:, 0] = occupied[:, -1] = True
    occupied[30:50, 60:64] = True
    return OccupancyGrid.from_occupied(occupied, ~occupied, 0.05, (-1.0, -0.5, 0.0))


def _beams(n: int = 360, seed: int = 0):
    rng = np.random.default_rng(seed)
    ranges = rng.uniform(0.2, 5.0, n).astype(np.float32)
    ranges[::17] = np.inf  # max-range readings: not usable
    ranges[::23] = np.nan
    inc = 2 * math.pi / n
    scan = LaserScan(Header(Time(), "laser"), -math.pi, math.pi - inc, inc, 0.0, 0.1, 0.1, 8.0, ranges)
    idx = np.arange(0, n, 4)
    return scan_beams(scan, idx, (0.1, 0.0, 0.0), 8.0, 0.1, None)


@pytest.mark.parametrize("subdivision", [1, 5])
def test_prob_model_table_sum_equals_the_per_beam_path(subdivision):
    grid = _room()
    field = LikelihoodField(grid, 2.0, subdivision)
    rng = np.random.default_rng(1)
    n = 3000  # more than one lookup block
    particles = np.column_stack([rng.uniform(-1.5, 5.5, n), rng.uniform(-1.0, 4.0, n), rng.uniform(-4, 4, n)])
    beams = _beams()
    fast = LikelihoodFieldProbModel(field, 0.5, 0.5, 0.1)
    # beam skipping on, converged, but never applied (error threshold 0): the per-beam path
    per_beam = LikelihoodFieldProbModel(field, 0.5, 0.5, 0.1, do_beamskip=True, beam_skip_error_threshold=0.0)
    a = fast.likelihoods(particles, beams, converged=False)
    b = per_beam.likelihoods(particles, beams, converged=True)
    assert per_beam.last_skipped == 0
    assert a.dtype == b.dtype == np.float64
    assert np.array_equal(a, b)
    assert (a > 0).all() and np.isfinite(a).all()


def test_gc_pause_restores_the_collector_and_unfreezes():
    assert gc.isenabled()
    with gc_pause.released():
        with gc_pause.paused():
            assert not gc.isenabled()
            made = [[i] for i in range(1000)]
        assert gc.isenabled() and gc.get_freeze_count() >= len(made)
    assert gc.get_freeze_count() == 0
    with pytest.raises(ValueError), gc_pause.released():
        with gc_pause.paused():
            raise ValueError("a bag that cannot be read")
    assert gc.isenabled() and gc.get_freeze_count() == 0
    gc.disable()
    try:
        with gc_pause.released(), gc_pause.paused():
            pass
        assert not gc.isenabled()  # a collector that was off stays off
    finally:
        gc.enable()


def test_a_replay_leaves_nothing_frozen(tmp_path):
    from harness.replay import replay
    from tests import robot_bags as rb

    bag = rb.write_bag(tmp_path / "bag", rb.drive(duration=4.0), rb.BagSpec())
    result = replay(bag, method="dead_reckoning")
    assert result.scans > 0 and gc.isenabled() and gc.get_freeze_count() == 0


def _transform(q, t=(0.0, 0.0, 0.0)):
    from harness.trace.fixed_layout import Transform

    return Transform(1, 0, "odom", "base", tuple(map(float, t)), tuple(map(float, q)))


@pytest.mark.parametrize("q, t", [((0, 0, 0, 0), (0, 0, 0)), ((0, 0, math.nan, 1), (0, 0, 0)),
                                  ((0, 0, 0, math.inf), (0, 0, 0)), ((0, 0, 0, 1), (math.nan, 0, 0)),
                                  ((0, 0, 0, 1), (0, -math.inf, 0))])
def test_tf_buffer_refuses_what_it_refused(q, t):
    with pytest.raises(TfError):
        TfBuffer().add(_transform(q, t), False, 0.0)


def test_tf_buffer_takes_a_valid_transform():
    tf = TfBuffer()
    tf.add(_transform((0, 0, 0.3826834, 0.9238795), (1.0, 2.0, 0.0)), False, 0.0)
    assert tf.has("base") and tf.parent("base") == "odom"


def test_quaternion_tilt_is_scipys_tilt():
    from scipy.spatial.transform import Rotation

    from harness.trace.tf_buffer import quaternion_tilt, tilt_of

    rng = np.random.default_rng(3)
    quats = rng.normal(size=(200, 4)) * rng.uniform(0.1, 10.0, (200, 1))  # any norm, as a bag may hold
    quats[:3] = [(0, 0, 0, 1), (1, 0, 0, 0), (0, 0, 0.3826834, 0.9238795)]  # level, upside down, yawed
    expected = tilt_of(Rotation.from_quat(quats))
    got = np.array([quaternion_tilt(q) for q in quats])
    assert np.allclose(got, expected, rtol=0, atol=1e-9)


def test_a_twin_bag_replays_without_scipy_pybullet_or_the_scenario_loader(recorded_drive):
    """`twin replay` on a twin bag (an odometry topic, the laser on one /tf_static transform)
    imports neither scipy (0.3 s of CPU), PyBullet, nor the scenario loader and the twin's
    robot modules behind it, nor rosbags and ruamel.yaml (the trace writer's, imported with a
    TraceWriter; a bag directory of one MCAP file is read without them, tests/test_mcap_bag.py),
    nor numba (its import and JIT start, ~1.2 s, would be a third of the replay: issue 14
    part 9 compares the whole process with MRPT's) (docs/amcl_speed.md)."""
    import subprocess
    import sys

    code = f"""
import sys
from harness.replay import replay
r = replay({str(recorded_drive.trace)!r}, method="amcl")
assert r.scans > 0 and r.scored
print(sorted(m for m in sys.modules if m.split(".")[0] in ("scipy", "pybullet", "rosbags", "ruamel", "numba")
             or m in ("harness.scenario.loader", "twin.robots", "twin.presets", "twin.bullet")))
"""
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip().splitlines()[-1] == "[]"


def _truth_at_by_scan(recent, t):
    """Scorer.truth_at as it was: the first pose in order at or after t, else the latest."""
    for pose in recent:
        if pose.stamp >= t - 1e-9:
            return pose
    return recent[-1] if recent else None


@pytest.mark.parametrize("seed", range(12))
def test_scorer_truth_at_by_bisection_is_the_scan(seed):
    from harness.scorer import TRUTH_HISTORY, Scorer
    from harness.stream import TruePose
    from stack.msgs import Pose

    rng = np.random.default_rng(seed)
    n = int(rng.integers(1, 3 * TRUTH_HISTORY))
    stamps = np.round(np.cumsum(rng.choice([0.0, 0.01, 0.01, 0.02], n)), 2)  # in order, some repeated
    if seed % 3 == 1:  # a stamp out of order, or not finite, somewhere
        stamps[rng.integers(0, n)] = rng.choice([stamps[0] - 1.0, math.nan, math.inf])
    scorer = Scorer()
    recent = []
    for k, s in enumerate(stamps):
        scorer._truth(TruePose(float(s), Pose.from_xyyaw(float(k), 0.0, 0.0)))
        recent = (recent + [scorer._recent[-1]])[-TRUTH_HISTORY:]
        if k % 7 == 0 or k == n - 1:
            for t in (float(s), float(s) - 0.015, float(s) + 1.0, float(stamps[max(0, k - 50)]), -1e9):
                assert scorer.truth_at(t) is _truth_at_by_scan(recent, t)


def test_the_cli_imports_neither_the_live_runner_nor_scipy():
    """`twin replay` goes through harness.cli: importing it must not load the live runner and
    the sweep module (harness.scenario.sweep -> runner -> live -> operator -> behaviours ->
    stack.text.moving_strategy -> scipy.ndimage: ~0.8 s of CPU a replay never uses;
    docs/amcl_speed.md), the scenario loader or the twin's robots; their errors are still
    bad-input exits once loaded."""
    import subprocess
    import sys

    code = """
import sys
import harness.cli as cli
print(sorted(m for m in sys.modules if m.split(".")[0] == "scipy" or m in (
    "harness.scenario.sweep", "harness.scenario.runner", "harness.live", "harness.scenario.operator",
    "stack.text.moving_strategy", "harness.scenario.loader", "twin.robots")))
assert cli._loaded_errors() == ()
from harness.scenario.operator import ScriptError
from twin.robots import RobotProfileError
assert set(cli._loaded_errors()) == {ScriptError, RobotProfileError}
"""
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip().splitlines()[-1] == "[]"
