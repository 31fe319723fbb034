"""Fixed-layout reads of the message types a bag holds most of: the ground truth's
geometry_msgs/msg/PoseStamped (100 Hz in a twin bag), /tf's tf2_msgs/msg/TFMessage,
/odom's nav_msgs/msg/Odometry and /scan's sensor_msgs/msg/LaserScan, and of the largest
one, /map's nav_msgs/msg/OccupancyGrid (its cells as one int8 array, not a list of ints).

The first two are decoded straight into flat tuples (`StampedPose`, `Transform`), the values
`harness.trace.source` takes from them, Odometry straight into the stack's
`stack.msgs.Odometry` (what `reader.to_odometry` makes of rosbags' message), LaserScan straight
into `stack.msgs.LaserScan` (what `reader.to_laser_scan` makes of it), without the
nested message objects a general CDR deserializer makes (rosbags builds six per
PoseStamped; making them, not unpacking the bytes, is what decoding costs:
docs/amcl_speed.md). The layouts are those of ROS 2's CDR
(XCDR1, little endian), offsets counted after the 4-byte encapsulation header, each
primitive aligned to its size:

    PoseStamped: int32 sec, uint32 nanosec, string frame_id (uint32 length n counting the
                 NUL, n bytes), pad to 8, float64 position x y z, orientation x y z w
    TFMessage:   uint32 count, then count x TransformStamped: pad to 4, int32 sec,
                 uint32 nanosec, string frame_id, pad to 4, string child_frame_id, pad to 8,
                 float64 translation x y z, rotation x y z w
    Odometry:    int32 sec, uint32 nanosec, string frame_id, pad to 4, string
                 child_frame_id, pad to 8, float64 pose (7), pose covariance (36), twist
                 linear x y z, angular x y z, twist covariance (36)
    LaserScan:   int32 sec, uint32 nanosec, string frame_id, pad to 4, float32 angle_min,
                 angle_max, angle_increment, time_increment, scan_time, range_min,
                 range_max, uint32 n, n float32 ranges, uint32 m, m float32 intensities
    OccupancyGrid: int32 sec, uint32 nanosec, string frame_id, pad to 4, int32 sec, uint32
                 nanosec (map_load_time), float32 resolution, uint32 width, height, pad to 8,
                 float64 origin position x y z, orientation x y z w, uint32 n, n int8 cells

A message these reads do not cover (big-endian encapsulation, a length that does not
match the layout: more than 3 bytes left over or too few) is handed to the general
deserializer given (rosbags'), which decodes it or raises as before; its result is turned
into the same tuples. tests/test_fixed_layout.py holds both reads equal to rosbags'.
"""

from __future__ import annotations

import struct
from typing import NamedTuple

import numpy as np

from stack.msgs import (Header, LaserScan, Odometry, Point, Pose, PoseWithCovariance, Quaternion, Time, Twist,
                        TwistWithCovariance, Vector3)

POSE_STAMPED = "geometry_msgs/msg/PoseStamped"
TF_MESSAGE = "tf2_msgs/msg/TFMessage"
ODOMETRY = "nav_msgs/msg/Odometry"
LASER_SCAN = "sensor_msgs/msg/LaserScan"
OCCUPANCY_GRID = "nav_msgs/msg/OccupancyGrid"

_HEAD = struct.Struct("<iII")  # sec, nanosec, string length
_U32 = struct.Struct("<I")
_POSE = struct.Struct("<7d")
_TWIST = struct.Struct("<6d")
_SCAN = struct.Struct("<7fI")  # the seven float32 fields and the ranges' count
_MAP_INFO = struct.Struct("<iIfII")  # map_load_time sec, nanosec, resolution, width, height


class StampedPose(NamedTuple):
    """A PoseStamped's values: header stamp and frame, position, orientation (x, y, z, w)."""

    sec: int
    nanosec: int
    frame_id: str
    position: tuple[float, float, float]
    orientation: tuple[float, float, float, float]


