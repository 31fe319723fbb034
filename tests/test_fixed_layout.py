"""harness.trace.fixed_layout reads PoseStamped, TFMessage, Odometry and LaserScan as rosbags' CDR
deserializer does (Odometry and LaserScan: as reader.to_odometry / to_laser_scan make them of rosbags' message;
docs/amcl_speed.md): the same values for every message of a recorded twin bag and for
messages made to stress the layout (frame names of every length mod 8, several transforms,
padding after the message), and what it does not cover (big-endian, bytes that do not fit)
goes through rosbags, which decodes or refuses it as before."""

from __future__ import annotations

import math

import numpy as np
import pytest
from mcap.reader import make_reader
from rosbags.serde import SerdeError
from rosbags.typesys import Stores, get_typestore

from harness.trace import fixed_layout as fl
from stack.msgs import LaserScan, Odometry

TS = get_typestore(Stores.ROS2_HUMBLE)
T = TS.types


def _header(sec, nanosec, frame):
    return T["std_msgs/msg/Header"](stamp=T["builtin_interfaces/msg/Time"](sec=sec, nanosec=nanosec), frame_id=frame)


def _pose_stamped(frame: str, k: int):
    return T[fl.POSE_STAMPED](
        header=_header(-3 + k, 999_999_999 - k, frame),
        pose=T["geometry_msgs/msg/Pose"](position=T["geometry_msgs/msg/Point"](x=1.5 + k, y=-2e-300, z=math.pi),
                                         orientation=T["geometry_msgs/msg/Quaternion"](x=0.1, y=-0.2, z=0.3, w=0.9)))


