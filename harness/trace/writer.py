"""Write a run's trace as a rosbag2 bag directory (a path not ending in ``.mcap``) or one
MCAP file, which Foxglove and the ROS 2 tools open as is (docs/traces.md).

The MCAP follows what ``ros2 bag record -s mcap`` writes: profile ``ros2``, message
encoding ``cdr``, schema encoding ``ros2msg`` with the standard ROS 2 (Humble) message
definitions (:mod:`harness.trace.msg_definitions`), each channel's offered QoS in its
metadata; a bag directory adds metadata.yaml (:mod:`harness.trace.rosbag2`). Encoding is
done by ``mcap_ros2.writer.Writer``.

A trace is written beside its target as ``<name>.partial`` (a bag: the directory) and renamed into place only
when it is finished, under the target's claim (``<name>.lock``): the rules of every
output file, in :mod:`harness.trace.outputs`. A second writer of the same target, in this
process or another, fails with :class:`~harness.trace.outputs.OutputError`.

A trace must survive the run that writes it:

- ``close()`` runs from ``__exit__`` whatever ended the block, and also when the writer
  is garbage-collected or the interpreter exits without it having been closed;
- every finished chunk goes straight to the operating system (no user-space buffer), so
  a process killed with SIGKILL loses at most the chunk being filled (``chunk_size``
  bytes of messages) and leaves ``<name>.partial`` (the next writer of the target
  replaces it); :func:`harness.trace.reader.read_trace` reads such a file up to the
  damage;
- a write that fails (ENOSPC, EIO, ...) raises :class:`OutputError` naming the target;
  the partial file is removed and the target left as it was;
- :func:`install_signal_handlers` turns SIGTERM and SIGINT into exceptions for the
  duration of a run, so the ``with`` block still finishes the file.

Every log time is the message's own stamp (never the wall clock), so the same inputs
give a byte-identical file.
"""

from __future__ import annotations

import contextlib
import logging
import os
import signal
import threading
import weakref
from pathlib import Path
from typing import Any
from collections.abc import Iterable, Sequence

import cv2
import numpy as np

from stack.msgs import CameraInfo, Image, LaserScan, Odometry, PoseWithCovariance, Time

from . import ros_dicts as ros
from .outputs import OutputError, claim_output, describe_os_error, unlink_quietly, write_all

log = logging.getLogger(__name__)

# topic -> ROS 2 type of every topic the writer produces
TOPICS: dict[str, str] = {
    "/scan": "sensor_msgs/msg/LaserScan",
    "/odom": "nav_msgs/msg/Odometry",
    "/camera/image_raw/compressed": "sensor_msgs/msg/CompressedImage",
    "/camera/image_raw": "sensor_msgs/msg/Image",
    "/camera/camera_info": "sensor_msgs/msg/CameraInfo",
    "/ground_truth": "geometry_msgs/msg/PoseStamped",
    "/amcl_pose": "geometry_msgs/msg/PoseWithCovarianceStamped",
    "/initialpose": "geometry_msgs/msg/PoseWithCovarianceStamped",
    "/particle_cloud": "nav2_msgs/msg/ParticleCloud",
    "/tf": "tf2_msgs/msg/TFMessage",
    "/tf_static": "tf2_msgs/msg/TFMessage",
    "/localizer/tf": "tf2_msgs/msg/TFMessage",
    "/map": "nav_msgs/msg/OccupancyGrid",
    "/events": "std_msgs/msg/String",
    "/rosout": "rcl_interfaces/msg/Log",
    "/localizer/status": "std_msgs/msg/String",
    "/localizer/hypotheses": "std_msgs/msg/Float64",
    "/localizer/best_probability": "std_msgs/msg/Float64",
    "/twin/position_error": "std_msgs/msg/Float64",
    "/twin/heading_error": "std_msgs/msg/Float64",
    "/robot_description": "std_msgs/msg/String",
    "/joint_states": "sensor_msgs/msg/JointState",
    "/world_markers": "visualization_msgs/msg/MarkerArray",
}
NUMBER_TOPICS = ("/localizer/hypotheses", "/localizer/best_probability", "/twin/position_error",
                 "/twin/heading_error")