class Transform(NamedTuple):
    """A TransformStamped's values: header stamp, parent and child frame, translation, rotation."""

    sec: int
    nanosec: int
    frame_id: str
    child_frame_id: str
    translation: tuple[float, float, float]
    rotation: tuple[float, float, float, float]


class MapInfo(NamedTuple):
    """A nav_msgs/MapMetaData's values (origin as a stack.msgs.Pose)."""

    map_load_time: Time
    resolution: float
    width: int
    height: int
    origin: Pose


class GridMessage(NamedTuple):
    """A nav_msgs/OccupancyGrid's values, as source.to_occupancy_grid reads them (data: int8)."""

    header: Header
    info: MapInfo
    data: np.ndarray


class _Mismatch(Exception):
    """The bytes do not follow the layout: the general deserializer decides."""


def _string(data, pos: int) -> tuple[str, int]:
    (n,) = _U32.unpack_from(data, pos)
    pos += 4
    if n == 0 or pos + n > len(data) or data[pos + n - 1] != 0:
        raise _Mismatch
    return bytes(data[pos:pos + n - 1]).decode(), pos + n


def _end(data, pos: int) -> None:
    if not len(data) - 3 <= pos <= len(data):  # rosbags allows up to 3 bytes of padding after the message
        raise _Mismatch


def _pose_stamped(data) -> StampedPose:
    body = memoryview(data)[4:]
    sec, nanosec, n = _HEAD.unpack_from(body, 0)
    if n == 0 or 12 + n > len(body) or body[12 + n - 1] != 0:
        raise _Mismatch
    frame = bytes(body[12:12 + n - 1]).decode()
    pos = (12 + n + 7) & ~7
    v = _POSE.unpack_from(body, pos)
    _end(body, pos + 56)
    return StampedPose(sec, nanosec, frame, v[:3], v[3:])


def _tf_message(data) -> list[Transform]:
    body = memoryview(data)[4:]
    layout = _TF_LAYOUTS.get(len(body))
    if layout is not None:
        out = _tf_by_layout(body, *layout)
        if out is not None:
            return out
    out, lengths = _tf_parsed(body)
    if len(_TF_LAYOUTS) < 64:
        _TF_LAYOUTS[len(body)] = _tf_layout(lengths)
    return out


def _tf_parsed(body) -> tuple[list[Transform], list[tuple[int, int]]]:
    """The TFMessage read field by field, and its frame names' lengths (with the NUL)."""
    (count,) = _U32.unpack_from(body, 0)
    if count > len(body) // 40:  # each transform takes at least 40 bytes: a garbage count
        raise _Mismatch
    pos, out, lengths = 4, [], []
    for _ in range(count):
        pos = (pos + 3) & ~3
        sec, nanosec = struct.unpack_from("<iI", body, pos)
        start = pos + 8
        parent, pos = _string(body, start)
        child_start = (pos + 3) & ~3
        child, pos = _string(body, child_start)
        lengths.append((len(parent.encode()) + 1, len(child.encode()) + 1))
        pos = (pos + 7) & ~7
        v = _POSE.unpack_from(body, pos)
        pos += 56
        out.append(Transform(sec, nanosec, parent, child, v[:3], v[3:]))
    _end(body, pos)
    return out, lengths


# A bag's TFMessages repeat one layout (the same frames every time): per message length, the
# layout of the last message read field by field, as one struct (pad bytes explicit), used
# for the next message of that length when its count and name lengths are those again.
_TF_LAYOUTS: dict[int, tuple[struct.Struct, int, tuple[tuple[int, int], ...]]] = {}
_NAMES: dict[bytes, str] = {}


