"""The stack core (stack/core/): SE(2), the odometry buffer's rules, the update policies,
the sensor-mount rule. Plain numbers throughout, no maps."""

from __future__ import annotations

import math

import numpy as np
import pytest

from stack.core.mount import SensorMount
from stack.core.odometry_buffer import OdometryBuffer, Rule
from stack.core.se2 import (compose, inverse, odometry_delta, relative, rotate, transform_point, wrap_angle,
                            wrap_angle_mod)
from stack.core.update_policy import EveryN, Nav2MotionGate, TravelGate


# ---------------------------------------------------------------------------- se2
def test_wraps_agree_inside_and_differ_only_at_plus_pi():
    a = np.linspace(-20, 20, 2001)
    assert np.allclose(wrap_angle(a), wrap_angle_mod(a), atol=1e-12)
    assert (wrap_angle(a) >= -math.pi).all() and (wrap_angle(a) <= math.pi).all()
    assert (wrap_angle_mod(a) >= -math.pi).all() and (wrap_angle_mod(a) < math.pi).all()
    assert wrap_angle(math.pi) == math.pi and wrap_angle_mod(math.pi) == -math.pi
    assert isinstance(wrap_angle(7.0), float) and isinstance(wrap_angle_mod(7.0), float)
    assert wrap_angle(3 * math.pi / 2) == pytest.approx(-math.pi / 2)


def test_wrap_angle_is_the_callers_formula_bit_for_bit():
    a = np.random.default_rng(0).uniform(-10, 10, 1000)
    assert np.array_equal(wrap_angle(a), np.arctan2(np.sin(a), np.cos(a)))
    assert all(wrap_angle(float(v)) == math.atan2(math.sin(v), math.cos(v)) for v in a)
    assert np.array_equal(wrap_angle_mod(a), (a + math.pi) % (2 * math.pi) - math.pi)


def test_compose_inverse_and_relative():
    a, b = (1.0, 2.0, 0.5), (0.3, -0.2, 2.9)
    ab = compose(a, b)
    assert ab[0] == pytest.approx(1.0 + math.cos(0.5) * 0.3 + math.sin(0.5) * 0.2)
    assert ab[2] == pytest.approx(3.4 - 2 * math.pi)  # wrapped
    assert compose(a, b, wrap=None)[2] == 3.4
    assert np.allclose(relative(a, ab), b)
    assert np.allclose(compose(inverse(a), ab), b)
    assert np.allclose(compose(a, inverse(a)), (0.0, 0.0, 0.0))
    assert np.allclose(transform_point(a, 1.0, 0.0), (1.0 + math.cos(0.5), 2.0 + math.sin(0.5)))
    assert np.allclose(rotate(math.pi / 2, 1.0, 0.0), (0.0, 1.0))


def test_vectorised_forms_match_the_scalar_ones():
    rng = np.random.default_rng(1)
    ref = (0.5, -1.0, 2.0)
    poses = rng.uniform(-3, 3, (50, 3))
    out = relative(ref, poses, wrap=None)
    assert out.shape == (50, 3)
    for p, o in zip(poses, out, strict=True):
        assert np.allclose(relative(ref, tuple(p), wrap=None), o, atol=1e-12)
    assert compose(poses, (1.0, 0.0, 0.0)).shape == (50, 3)
    xs, ys = transform_point(poses, 0.2, 0.1)
    assert xs.shape == ys.shape == (50,)


def test_odometry_delta_is_navs_in_the_odom_frame():
    dx, dy, dyaw = odometry_delta((1.0, 1.0, math.pi / 2), (1.0, 1.3, math.pi / 2 + 0.1))
    assert (dx, dy) == (0.0, pytest.approx(0.3)) and dyaw == pytest.approx(0.1)  # not rotated into the robot


# ---------------------------------------------------------------------------- odometry buffer
def buffer() -> OdometryBuffer:
    b = OdometryBuffer(keep_seconds=2.0, max_extrapolation=0.2)
    b.add_pose(1.0, (0.0, 0.0, math.pi - 0.1), v=1.0, w=0.5)
    b.add_pose(2.0, (1.0, 2.0, -math.pi + 0.1), v=1.0, w=0.5)
    return b