def _tf_message(frames: list[tuple[str, str]]):
    return T[fl.TF_MESSAGE](transforms=[T["geometry_msgs/msg/TransformStamped"](
        header=_header(k, 17 * k, parent), child_frame_id=child,
        transform=T["geometry_msgs/msg/Transform"](
            translation=T["geometry_msgs/msg/Vector3"](x=k + 0.25, y=-1.0, z=1e-9),
            rotation=T["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=math.sin(k), w=math.cos(k))))
        for k, (parent, child) in enumerate(frames)])


def _odometry(frame: str, child: str, k: int):
    cov = np.arange(36, dtype=np.float64) * (0.5 + k) - 3.0
    return T[fl.ODOMETRY](
        header=_header(k, 123 + k, frame), child_frame_id=child,
        pose=T["geometry_msgs/msg/PoseWithCovariance"](pose=_pose_stamped("", k).pose, covariance=cov),
        twist=T["geometry_msgs/msg/TwistWithCovariance"](
            twist=T["geometry_msgs/msg/Twist"](linear=T["geometry_msgs/msg/Vector3"](x=0.5, y=-1e-12, z=k),
                                               angular=T["geometry_msgs/msg/Vector3"](x=0.0, y=2.0, z=-0.25)),
            covariance=-cov[::-1].copy()))


def _laser_scan(frame: str, k: int):
    ranges = np.array([0.5 + k, np.inf, np.nan, -0.0, 7.25e-3, 12.0][:k % 7], dtype=np.float32)
    return T[fl.LASER_SCAN](header=_header(k, 77 * k, frame), angle_min=-math.pi, angle_max=math.pi - 0.1,
                            angle_increment=2 * math.pi / 800, time_increment=1e-4, scan_time=0.1, range_min=0.15,
                            range_max=12.0 + k, ranges=ranges, intensities=ranges[::-1] * 3)


def _expected(data, kind):
    msg = TS.deserialize_cdr(data, kind)
    return {fl.POSE_STAMPED: fl.from_pose_stamped, fl.TF_MESSAGE: fl.from_tf_message,
            fl.ODOMETRY: fl.from_odometry, fl.LASER_SCAN: fl.from_laser_scan,
            fl.OCCUPANCY_GRID: fl.from_occupancy_grid}[kind](msg)


def _same(a, b) -> bool:
    if hasattr(a, "info"):  # an OccupancyGrid, as the replay takes it: through source.to_occupancy_grid
        from harness.trace.source import to_occupancy_grid

        ga, gb = to_occupancy_grid(a), to_occupancy_grid(b)
        return ((a.header.stamp.sec, a.header.stamp.nanosec, a.header.frame_id)
                == (b.header.stamp.sec, b.header.stamp.nanosec, b.header.frame_id)
                and (a.info.width, a.info.height, a.info.resolution) == (b.info.width, b.info.height, b.info.resolution)
                and (ga.resolution, ga.origin) == (gb.resolution, gb.origin)
                and ga.data.dtype == gb.data.dtype and np.array_equal(ga.data, gb.data))
    if isinstance(a, LaserScan):
        fields = ("header", "angle_min", "angle_max", "angle_increment", "time_increment", "scan_time", "range_min",
                  "range_max")
        return (isinstance(b, LaserScan) and all(getattr(a, f) == getattr(b, f) for f in fields)
                and all(type(getattr(a, f)) is type(getattr(b, f)) for f in fields)
                and all(x.dtype == y.dtype and x.tobytes() == y.tobytes()
                        for x, y in ((a.ranges, b.ranges), (a.intensities, b.intensities))))
    if not isinstance(a, Odometry):
        return a == b
    return (isinstance(b, Odometry) and (a.header, a.child_frame_id, a.pose.pose, a.twist.twist)
            == (b.header, b.child_frame_id, b.pose.pose, b.twist.twist)
            and all(x.dtype == y.dtype and x.shape == (36,) and np.array_equal(x, y)
                    for x, y in ((a.pose.covariance, b.pose.covariance), (a.twist.covariance, b.twist.covariance))))


FRAMES = ["", "m", "map", "map_0", "odom_12", "base_link", "laser_frame_x", "ünïcode"]


@pytest.mark.parametrize("frame", FRAMES)
def test_pose_stamped_is_read_as_rosbags_reads_it(frame):
    data = bytes(TS.serialize_cdr(_pose_stamped(frame, len(frame)), fl.POSE_STAMPED))
    got = fl.decode(data, fl.POSE_STAMPED, TS.deserialize_cdr)
    assert got == _expected(data, fl.POSE_STAMPED) and got.frame_id == frame
    for pad in (b"\0", b"\0\0\0"):  # rosbags allows up to 3 bytes after the message
        assert fl.decode(data + pad, fl.POSE_STAMPED, TS.deserialize_cdr) == got


@pytest.mark.parametrize("count", [0, 1, 3])
def test_tf_message_is_read_as_rosbags_reads_it(count):
    frames = [(FRAMES[(k + 2) % len(FRAMES)], FRAMES[(3 * k + 5) % len(FRAMES)]) for k in range(count)]
    data = bytes(TS.serialize_cdr(_tf_message(frames), fl.TF_MESSAGE))
    got = fl.decode(data, fl.TF_MESSAGE, TS.deserialize_cdr)
    assert got == _expected(data, fl.TF_MESSAGE) and len(got) == count


@pytest.mark.parametrize("frame", FRAMES)
def test_odometry_is_read_as_rosbags_and_to_odometry_make_it(frame):
    for child in ("", "base_footprint", frame + "_x"):
        data = bytes(TS.serialize_cdr(_odometry(frame, child, len(child)), fl.ODOMETRY))
        got = fl.decode(data, fl.ODOMETRY, TS.deserialize_cdr)
        assert _same(got, _expected(data, fl.ODOMETRY)) and got.child_frame_id == child
        assert _same(fl.decode(data + b"\0\0\0", fl.ODOMETRY, TS.deserialize_cdr), got)


@pytest.mark.parametrize("frame", FRAMES)
def test_laser_scan_is_read_as_rosbags_and_to_laser_scan_make_it(frame):
    for k in range(7):  # 0 .. 6 ranges
        data = bytes(TS.serialize_cdr(_laser_scan(frame, k + len(frame)), fl.LASER_SCAN))
        got = fl.decode(data, fl.LASER_SCAN, TS.deserialize_cdr)
        assert isinstance(got, LaserScan) and got.header.frame_id == frame
        assert _same(got, _expected(data, fl.LASER_SCAN))
        for pad in (b"\0", b"\0\0\0"):
            assert _same(fl.decode(data + pad, fl.LASER_SCAN, TS.deserialize_cdr), got)


def _occupancy_grid(frame: str, width: int, height: int):
    cells = (np.arange(width * height) % 103 - 1).clip(-1, 100).astype(np.int8)
    info = T["nav_msgs/msg/MapMetaData"](map_load_time=T["builtin_interfaces/msg/Time"](sec=3, nanosec=9),
                                         resolution=0.05, width=width, height=height,
                                         origin=_pose_stamped("", width).pose)
    info.origin.orientation = T["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.0, w=1.0)
    return T[fl.OCCUPANCY_GRID](header=_header(7, 11, frame), info=info, data=cells)


@pytest.mark.parametrize("frame", FRAMES)
def test_occupancy_grid_is_read_as_rosbags_reads_it(frame):
    for width, height in ((1, 1), (3, 5), (17, 2), (64, 33)):
        data = bytes(TS.serialize_cdr(_occupancy_grid(frame, width, height), fl.OCCUPANCY_GRID))
        got = fl.decode(data, fl.OCCUPANCY_GRID, TS.deserialize_cdr)
        assert isinstance(got, fl.GridMessage) and got.header.frame_id == frame
        assert _same(got, _expected(data, fl.OCCUPANCY_GRID))


@pytest.mark.parametrize("kind", [fl.POSE_STAMPED, fl.TF_MESSAGE, fl.ODOMETRY, fl.LASER_SCAN, fl.OCCUPANCY_GRID])
def test_what_the_layout_does_not_cover_goes_through_rosbags(kind):
    msg = {fl.POSE_STAMPED: _pose_stamped("map", 1), fl.TF_MESSAGE: _tf_message([("odom", "base_footprint")]),
           fl.ODOMETRY: _odometry("odom", "base_link", 2), fl.LASER_SCAN: _laser_scan("laser", 5),
           fl.OCCUPANCY_GRID: _occupancy_grid("map", 9, 4)}[kind]
    big = bytes(TS.serialize_cdr(msg, kind, little_endian=False))
    assert _same(fl.decode(big, kind, TS.deserialize_cdr), _expected(big, kind))
    data = bytes(TS.serialize_cdr(msg, kind))
    for bad in (data[:-8], data + b"\0" * 4, data[:4] + b"\xff" * (len(data) - 4)):
        with pytest.raises(SerdeError):  # rosbags' refusal, as before
            fl.decode(bad, kind, TS.deserialize_cdr)


def test_every_pose_stamped_and_tf_message_of_a_recorded_bag(recorded_drive):
    seen = dict.fromkeys(fl.FAST, 0)
    with open(recorded_drive.trace, "rb") as f:
        for schema, _, message in make_reader(f).iter_messages():
            if schema.name in seen:
                seen[schema.name] += 1
                got = fl.decode(message.data, schema.name, TS.deserialize_cdr)
                assert _same(got, _expected(message.data, schema.name))
    assert seen[fl.POSE_STAMPED] > 100 and seen[fl.TF_MESSAGE] > 10 and seen[fl.ODOMETRY] > 10
    assert seen[fl.LASER_SCAN] > 10


def test_tf_messages_read_by_a_remembered_layout_are_read_as_field_by_field():
    """The layout of the last TFMessage of a length is reused for the next of that length only
    when its count and frame-name lengths are those again: messages of one length with other
    names, other name lengths (the same total) or another count read as rosbags reads them."""
    fl._TF_LAYOUTS.clear()
    cases = [[("ab", "cdef")], [("abcd", "ef")], [("ab", "cdef")], [("xy", "zzzz")], [("a", "b"), ("c", "d")],
             [("odom", "base_footprint"), ("base_link", "wheel_left_link")],
             [("odom", "base_footprint"), ("base_link", "wheel_rightlink")],
             [("odom", "base_footprint"), ("base_link", "wheel_left_link")]]
    for frames in cases:
        data = bytes(TS.serialize_cdr(_tf_message(frames), fl.TF_MESSAGE))
        assert fl.decode(data, fl.TF_MESSAGE, TS.deserialize_cdr) == _expected(data, fl.TF_MESSAGE)
    assert fl._TF_LAYOUTS  # the layouts were remembered and used
