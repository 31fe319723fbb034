"""ROS 2 (Humble) message definitions for the trace schemas, in ``ros2msg`` form.

Each entry is the field list of the standard message (same field names, types, order,
fixed array sizes and default values as the Humble ``.msg`` files; the comments are
ours). :func:`schema_text` concatenates a type with all the types it depends on the way
``ros2 bag record`` and mcap_ros2 do::

    <top-level definition>
    ================================================================================
    MSG: pkg/Type
    <definition>
    ...

so the MCAP schema is self-contained: Foxglove, ``ros2 bag`` and rosbags decode it
without having the ROS packages installed.
"""

from __future__ import annotations

import re
from functools import lru_cache

SEPARATOR = "=" * 80

MSG_DEFINITIONS: dict[str, str] = {
    # ------------------------------------------------------------ builtin / std
    "builtin_interfaces/msg/Time": """\
# Time since the epoch (or since the start of a simulated clock).
int32 sec
uint32 nanosec
""",
    "std_msgs/msg/Header": """\
# Stamp and coordinate frame of timestamped data.
builtin_interfaces/Time stamp
string frame_id
""",
    "std_msgs/msg/String": """\
string data
""",
    # ------------------------------------------------------------ geometry_msgs
    "geometry_msgs/msg/Point": """\
# A position in free space.
float64 x
float64 y
float64 z
""",
    "geometry_msgs/msg/Quaternion": """\
# An orientation in free space as a quaternion (identity by default).
float64 x 0
float64 y 0
float64 z 0
float64 w 1
""",
    "geometry_msgs/msg/Vector3": """\
# A direction or a free vector (not a position).
float64 x
float64 y
float64 z
""",
    "geometry_msgs/msg/Pose": """\
# Position and orientation.
Point position
Quaternion orientation
""",
    "geometry_msgs/msg/PoseStamped": """\
# A pose with a reference frame and a stamp.
std_msgs/Header header
Pose pose
""",
    "geometry_msgs/msg/PoseWithCovariance": """\
# A pose with its uncertainty: row-major 6x6 covariance over
# (x, y, z, rotation about x, rotation about y, rotation about z).
Pose pose
float64[36] covariance
""",
    "geometry_msgs/msg/PoseWithCovarianceStamped": """\
# An estimated pose with a reference frame and a stamp.
std_msgs/Header header
PoseWithCovariance pose
""",
    "geometry_msgs/msg/PoseArray": """\
# Poses sharing one frame and stamp.
std_msgs/Header header
Pose[] poses
""",
    "geometry_msgs/msg/Transform": """\
# The transform between two frames.
Vector3 translation
Quaternion rotation
""",
    "geometry_msgs/msg/TransformStamped": """\
# The transform from header.frame_id (parent) to child_frame_id.
std_msgs/Header header
string child_frame_id
Transform transform
""",
    "geometry_msgs/msg/Twist": """\
# Velocity: linear and angular parts.
Vector3 linear
Vector3 angular
""",
    "geometry_msgs/msg/TwistWithCovariance": """\
# A velocity with its row-major 6x6 covariance.
Twist twist
float64[36] covariance
""",
    # ------------------------------------------------------------ sensor_msgs
    "sensor_msgs/msg/LaserScan": """\
# One scan of a planar laser range finder. Angles in rad, times in s, ranges in m.
std_msgs/Header header
float32 angle_min
float32 angle_max
float32 angle_increment
float32 time_increment
float32 scan_time
float32 range_min
float32 range_max
float32[] ranges
float32[] intensities
""",
    "sensor_msgs/msg/Image": """\
# An uncompressed image; pixel (0, 0) is the top-left corner.
std_msgs/Header header
uint32 height
uint32 width
string encoding
uint8 is_bigendian
uint32 step
uint8[] data
""",
    "sensor_msgs/msg/CompressedImage": """\
# A compressed image; format names the codec (jpeg, png).
std_msgs/Header header
string format
uint8[] data
""",
    "sensor_msgs/msg/RegionOfInterest": """\
# A sub-window of an image (all zero: the full image).
uint32 x_offset
uint32 y_offset
uint32 height
uint32 width
bool do_rectify
""",
    "sensor_msgs/msg/CameraInfo": """\
# Calibration of a pinhole camera: intrinsics k (3x3), rectification r (3x3),
# projection p (3x4), all row-major; distortion d per distortion_model.
std_msgs/Header header
uint32 height
uint32 width
string distortion_model
float64[] d
float64[9] k
float64[9] r
float64[12] p
uint32 binning_x
uint32 binning_y
RegionOfInterest roi
""",
    # ------------------------------------------------------------ nav_msgs
    "nav_msgs/msg/Odometry": """\
# Pose in header.frame_id and twist in child_frame_id.
std_msgs/Header header
string child_frame_id
geometry_msgs/PoseWithCovariance pose
geometry_msgs/TwistWithCovariance twist
""",
    "nav_msgs/msg/MapMetaData": """\
# Geometry of an occupancy grid: cell size in m, size in cells, pose of cell (0, 0).
builtin_interfaces/Time map_load_time
float32 resolution
uint32 width
uint32 height
geometry_msgs/Pose origin
""",
    "nav_msgs/msg/OccupancyGrid": """\
# A 2D grid map, row-major from cell (0, 0); values are occupancy in [0, 100], -1 unknown.
std_msgs/Header header
MapMetaData info
int8[] data
""",
    # ------------------------------------------------------------ tf2_msgs
    "tf2_msgs/msg/TFMessage": """\
geometry_msgs/TransformStamped[] transforms
""",
}