def test_interpolation_between_messages_is_linear_with_the_shorter_arc():
    at = buffer().at(1.25, Rule.INTERPOLATE)
    assert at.stamp == 1.25 and not at.held
    assert at.pose[:2] == pytest.approx((0.25, 0.5))
    assert wrap_angle(at.pose[2]) == pytest.approx(math.pi - 0.05)  # across +-pi, not the long way round
    assert buffer().at(1.0, Rule.INTERPOLATE).pose == (0.0, 0.0, math.pi - 0.1)  # exactly at a message


def test_outside_the_buffer_tf2s_rule_answers_nothing_and_the_hold_rule_holds():
    b = buffer()
    assert b.at(0.5, Rule.INTERPOLATE) is None  # older than the buffer
    assert b.at(2.5, Rule.INTERPOLATE) is None  # newer than the latest
    old, new = b.at(0.5, Rule.INTERPOLATE_OR_HOLD), b.at(2.5, Rule.INTERPOLATE_OR_HOLD)
    assert old.held and old.pose == (0.0, 0.0, math.pi - 0.1) and old.stamp == 1.0
    assert new.held and new.pose == (1.0, 2.0, -math.pi + 0.1) and new.stamp == 2.0


def test_extrapolation_moves_the_latest_message_by_its_twist_up_to_the_limit():
    b = OdometryBuffer(max_extrapolation=0.2)
    b.add_pose(1.0, (0.0, 0.0, 0.0), v=1.0, w=0.5)
    at = b.at(1.1, Rule.EXTRAPOLATE)
    assert not at.held and at.stamp == pytest.approx(1.1)
    assert at.pose == pytest.approx((0.1 * math.cos(0.025), 0.1 * math.sin(0.025), 0.05))
    far = b.at(5.0, Rule.EXTRAPOLATE)
    assert far.held and far.stamp == pytest.approx(1.2) and far.pose[2] == pytest.approx(0.1)


def test_latest_ignores_the_stamp_and_reports_its_own():
    at = buffer().at(123.0, Rule.LATEST)
    assert at.stamp == 2.0 and at.pose == (1.0, 2.0, -math.pi + 0.1) and not at.held
    assert OdometryBuffer().at(1.0, Rule.LATEST) is None and not OdometryBuffer()


def test_the_buffer_drops_old_and_out_of_order_messages():
    b = OdometryBuffer(keep_seconds=1.0)
    for t in (0.0, 0.5, 1.0, 1.5, 2.0):
        assert b.add_pose(t, (t, 0.0, 0.0))
    assert not b.add_pose(1.9, (9.0, 0.0, 0.0))  # older than the latest
    assert b.t == [1.0, 1.5, 2.0]
    assert np.allclose(b.poses_at([0.0, 1.25, 3.0])[:, 0], [1.0, 1.25, 2.0])  # vectorised, held outside


# ---------------------------------------------------------------------------- update policies
def test_nav2_gate_tests_x_and_y_separately_in_the_odom_frame_strictly():
    gate = Nav2MotionGate(update_min_d=0.25, update_min_a=0.2)
    assert not gate.moved((0, 0, 0), (0.2, 0.2, 0.0))  # 0.28 m diagonally, but each axis < 0.25
    assert gate.moved((0, 0, 0), (0.0, 0.26, 0.0))
    assert not gate.moved((0, 0, 0), (0.25, 0.0, 0.0))  # not more than update_min_d
    assert gate.moved((0, 0, 0.0), (0, 0, -0.21))
    assert not gate.moved((0, 0, 3.1), (0, 0, -3.1))  # 0.08 rad across +-pi, not 6.2 rad the long way


def test_travel_gate_is_the_grid_methods_distance_rule_inclusive():
    gate = TravelGate(min_travel_distance=0.25, min_travel_angle=0.2)
    assert gate.moved((0.2, 0.2, 0.0))  # hypot 0.28 >= 0.25 (nav2's gate says no)
    assert gate.moved((0.25, 0.0, 0.0)) and gate.moved((0.0, 0.0, -0.2))
    assert not gate.moved((0.1, 0.1, 0.1))


def test_every_n_is_due_on_the_nth_call_after_a_reset():
    policy = EveryN(3)
    assert [policy.due() for _ in range(7)] == [False, False, True, False, False, True, False]
    policy.reset()
    assert [policy.due() for _ in range(3)] == [False, False, True]