LOG_LEVELS = {"debug": 10, "info": 20, "warn": 30, "error": 40, "fatal": 50}  # rcl_interfaces/msg/Log

_COMPRESSION = ("lz4", "none", "zstd")  # mcap.writer.CompressionType's, by name
rosbag2 = Ros2Writer = CompressionType = schema_text = None  # bound by _import_writing()


def _import_writing() -> None:
    """Import what writing takes (mcap's and mcap_ros2's writers, rosbags through
    harness.trace.rosbag2 and msg_definitions) when the first TraceWriter is made, not with
    this module: a replay imports it for install_signal_handlers only (docs/amcl_speed.md)."""
    global rosbag2, Ros2Writer, CompressionType, schema_text
    if rosbag2 is None:
        from mcap.writer import CompressionType
        from mcap_ros2.writer import Writer as Ros2Writer

        from . import rosbag2
        from .msg_definitions import schema_text


class TraceClosedError(RuntimeError):
    """A message was written to a :class:`TraceWriter` that is already closed."""


class _PartialFile:
    """What the MCAP writer writes to: ``<name>.partial`` under the target's claim, every
    write straight to the file descriptor, renamed to the target by :func:`_finish`.

    mcap's Writer hands the stream one record group at a time (the header, then each
    finished chunk and its message indexes, then the summary), so this costs a few
    system calls per chunk and leaves nothing in user-space buffers for a SIGKILL to
    lose. Deliberately not an ``io.RawIOBase``: mcap would wrap one in a BufferedWriter.
    A failed write raises :class:`OutputError` and marks the file ``failed``.
    """

    def __init__(self, path: Path):
        self.path = path
        self.claim = claim_output(path)
        self.directory = path.suffix != ".mcap"  # a rosbag2 bag directory (harness.trace.rosbag2)
        self.metadata_yaml = ""  # the directory's metadata.yaml, set before end(complete=True)
        try:
            if self.claim.writing:
                raise OutputError(f"{path}: already being written by this process")
            file = (rosbag2.prepare_directory(self.claim.partial, self.claim.target) if self.directory
                    else self.claim.partial)
            try:
                self.fd = os.open(file, os.O_WRONLY | os.O_CREAT | os.O_TRUNC | os.O_CLOEXEC, 0o644)
            except OSError as err:
                raise OutputError(f"{path}: cannot create {file}: {describe_os_error(err)}") from err
        except BaseException:
            self.claim.release()
            raise
        self.claim.writing = True
        self.failed: OSError | None = None
        self.closed = False

    def write(self, data) -> int:
        try:
            write_all(self.fd, data)
        except OSError as err:
            self.failed = err
            raise OutputError(f"{self.path}: cannot write the trace: {describe_os_error(err)}") from err
        return len(data)

    def tell(self) -> int:
        return os.lseek(self.fd, 0, os.SEEK_CUR)

    def flush(self) -> None:
        pass

    def fsync(self) -> None:
        os.fsync(self.fd)

    def end(self, complete: bool) -> None:
        """Close the file; rename it into place when ``complete``, else remove it when a
        write failed (an unfinished but undamaged file stays as ``<name>.partial``);
        release the claim."""
        if self.closed:
            return
        self.closed = True
        try:
            try:
                if complete:
                    os.fsync(self.fd)
            finally:
                os.close(self.fd)
            if complete and self.directory:
                rosbag2.finish_directory(self.claim.partial, self.claim.target, self.metadata_yaml)
            elif complete:
                os.replace(self.claim.partial, self.claim.target)
            elif self.failed is not None:
                self._remove()
        except OSError as err:
            self._remove()
            raise OutputError(f"{self.path}: cannot finish the trace: {describe_os_error(err)}") from err
        finally:
            self.claim.writing = False
            self.claim.release()

    def _remove(self) -> None:
        if self.directory:
            rosbag2.remove_directory(self.claim.partial)
        else:
            unlink_quietly(self.claim.partial)