def _tf_layout(lengths: list[tuple[int, int]]) -> tuple[struct.Struct, int, tuple[tuple[int, int], ...]]:
    fmt, pos = ["<I"], 4
    for n1, n2 in lengths:
        for size, field in ((8, "iI"),):
            pad = ((pos + 3) & ~3) - pos
            fmt.append("x" * pad + field)
            pos += pad + size
        fmt.append(f"I{n1}s")
        pos += 4 + n1
        pad = ((pos + 3) & ~3) - pos
        fmt.append("x" * pad + f"I{n2}s")
        pos += pad + 4 + n2
        pad = ((pos + 7) & ~7) - pos
        fmt.append("x" * pad + "7d")
        pos += pad + 56
    return struct.Struct("".join(fmt)), len(lengths), tuple(lengths)


def _name(raw: bytes) -> str | None:
    name = _NAMES.get(raw)
    if name is None:
        if not raw or raw[-1] != 0:
            return None
        name = raw[:-1].decode()
        if len(_NAMES) < 4096:
            _NAMES[raw] = name
    return name


def _tf_by_layout(body, layout: struct.Struct, count: int, lengths) -> list[Transform] | None:
    """The TFMessage read by a known layout, or None when its count or name lengths differ
    (then it is read field by field)."""
    v = layout.unpack_from(body, 0)
    if v[0] != count:
        return None
    out, k = [], 1
    for n1, n2 in lengths:
        sec, nanosec, m1, raw1, m2, raw2 = v[k:k + 6]
        if m1 != n1 or m2 != n2:
            return None
        parent, child = _name(raw1), _name(raw2)
        if parent is None or child is None:
            return None
        out.append(Transform(sec, nanosec, parent, child, v[k + 6:k + 9], v[k + 9:k + 13]))
        k += 13
    return out


def _odometry(data) -> Odometry:
    body = memoryview(data)[4:]
    sec, nanosec = struct.unpack_from("<iI", body, 0)
    frame, pos = _string(body, 8)
    child, pos = _string(body, (pos + 3) & ~3)
    pos = (pos + 7) & ~7
    p = _POSE.unpack_from(body, pos)
    t = _TWIST.unpack_from(body, pos + 344)
    _end(body, pos + 680)
    covariances = np.frombuffer(body, dtype="<f8", count=85, offset=pos)  # read-only, as rosbags' arrays
    return Odometry(header=Header(stamp=Time(sec=sec, nanosec=nanosec), frame_id=frame), child_frame_id=child,
                    pose=PoseWithCovariance(Pose(Point(*p[:3]), Quaternion(*p[3:])), covariances[7:43]),
                    twist=TwistWithCovariance(Twist(Vector3(*t[:3]), Vector3(*t[3:])), covariances[49:85]))


def _laser_scan(data) -> LaserScan:
    body = memoryview(data)[4:]
    sec, nanosec = struct.unpack_from("<iI", body, 0)
    frame, pos = _string(body, 8)
    pos = (pos + 3) & ~3
    *fields, n = _SCAN.unpack_from(body, pos)
    pos += 32
    if pos + 4 * n + 4 > len(body):
        raise _Mismatch
    ranges = np.frombuffer(body, dtype="<f4", count=n, offset=pos)  # read-only, as rosbags' arrays
    pos += 4 * n
    (m,) = _U32.unpack_from(body, pos)
    pos += 4
    if pos + 4 * m > len(body):
        raise _Mismatch
    intensities = np.frombuffer(body, dtype="<f4", count=m, offset=pos)
    _end(body, pos + 4 * m)
    return LaserScan(header=Header(stamp=Time(sec=sec, nanosec=nanosec), frame_id=frame), angle_min=fields[0],
                     angle_max=fields[1], angle_increment=fields[2], time_increment=fields[3], scan_time=fields[4],
                     range_min=fields[5], range_max=fields[6], ranges=ranges, intensities=intensities)