# ---------------------------------------------------------------------------- sensor mount
def test_a_mount_from_the_parameters_wins_over_tf_static():
    mount = SensorMount((0.1, 0.0, 0.0), given=False)
    assert not mount.on_static_transform("base_footprint", "camera_link", 0.3, 0.0, 0.0)
    assert mount.on_static_transform("base_footprint", "laser_link", 0.18, 0.01, 0.02)
    assert mount.pose == (0.18, 0.01, 0.02)
    given = SensorMount((0.1, 0.0, 0.0), given=True)
    assert not given.on_static_transform("base_footprint", "laser_link", 0.18, 0.0, 0.0)
    assert given.pose == (0.1, 0.0, 0.0)


# ---------------------------------------------------------------------------- parameters
from stack.core.params import PATH, POSITIVE, Param, at_least, between, resolve  # noqa: E402
from stack.localizer import StackConfigError  # noqa: E402

TABLE = {
    "cell_size": Param(0.1, unit="m", doc="grid cell", check=POSITIVE),
    "peaks": Param(4, doc="peaks per state", check=at_least(1, "an integer >= 1")),
    "floor": Param(1e-3, doc="likelihood floor", check=between(0, 1, open_lo=True, open_hi=True)),
    "min_travel_angle": Param(None, float, unit="rad", doc="default: the heading step"),
    "landmarks": Param(None, PATH, required=True, doc="the text landmark map"),
}


def test_the_resolver_fills_defaults_converts_and_records_what_was_given():
    p = resolve("m", TABLE, {"cell_size": 1, "landmarks": "x.yaml"})
    assert p == {"cell_size": 1.0, "peaks": 4, "floor": 1e-3, "min_travel_angle": None, "landmarks": "x.yaml"}
    assert isinstance(p["cell_size"], float) and p.given == {"cell_size", "landmarks"}
    base = resolve("m", TABLE, {"peaks": 2, "landmarks": "a"}, where="file.yaml: ")
    over = resolve("m", TABLE, {"peaks": 3}, base=base)
    assert over["peaks"] == 3 and over["landmarks"] == "a" and over.given == {"peaks", "landmarks"}


@pytest.mark.parametrize("given,message", [
    ({"cell_sise": 0.1}, "stack.params.cell_sise: unknown parameter for method 'm' (did you mean 'cell_size'?); "
                         "allowed: cell_size, floor, landmarks, min_travel_angle, peaks"),
    ({"cell_size": "0.1"}, "stack.params.cell_size: must be a number, got '0.1'"),
    ({"cell_size": True}, "stack.params.cell_size: must be a number, got True"),
    ({"cell_size": float("nan")}, "stack.params.cell_size: must be a number, got nan"),
    ({"cell_size": -0.1}, "stack.params.cell_size: must be a positive number, got -0.1"),
    ({"peaks": 2.0}, "stack.params.peaks: must be an integer, got 2.0"),
    ({"peaks": 0}, "stack.params.peaks: must be an integer >= 1, got 0"),
    ({"floor": 1.0}, "stack.params.floor: must be in (0, 1), got 1.0"),
    ({"min_travel_angle": None}, "stack.params.min_travel_angle: must be a number, got None"),
    ({"landmarks": 5}, "stack.params.landmarks: must be a file path, got 5"),
    ({}, "stack.params.landmarks: required for method 'm': the text landmark map"),
])
def test_the_resolver_refuses_in_one_format_naming_the_parameter(given, message):
    if given:  # all but the last case give the required parameter
        given = {"landmarks": "x.yaml", **given}
    with pytest.raises(StackConfigError) as err:
        resolve("m", TABLE, given)
    assert str(err.value) == message


def test_every_method_declares_its_parameters_with_the_core():
    from stack.amcl.params import TABLE as AMCL
    from stack.dead_reckoning import PARAMS as DR
    from stack.grid.angle_histogram import BASIC, COMMON, SFML
    from stack.grid.markov import PARAMS as MARKOV
    from stack.text.text_mcl import PARAMS as TEXT_MCL
    for table in (AMCL, DR, COMMON, BASIC, SFML, MARKOV, TEXT_MCL):
        assert all(isinstance(p, Param) and p.doc for p in table.values())
    # one name, one meaning: nav2's gate and beam-model keys are AMCL's alone
    for key in ("update_min_d", "update_min_a", "z_hit", "sigma_hit", "lambda_short"):
        assert key in AMCL and key not in MARKOV and key not in COMMON