class _Tally:
    """What metadata.yaml says of the messages written: each topic's type and count, the
    first and last log time."""

    def __init__(self) -> None:
        self.types: dict[str, str] = {}
        self.counts: dict[str, int] = {}
        self.start_ns: int | None = None
        self.end_ns = 0

    def add(self, topic: str, type_name: str, log_time: int) -> None:
        self.types.setdefault(topic, type_name)
        self.counts[topic] = self.counts.get(topic, 0) + 1
        self.start_ns = log_time if self.start_ns is None else min(self.start_ns, log_time)
        self.end_ns = max(self.end_ns, log_time)

    def information(self, file_name: str) -> dict:
        return rosbag2.bagfile_information(file_name, self.types, self.counts, self.start_ns or 0, self.end_ns)


def _finish(ros2_writer: Ros2Writer, file: _PartialFile, tally: _Tally) -> None:
    """Finish the MCAP (summary, indexes, footer), close the file and rename it into place
    (a bag directory: its metadata.yaml written first, and also stored in the MCAP as
    rosbag2 does, metadata record ``rosbag2``); used by close() and, for a writer never
    closed, by its finalizer (garbage collection, interpreter exit). After a failed write
    nothing more is written and the partial file is removed; if finishing raises anything
    else the file stays as ``<name>.partial``."""
    complete = False
    try:
        if file.failed is None:
            if file.directory:
                info = tally.information(rosbag2.storage_name(file.claim.target))
                inner = rosbag2.metadata_text(info["rosbag2_bagfile_information"])
                ros2_writer.add_metadata("rosbag2", {"serialized_metadata": inner})
                file.metadata_yaml = rosbag2.metadata_text(info)
            ros2_writer.finish()
            complete = True
    finally:
        file.end(complete)