def _occupancy_grid(data) -> GridMessage:
    body = memoryview(data)[4:]
    sec, nanosec = struct.unpack_from("<iI", body, 0)
    frame, pos = _string(body, 8)
    pos = (pos + 3) & ~3
    load_sec, load_nanosec, resolution, width, height = _MAP_INFO.unpack_from(body, pos)
    pos = (pos + 20 + 7) & ~7
    o = _POSE.unpack_from(body, pos)
    (n,) = _U32.unpack_from(body, pos + 56)
    pos += 60
    if pos + n > len(body):
        raise _Mismatch
    _end(body, pos + n)
    cells = np.frombuffer(body, dtype=np.int8, count=n, offset=pos)
    return GridMessage(Header(stamp=Time(sec=sec, nanosec=nanosec), frame_id=frame),
                       MapInfo(Time(sec=load_sec, nanosec=load_nanosec), resolution, width, height,
                               Pose(Point(*o[:3]), Quaternion(*o[3:]))), cells)


def from_occupancy_grid(msg):
    """A decoded nav_msgs/msg/OccupancyGrid (any deserializer's), as it is: source.to_occupancy_grid
    reads either."""
    return msg


def from_laser_scan(msg) -> LaserScan:
    """A decoded sensor_msgs/msg/LaserScan (any deserializer's) as stack.msgs.LaserScan."""
    from .reader import to_laser_scan  # here: reader imports this module

    return to_laser_scan(msg)


def from_odometry(msg) -> Odometry:
    """A decoded nav_msgs/msg/Odometry (any deserializer's) as stack.msgs.Odometry."""
    from .reader import to_odometry  # here: reader imports this module

    return to_odometry(msg)


def from_pose_stamped(msg) -> StampedPose:
    """A decoded geometry_msgs/msg/PoseStamped (any deserializer's) as a StampedPose."""
    p, q = msg.pose.position, msg.pose.orientation
    return StampedPose(int(msg.header.stamp.sec), int(msg.header.stamp.nanosec), msg.header.frame_id,
                       (float(p.x), float(p.y), float(p.z)), (float(q.x), float(q.y), float(q.z), float(q.w)))


def from_tf_message(msg) -> list[Transform]:
    """A decoded tf2_msgs/msg/TFMessage (any deserializer's) as Transforms."""
    out = []
    for tf in msg.transforms:
        t, r = tf.transform.translation, tf.transform.rotation
        out.append(Transform(int(tf.header.stamp.sec), int(tf.header.stamp.nanosec), tf.header.frame_id,
                             tf.child_frame_id, (float(t.x), float(t.y), float(t.z)),
                             (float(r.x), float(r.y), float(r.z), float(r.w))))
    return out


FAST = {POSE_STAMPED: (_pose_stamped, from_pose_stamped), TF_MESSAGE: (_tf_message, from_tf_message),
        ODOMETRY: (_odometry, from_odometry), LASER_SCAN: (_laser_scan, from_laser_scan),
        OCCUPANCY_GRID: (_occupancy_grid, from_occupancy_grid)}


def decode(data, kind: str, deserialize):
    """Message `data` of type `kind`: a StampedPose, list[Transform], stack.msgs.Odometry,
    stack.msgs.LaserScan or GridMessage for the five types above (read by their layout, else through `deserialize(data, kind)` and
    converted), otherwise `deserialize(data, kind)` itself."""
    return decoder(kind, deserialize)(data)


def decoder(kind: str, deserialize):
    """`decode` for messages of one type, as a function of the data alone (a reader decoding
    many messages of a topic looks the type up once)."""
    reads = FAST.get(kind)
    if reads is None:
        return lambda data: deserialize(data, kind)
    fast, convert = reads

    def read(data):
        if len(data) >= 8 and data[0] == 0 and data[1] == 1:  # CDR_LE encapsulation, 00 01
            try:
                return fast(data)
            except (_Mismatch, struct.error, UnicodeDecodeError):
                pass
        return convert(deserialize(data, kind))
    return read