PRIMITIVES = frozenset({
    "bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16", "uint16",
    "int32", "uint32", "int64", "uint64", "string", "wstring",
})

_ARRAY = re.compile(r"\[[^\]]*\]$")
_BOUND = re.compile(r"<=\d+$")


def _short(type_name: str) -> str:
    """'pkg/msg/Type' -> 'pkg/Type' (the form used after 'MSG:')."""
    pkg, _, name = type_name.split("/")
    return f"{pkg}/{name}"


def _field_types(type_name: str) -> list[str]:
    """Full names ('pkg/msg/Type') of the non-primitive field types of ``type_name``, in
    field order."""
    pkg = type_name.split("/")[0]
    out = []
    for line in MSG_DEFINITIONS[type_name].splitlines():
        line = line.split("#", 1)[0].strip()
        if not line:
            continue
        ftype, rest = line.split(None, 1)
        if "=" in rest.split(None, 1)[0] or rest.split(None, 1)[-1].startswith("="):
            continue  # constant
        base = _BOUND.sub("", _ARRAY.sub("", ftype))
        if base in PRIMITIVES:
            continue
        if "/" in base:
            dep_pkg, dep_name = base.split("/")[0], base.split("/")[-1]
        else:
            dep_pkg, dep_name = pkg, base
        out.append(f"{dep_pkg}/msg/{dep_name}")
    return out


@lru_cache(maxsize=None)
def dependencies(type_name: str) -> tuple[str, ...]:
    """Every type ``type_name`` depends on, directly or not, depth first in order of first
    use, each once."""
    if type_name not in MSG_DEFINITIONS:
        raise KeyError(f"no message definition for {type_name!r}")
    seen: list[str] = []

    def visit(name: str) -> None:
        for dep in _field_types(name):
            if dep not in MSG_DEFINITIONS:
                raise KeyError(f"{name} depends on {dep}, which has no definition")
            if dep not in seen:
                seen.append(dep)
                visit(dep)

    visit(type_name)
    return tuple(seen)


@lru_cache(maxsize=None)
def schema_text(type_name: str) -> str:
    """The concatenated ros2msg schema of ``type_name`` ('pkg/msg/Type')."""
    parts = [MSG_DEFINITIONS[type_name]]
    for dep in dependencies(type_name):
        parts.append(f"{SEPARATOR}\nMSG: {_short(dep)}\n{MSG_DEFINITIONS[dep]}")
    return "".join(parts)


__all__ = ["MSG_DEFINITIONS", "SEPARATOR", "dependencies", "schema_text"]