class TraceWriter:
    """Writes one trace (an MCAP file) of a run.

    >>> with install_signal_handlers(), TraceWriter("run.mcap") as trace:   # doctest: +SKIP
    ...     trace.scan(scan); trace.odometry(odom); trace.event(0.0, '{"kind": "start"}')

    The file is written at ``partial_path`` (``<path>.partial``) and renamed to ``path``
    by close(); opening raises :class:`OutputError` when ``path`` cannot be written or is
    being written by another writer. ``chunk_size`` bounds what a SIGKILL can lose
    (messages are buffered in memory until a chunk of that many bytes is complete). ``compression`` is "zstd" (default, what
    ``ros2 bag`` uses), "lz4" or "none". ``jpeg_quality`` applies to compressed images.
    """

    def __init__(self, path, *, chunk_size: int = 256 * 1024, compression: str = "zstd",
                 jpeg_quality: int = 90):
        if chunk_size <= 0:
            raise ValueError(f"chunk_size must be positive, got {chunk_size}")
        if compression not in _COMPRESSION:
            raise ValueError(f"compression must be one of {sorted(_COMPRESSION)}, "
                             f"got {compression!r}")
        _import_writing()
        self.path = Path(path)
        self.jpeg_quality = int(jpeg_quality)
        self._lock = threading.RLock()
        self._closing = False   # close() started: no more messages
        self._finishing = False  # close() is writing the summary right now
        self._busy_thread: int | None = None  # thread inside write() or close()
        self._deferred: BaseException | None = None  # a signal's exception, raised after write()
        self._stream = _PartialFile(self.path)  # OutputError when the path cannot be written
        self.partial_path = self._stream.claim.partial
        try:
            self._writer = Ros2Writer(self._stream, chunk_size=chunk_size,
                                      compression=CompressionType[compression.upper()])
        except BaseException:
            self._stream.end(complete=False)
            self._stream._remove()
            raise
        self._schemas: dict[str, Any] = {}
        self._sequence: dict[str, int] = {}
        self._tally = _Tally()
        self.message_counts = self._tally.counts  # topic -> messages written
        # When set (seconds), messages are logged at this receive time rather than at their
        # header stamp, as a recorder logs them; a scan's stamp is its first beam, 100 ms
        # before the driver delivers it, and replay must deliver it when it was delivered.
        self.receive_time: float | None = None
        self._finalizer = weakref.finalize(self, _finish, self._writer, self._stream, self._tally)
        _OPEN_WRITERS.add(self)

    # ------------------------------------------------------------------ lifecycle
    def __enter__(self) -> TraceWriter:
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        self.close()

    def __repr__(self) -> str:
        state = "closed" if self.closed else "open"
        return f"TraceWriter({str(self.path)!r}, {state}, {self.message_count} messages)"

    @property
    def closed(self) -> bool:
        """True once close() has started (no more messages are accepted)."""
        return self._closing

    @property
    def message_count(self) -> int:
        return sum(self.message_counts.values())

    def close(self) -> None:
        """Finish the file (last chunk, summary, indexes, footer), close it and rename it
        from ``partial_path`` to ``path``. Safe to call more than once; later calls do
        nothing. Raises :class:`OutputError` when the file cannot be finished (the
        partial file is then removed and ``path`` left as it was)."""
        with self._lock:
            if self._closing:
                return
            self._closing = True
            self._finishing = True
            self._busy_thread = threading.get_ident()
            try:
                self._finalizer()  # runs _finish exactly once
            finally:
                self._finishing = False
                self._busy_thread = None
                _OPEN_WRITERS.discard(self)

    def flush(self, fsync: bool = False) -> None:
        """Write the chunk in progress now (a smaller chunk than usual) so a kill right
        after loses nothing; with ``fsync`` also ask the OS to put it on the disk."""
        mcap_writer = self._writer._writer  # mcap_ros2 keeps its mcap.writer.Writer here
        if not hasattr(mcap_writer, "flush"):  # pragma: no cover - older mcap releases
            raise NotImplementedError("this mcap version cannot flush a chunk early")
        with self._critical("flush"):
            mcap_writer.flush()
            if fsync:
                self._stream.fsync()

    def _check_open(self, what: str) -> None:
        if self._closing:
            raise TraceClosedError(f"trace {str(self.path)!r} is closed: cannot write {what}")

    @contextlib.contextmanager
    def _critical(self, what: str):
        """Hold the lock while the MCAP writer's state changes. A SIGINT/SIGTERM caught by
        :func:`install_signal_handlers` meanwhile is raised only once the write is done:
        an exception between the mcap writer writing a chunk and indexing it would make
        close() write that chunk's messages a second time."""
        with self._lock:
            self._check_open(what)
            outer = self._busy_thread is not None
            self._busy_thread = threading.get_ident()
            try:
                yield
            finally:
                if not outer:
                    self._busy_thread = None
        if self._deferred is not None and self._busy_thread is None:
            exc, self._deferred = self._deferred, None
            raise exc

    # ------------------------------------------------------------------ core
    def write(self, topic: str, message: dict, stamp: Time, type_name: str | None = None) -> None:
        """Write ``message`` (a dict shaped like the ROS message) on ``topic`` with log
        time ``stamp``. The typed methods below are the usual way in."""
        type_name = type_name or TOPICS.get(topic)
        if type_name is None:
            raise ValueError(f"unknown topic {topic!r}: pass type_name")
        publish_time = ros.stamp_ns(stamp)
        log_time = publish_time if self.receive_time is None else int(round(self.receive_time * 1e9))
        with self._critical(topic):
            schema = self._schemas.get(type_name)
            if schema is None:
                schema = self._writer.register_msgdef(type_name, schema_text(type_name))
                self._schemas[type_name] = schema
            if topic not in self._sequence:  # its channel, with the QoS a ROS 2 node offers it with
                channels = self._writer._channel_ids  # mcap_ros2 registers a channel without metadata
                channels[topic] = self._writer._writer.register_channel(
                    topic=topic, message_encoding="cdr", schema_id=schema.id,
                    metadata={rosbag2.QOS_KEY: rosbag2.qos_text(topic)})
            seq = self._sequence.get(topic, 0)
            self._writer.write_message(topic, schema, message, log_time=log_time,
                                       publish_time=publish_time, sequence=seq)
            self._sequence[topic] = seq + 1
            self._tally.add(topic, type_name, log_time)

    # ------------------------------------------------------------------ messages
    def metadata(self, name: str, data: dict[str, str]) -> None:
        """An MCAP metadata record (``name`` -> string pairs), e.g. the run that wrote the trace."""
        with self._critical("metadata"):
            self._writer.add_metadata(name, {str(k): str(v) for k, v in data.items()})

    def scan(self, scan: LaserScan, topic: str = "/scan") -> None:
        """``/scan`` or another lidar's ``topic`` (sensor_msgs/msg/LaserScan); +inf, -inf and
        NaN ranges are kept."""
        msg = {
            "header": ros.header(scan.header),
            "angle_min": float(scan.angle_min),
            "angle_max": float(scan.angle_max),
            "angle_increment": float(scan.angle_increment),
            "time_increment": float(scan.time_increment),
            "scan_time": float(scan.scan_time),
            "range_min": float(scan.range_min),
            "range_max": float(scan.range_max),
            "ranges": ros.float32_list(scan.ranges, "ranges"),
            "intensities": ros.float32_list(scan.intensities, "intensities"),
        }
        self.write(topic, msg, scan.header.stamp, type_name=TOPICS["/scan"])

    def odometry(self, odom: Odometry) -> None:
        """``/odom`` (nav_msgs/msg/Odometry)."""
        tw = odom.twist
        msg = {
            "header": ros.header(odom.header),
            "child_frame_id": str(odom.child_frame_id),
            "pose": ros.pose_with_cov(odom.pose),
            "twist": {
                "twist": {"linear": ros.point(tw.twist.linear), "angular": ros.point(tw.twist.angular)},
                "covariance": ros.fixed(tw.covariance, 36, "twist covariance"),
            },
        }
        self.write("/odom", msg, odom.header.stamp)

    def image(self, image: Image, info: CameraInfo | None = None, compressed: bool = True,
              namespace: str = "/camera") -> None:
        """The image on ``/camera/image_raw/compressed`` (sensor_msgs/msg/CompressedImage,
        JPEG) or, with ``compressed=False``, ``/camera/image_raw`` (sensor_msgs/msg/Image),
        and ``info`` on ``/camera/camera_info``; another camera's under its ``namespace``."""
        data, channels = ros.image_bytes(image)
        if compressed:
            if image.encoding == "rgb8":
                data = cv2.cvtColor(data, cv2.COLOR_RGB2BGR)  # OpenCV encodes BGR
            ok, buf = cv2.imencode(".jpg", data, [cv2.IMWRITE_JPEG_QUALITY, self.jpeg_quality])
            if not ok:
                raise ValueError("cv2.imencode failed to encode the image as JPEG")
            msg = {"header": ros.header(image.header), "format": "jpeg", "data": buf.tobytes()}
            self.write(f"{namespace}/image_raw/compressed", msg, image.header.stamp,
                       type_name=TOPICS["/camera/image_raw/compressed"])
        else:
            step = image.width * channels
            msg = {
                "header": ros.header(image.header),
                "height": int(image.height),
                "width": int(image.width),
                "encoding": image.encoding,
                "is_bigendian": int(image.is_bigendian),
                "step": step,
                "data": data.tobytes(),
            }
            self.write(f"{namespace}/image_raw", msg, image.header.stamp, type_name=TOPICS["/camera/image_raw"])
        if info is not None:
            self.camera_info(info, namespace)

    def camera_info(self, info: CameraInfo, namespace: str = "/camera") -> None:
        """``/camera/camera_info`` (sensor_msgs/msg/CameraInfo), or another camera's under its ``namespace``."""
        msg = {
            "header": ros.header(info.header),
            "height": int(info.height),
            "width": int(info.width),
            "distortion_model": str(info.distortion_model),
            "d": np.asarray(info.d, dtype=np.float64).reshape(-1).tolist(),
            "k": ros.fixed(info.k, 9, "camera_info k"),
            "r": ros.fixed(info.r, 9, "camera_info r"),
            "p": ros.fixed(info.p, 12, "camera_info p"),
            "binning_x": int(info.binning_x),
            "binning_y": int(info.binning_y),
            "roi": {"x_offset": 0, "y_offset": 0, "height": 0, "width": 0,
                    "do_rectify": False},
        }
        self.write(f"{namespace}/camera_info", msg, info.header.stamp, type_name=TOPICS["/camera/camera_info"])

    def ground_truth(self, stamp_s: float, x: float, y: float, yaw: float,
                     frame_id: str = "map") -> None:
        """``/ground_truth`` (geometry_msgs/msg/PoseStamped): the true pose at ``stamp_s``."""
        stamp = ros.time_s(stamp_s)
        msg = {"header": ros.header_at(stamp, frame_id), "pose": ros.xyyaw_pose(x, y, yaw)}
        self.write("/ground_truth", msg, stamp)

    def ground_truth_pose(self, stamp_s: float, pose, frame_id: str = "map") -> None:
        """``/ground_truth`` from a ``stack.msgs.Pose`` (its quaternion written as it is)."""
        stamp = ros.time_s(stamp_s)
        self.write("/ground_truth", {"header": ros.header_at(stamp, frame_id), "pose": ros.pose(pose)}, stamp)

    def estimate(self, stamp_s: float, pose: PoseWithCovariance, frame_id: str = "map") -> None:
        """``/amcl_pose`` (geometry_msgs/msg/PoseWithCovarianceStamped): the stack's estimate,
        where nav2's AMCL publishes its own."""
        stamp = ros.time_s(stamp_s)
        msg = {"header": ros.header_at(stamp, frame_id), "pose": ros.pose_with_cov(pose)}
        self.write("/amcl_pose", msg, stamp)

    def initial_pose(self, stamp_s: float, pose: PoseWithCovariance, frame_id: str = "map") -> None:
        """``/initialpose``: the pose a localizer was started from, as RViz publishes it."""
        stamp = ros.time_s(stamp_s)
        msg = {"header": ros.header_at(stamp, frame_id), "pose": ros.pose_with_cov(pose)}
        self.write("/initialpose", msg, stamp)

    def particles(self, stamp_s: float, poses, weights=None, frame_id: str = "map") -> None:
        """``/particle_cloud`` (nav2_msgs/msg/ParticleCloud, as nav2's AMCL publishes it) from
        an (N, 3) array of x, y, yaw and their weights (None: equal)."""
        stamp = ros.time_s(stamp_s)
        poses = np.asarray(poses, dtype=np.float64)
        if poses.ndim != 2 or poses.shape[1] != 3:
            raise ValueError(f"poses must have shape (N, 3) (x, y, yaw), got {poses.shape}")
        n = len(poses)
        w = np.full(n, 1.0 / n if n else 0.0) if weights is None else np.asarray(weights, dtype=np.float64).reshape(-1)
        if w.shape != (n,):
            raise ValueError(f"weights must have {n} values (one a particle), got {w.size}")
        half = poses[:, 2] / 2.0
        rows = np.column_stack([poses[:, 0], poses[:, 1], np.sin(half), np.cos(half), w]).tolist()
        msg = {
            "header": ros.header_at(stamp, frame_id),
            "particles": [{"pose": {"position": {"x": x, "y": y, "z": 0.0},
                                    "orientation": {"x": 0.0, "y": 0.0, "z": qz, "w": qw}}, "weight": wt}
                          for x, y, qz, qw, wt in rows],
        }
        self.write("/particle_cloud", msg, stamp)

    def transforms(self, stamp_s: float,
                   transforms: Iterable[tuple[str, str, Sequence[float], Sequence[float]]],
                   static: bool = False, topic: str | None = None) -> None:
        """``/tf`` (or ``/tf_static`` with ``static``, or another TFMessage ``topic`` such as
        ``/localizer/tf``) (tf2_msgs/msg/TFMessage) from ``(parent, child, (x, y, z), (qx, qy, qz, qw))``
        tuples."""
        stamp = ros.time_s(stamp_s)
        out = []
        for parent, child, xyz, q in transforms:
            xyz, q = ros.fixed(xyz, 3, "translation"), ros.fixed(q, 4, "rotation")
            out.append({
                "header": ros.header_at(stamp, parent),
                "child_frame_id": str(child),
                "transform": {
                    "translation": dict(zip("xyz", xyz, strict=True)),
                    "rotation": dict(zip("xyzw", q, strict=True)),
                },
            })
        self.write(topic or ("/tf_static" if static else "/tf"), {"transforms": out}, stamp,
                   type_name=TOPICS["/tf"])

    def occupancy_map(self, stamp_s: float, grid, frame_id: str = "map") -> None:
        """``/map`` (nav_msgs/msg/OccupancyGrid) from a ``stack.maps.OccupancyGrid``
        (row 0 = smallest y, which is ROS's row-major order from cell (0, 0))."""
        stamp = ros.time_s(stamp_s)
        data = np.ascontiguousarray(grid.data, dtype=np.int8)
        ox, oy, oyaw = (tuple(grid.origin) + (0.0,))[:3]
        msg = {
            "header": ros.header_at(stamp, frame_id),
            "info": {
                "map_load_time": ros.time(stamp),
                "resolution": float(grid.resolution),
                "width": int(grid.width),
                "height": int(grid.height),
                "origin": ros.xyyaw_pose(ox, oy, oyaw),
            },
            "data": data.reshape(-1).tolist(),
        }
        self.write("/map", msg, stamp)

    def localizer_status(self, stamp_s: float, text: str) -> None:
        """``/localizer/status`` (std_msgs/msg/String, JSON): the belief summary of one update
        beyond its pose and covariance: hypotheses, best-state probability, floor."""
        self.write("/localizer/status", {"data": text}, ros.time_s(stamp_s))

    def event(self, stamp_s: float, text: str) -> None:
        """``/events`` (std_msgs/msg/String): a line of text, typically a JSON object."""
        stamp = ros.time_s(stamp_s)
        self.write("/events", {"data": str(text)}, stamp)

    def log(self, stamp_s: float, name: str, text: str, level: str = "info") -> None:
        """``/rosout`` (rcl_interfaces/msg/Log): a line of node ``name``'s log, as Foxglove's
        Log panel and ``ros2 topic echo /rosout`` list it."""
        stamp = ros.time_s(stamp_s)
        self.write("/rosout", {"stamp": ros.time(stamp), "level": LOG_LEVELS[level], "name": str(name),
                               "msg": str(text), "file": "", "function": "", "line": 0}, stamp)

    def number(self, topic: str, stamp_s: float, value: float) -> None:
        """One of NUMBER_TOPICS (std_msgs/msg/Float64): a value a plot draws over time."""
        if topic not in NUMBER_TOPICS:
            raise ValueError(f"{topic!r} is no number topic ({', '.join(NUMBER_TOPICS)})")
        self.write(topic, {"data": float(value)}, ros.time_s(stamp_s))

    def robot_description(self, stamp_s: float, urdf_text: str) -> None:
        """``/robot_description`` (std_msgs/msg/String, latched): the URDF, as robot_state_publisher offers it."""
        self.write("/robot_description", {"data": str(urdf_text)}, ros.time_s(stamp_s))

    def joint_states(self, stamp_s: float, positions: dict[str, float]) -> None:
        """``/joint_states`` (sensor_msgs/msg/JointState): the moving joints' angles [rad]."""
        stamp = ros.time_s(stamp_s)
        self.write("/joint_states", {"header": ros.header_at(stamp, ""), "name": list(positions),
                                     "position": [float(v) for v in positions.values()], "velocity": [],
                                     "effort": []}, stamp)

    def markers(self, stamp_s: float, markers: list[dict], frame_id: str = "map") -> None:
        """``/world_markers`` (visualization_msgs/msg/MarkerArray, latched): markers shaped as
        ``harness.trace.world_markers.marker`` makes them, each stamped here."""
        stamp = ros.time_s(stamp_s)
        self.write("/world_markers", {"markers": [{**m, "header": ros.header_at(stamp, frame_id)} for m in markers]},
                   stamp)


# ------------------------------------------------------------------ signals
_OPEN_WRITERS: weakref.WeakSet[TraceWriter] = weakref.WeakSet()


class _SignalState:
    def __init__(self):
        self.received: int | None = None
        self.raised = False


def _exception_for(signum: int) -> BaseException:
    if signum == signal.SIGINT:
        return KeyboardInterrupt()
    return SystemExit(128 + signum)


@contextlib.contextmanager
def install_signal_handlers(*writers: TraceWriter,
                            signals: Sequence[int] = (signal.SIGTERM, signal.SIGINT)):
    """For the duration of the block, SIGINT raises KeyboardInterrupt and SIGTERM raises
    SystemExit(143) in the main thread, so ``with TraceWriter(...)`` blocks unwind and
    finish their files; the previous handlers are restored on exit.

    Put it outside the writer so it also covers close()::

        with install_signal_handlers(), TraceWriter(path) as trace: ...

    A signal never cuts a write or a close of a TraceWriter in half: arriving during a
    write, its exception is raised when that write returns; arriving during a close, it
    is raised when this block exits. Only the first signal raises; later ones are logged
    and ignored so they cannot interrupt the shutdown. ``writers`` is accepted for
    readability: every open TraceWriter of the process is protected. Outside the main
    thread (where Python cannot install handlers) this does nothing.
    """
    if threading.current_thread() is not threading.main_thread():
        log.debug("install_signal_handlers: not in the main thread, handlers unchanged")
        yield
        return
    state = _SignalState()
    main = threading.get_ident()

    def handler(signum, frame):
        if state.received is not None:
            log.warning("signal %d ignored: already shutting down after signal %d",
                        signum, state.received)
            return
        state.received = signum
        writers_now = set(_OPEN_WRITERS) | set(writers)
        if any(w._finishing for w in writers_now):
            log.warning("signal %d while a trace is being closed: raised once it is", signum)
            return
        for w in writers_now:
            if w._busy_thread == main:  # interrupted inside write(): raise when it returns
                w._deferred = _exception_for(signum)
                state.raised = True
                return
        state.raised = True
        raise _exception_for(signum)

    previous = {}
    try:
        for sig in signals:
            previous[sig] = signal.signal(sig, handler)
        yield state
    finally:
        for sig, old in previous.items():
            signal.signal(sig, old)
    if state.received is not None and not state.raised:
        raise _exception_for(state.received)


__all__ = ["TOPICS", "OutputError", "TraceClosedError", "TraceWriter", "install_signal_handlers"]
