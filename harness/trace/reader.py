"""Read a trace back: decoded ROS 2 messages, and converters to the stack's message types.

``read_trace(path)`` reads complete files through their index (``mcap.reader.make_reader``)
and files without a summary (a run killed before close(), which leaves its trace as
``<name>.partial``; a copy cut short) linearly
with ``mcap.stream_reader.StreamReader``, yielding every message up to the damage. How
the read ended is on the returned iterator (``complete``, ``truncated``, ``error``,
``message_count``, ``last_log_time_ns``); ``strict=True`` raises :class:`TraceError`
at the damage instead.

Messages come in file order (the order they were written), in both modes.
"""

from __future__ import annotations

import io
import logging
import os
import struct
import zlib
from pathlib import Path
from typing import Any, NamedTuple
from collections.abc import Iterator

import cv2
import numpy as np
from mcap.exceptions import McapError
from mcap.reader import make_reader
from mcap.records import Channel, Footer, Message, Schema
from mcap.stream_reader import MAGIC_SIZE, StreamReader
from mcap_ros2.decoder import DecoderFactory

from . import fixed_layout as layouts
from stack.msgs import (
    CameraInfo,
    Header,
    Image,
    LaserScan,
    Odometry,
    Point,
    Pose,
    PoseWithCovariance,
    Quaternion,
    Time,
    Twist,
    TwistWithCovariance,
    Vector3,
)

try:  # zstandard is what mcap uses for zstd chunks
    from zstandard import ZstdError
except ImportError:  # pragma: no cover
    class ZstdError(Exception):
        pass

log = logging.getLogger(__name__)

MAGIC = b"\x89MCAP0\r\n"
_FOOTER_RECORD = 1 + 8 + 20  # opcode, length, summary_start, summary_offset_start, crc

# What mcap 1.6 raises on a file cut at an arbitrary byte: EndOfFile (McapError) at a
# record boundary; a short read inside a record is NOT an error in mcap's ReadDataStream,
# so a cut record shows up as struct.error (fixed fields), UnicodeDecodeError (strings),
# ZstdError / lz4 RuntimeError (chunk payload), CRCValidationError (a ValueError, with
# CRC checks on), RecordLengthLimitExceeded (McapError; a length read from garbage),
# MemoryError / OverflowError for absurd lengths, or KeyError / IndexError from records
# that refer to ids the reader never saw.
_DAMAGE = (McapError, struct.error, ValueError, ZstdError, RuntimeError, EOFError,
           MemoryError, OverflowError, KeyError, IndexError, zlib.error)


class TraceError(Exception):
    """A trace cannot be read (not MCAP, damaged, or cut short in strict mode)."""


class TraceMessage(NamedTuple):
    """One message of a trace; unpacks as ``topic, log_time_ns, ros_msg``."""

    topic: str
    log_time_ns: int
    ros_msg: Any  # the decoded message (mcap_ros2 dynamic class; attributes as in ROS)

    @property
    def log_time_s(self) -> float:
        return self.log_time_ns * 1e-9


def _has_footer(f) -> bool:
    """True if the file ends with a footer record and the closing magic (a finished
    file); never parses anything else, so garbage at the end cannot raise."""
    size = f.seek(0, io.SEEK_END)
    if size < 2 * MAGIC_SIZE + _FOOTER_RECORD:
        return False
    f.seek(size - MAGIC_SIZE - _FOOTER_RECORD)
    tail = f.read(MAGIC_SIZE + _FOOTER_RECORD)
    return tail[-MAGIC_SIZE:] == MAGIC and tail[0] == 0x02 and tail[1:9] == struct.pack("<Q", 20)


class TraceIterator:
    """Iterator over the messages of one trace, with how the read went.

    After the iteration ended: ``complete`` (the file has its summary and was read to
    its end), ``truncated`` (it stopped at damage: cut short or corrupt), ``error``
    (what the damage was, or None), ``message_count`` and ``last_log_time_ns``.
    """

    def __init__(self, path, *, strict: bool = False, topics=None, fixed_layout: bool = False):
        self.path = Path(path)
        self.strict = strict
        self.fixed_layout = fixed_layout
        self.topics = None if topics is None else set([topics] if isinstance(topics, str) else topics)
        self.complete = False
        self.truncated = False
        self.error: str | None = None
        self.message_count = 0
        self.last_log_time_ns: int | None = None
        self.indexed = False  # read through the summary/index (else linearly)
        self.types: dict[str, str] = {}  # topic -> message type (its schema's name), of the topics read
        try:
            self._file = open(self.path, "rb")
        except OSError as err:
            raise TraceError(f"{self.path}: cannot open: {err.strerror or err}") from err
        try:
            head = self._file.read(MAGIC_SIZE)
            if head != MAGIC[:len(head)]:
                raise TraceError(f"{self.path}: not an MCAP file (starts with {head!r})")
            self.indexed = len(head) == MAGIC_SIZE and _has_footer(self._file)
        except BaseException:
            self._file.close()
            raise
        self._decoders = DecoderFactory()
        self._gen = self._messages()

    # -------------------------------------------------------------- iterator protocol
    def __iter__(self) -> TraceIterator:
        return self

    def __next__(self) -> TraceMessage:
        return next(self._gen)

    def __enter__(self) -> TraceIterator:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def close(self) -> None:
        self._gen.close()
        self._file.close()

    def __repr__(self) -> str:
        state = ("complete" if self.complete else
                 f"truncated ({self.error})" if self.truncated else "reading")
        return f"<TraceIterator {str(self.path)!r}: {self.message_count} messages, {state}>"

    # -------------------------------------------------------------- reading
    def _messages(self) -> Iterator[TraceMessage]:
        try:
            if self.indexed:
                try:
                    yield from self._indexed()
                    self.complete = True
                    return
                except _DAMAGE as err:
                    if self.message_count:
                        self._damaged(err)
                        return
                    # a footer but an unreadable summary/index: try the data section
                    log.warning("%s: index unreadable (%s: %s), reading linearly",
                                self.path, type(err).__name__, err)
                    self.indexed = False
            yield from self._linear()
        finally:
            self._file.close()

    def _indexed(self) -> Iterator[TraceMessage]:
        self._file.seek(0)
        reader = make_reader(self._file, validate_crcs=True)
        if reader.get_summary() is None:
            raise McapError("footer without summary")
        for schema, channel, message in reader.iter_messages(log_time_order=False):
            if self.topics is not None and channel.topic not in self.topics:
                continue
            yield self._decode(schema, channel, message)

    def _linear(self) -> Iterator[TraceMessage]:
        self._file.seek(0)
        schemas: dict[int, Schema] = {}
        channels: dict[int, Channel] = {}
        seen_footer = False
        records = StreamReader(self._file, validate_crcs=True,
                               record_size_limit=max(1 << 20, 2 * os.fstat(self._file.fileno()).st_size)).records
        while True:
            try:
                record = next(records)
            except StopIteration:
                break
            except _DAMAGE as err:
                self._damaged(err)
                return
            if isinstance(record, Schema):
                schemas[record.id] = record
            elif isinstance(record, Channel):
                channels[record.id] = record
            elif isinstance(record, Message):
                channel = channels.get(record.channel_id)
                if channel is None:
                    self._damaged(McapError(f"message on unknown channel {record.channel_id}"))
                    return
                if self.topics is not None and channel.topic not in self.topics:
                    continue
                yield self._decode(schemas.get(channel.schema_id), channel, record)
            elif isinstance(record, Footer):
                seen_footer = True  # complete only if the closing magic follows
        if seen_footer:
            self.complete = True
        else:  # pragma: no cover - StreamReader stops only after a footer
            self._damaged(EOFError("no footer"))

    def _decode(self, schema, channel, message) -> TraceMessage:
        try:
            decoder = self._decoders.decoder_for(channel.message_encoding, schema)
            if decoder is None:
                raise McapError(f"no ROS 2 decoder for encoding {channel.message_encoding!r}")
            if self.fixed_layout and schema is not None and schema.name in layouts.FAST:
                ros_msg = layouts.decode(message.data, schema.name, lambda data, _kind: decoder(data))
            else:
                ros_msg = decoder(message.data)
        except Exception as err:  # a schema/data mismatch is a bug, not damage: always raise
            raise TraceError(f"{self.path}: cannot decode message {self.message_count + 1} "
                             f"on {channel.topic} at t={message.log_time * 1e-9:.9f} s: "
                             f"{type(err).__name__}: {err}") from err
        self.message_count += 1
        self.last_log_time_ns = message.log_time
        if schema is not None:
            self.types.setdefault(channel.topic, schema.name)
        return TraceMessage(channel.topic, message.log_time, ros_msg)

    def _damaged(self, err: BaseException) -> None:
        self.truncated = True
        name = "struct.error" if isinstance(err, struct.error) else type(err).__name__
        detail = f"{name}: {err}" if str(err) else name
        self.error = detail
        if self.last_log_time_ns is None:
            where = "no message"
        else:
            where = f"last at t={self.last_log_time_ns * 1e-9:.9f} s"
        text = f"{self.path}: truncated after {self.message_count} messages ({where}); {detail}"
        if self.strict:
            raise TraceError(text) from err
        log.warning("%s", text)


def read_trace(path, *, strict: bool = False, topics=None, fixed_layout: bool = False) -> TraceIterator:
    """Iterate over the messages of the trace at ``path`` in the order they were
    written, as :class:`TraceMessage` (topic, log_time_ns, decoded ros_msg).

    A file that is not MCAP raises :class:`TraceError` at once. A file cut short or
    damaged yields every message before the damage and then stops; the returned
    iterator's ``truncated`` and ``error`` say so, or with ``strict=True`` the iteration
    raises ``TraceError("<path>: truncated after N messages (last at t=... s)")``.
    ``topics`` (a name or a collection) restricts the messages yielded. ``fixed_layout``:
    PoseStamped and TFMessage messages come as ``harness.trace.fixed_layout`` tuples.
    """
    return TraceIterator(path, strict=strict, topics=topics, fixed_layout=fixed_layout)


# ------------------------------------------------------------------ converters
def _time(t) -> Time:
    return Time(sec=int(t.sec), nanosec=int(t.nanosec))


def _header(h) -> Header:
    return Header(stamp=_time(h.stamp), frame_id=h.frame_id)


def to_pose(p) -> Pose:
    """geometry_msgs/Pose -> stack.msgs.Pose."""
    return _pose(p)


def _pose(p) -> Pose:
    return Pose(Point(p.position.x, p.position.y, p.position.z),
                Quaternion(p.orientation.x, p.orientation.y, p.orientation.z, p.orientation.w))


def _vector3(v) -> Vector3:
    return Vector3(v.x, v.y, v.z)


def to_laser_scan(msg) -> LaserScan:
    """sensor_msgs/LaserScan -> stack.msgs.LaserScan (ranges, intensities as float32)."""
    return LaserScan(
        header=_header(msg.header),
        angle_min=msg.angle_min, angle_max=msg.angle_max,
        angle_increment=msg.angle_increment, time_increment=msg.time_increment,
        scan_time=msg.scan_time, range_min=msg.range_min, range_max=msg.range_max,
        ranges=np.asarray(msg.ranges, dtype=np.float32),
        intensities=np.asarray(msg.intensities, dtype=np.float32),
    )


def to_pose_with_covariance(msg) -> PoseWithCovariance:
    """geometry_msgs/PoseWithCovariance -> stack.msgs.PoseWithCovariance."""
    return PoseWithCovariance(_pose(msg.pose), np.asarray(msg.covariance, dtype=np.float64))


def to_odometry(msg) -> Odometry:
    """nav_msgs/Odometry -> stack.msgs.Odometry."""
    tw = msg.twist
    return Odometry(
        header=_header(msg.header),
        child_frame_id=msg.child_frame_id,
        pose=to_pose_with_covariance(msg.pose),
        twist=TwistWithCovariance(
            Twist(_vector3(tw.twist.linear), _vector3(tw.twist.angular)),
            np.asarray(tw.covariance, dtype=np.float64)),
    )


def to_image(msg) -> Image:
    """sensor_msgs/Image (rgb8, bgr8, mono8) or sensor_msgs/CompressedImage (jpeg, png)
    -> stack.msgs.Image in rgb8 (mono8 stays mono8)."""
    data = bytes(msg.data)
    if hasattr(msg, "format"):  # CompressedImage
        buf = np.frombuffer(data, dtype=np.uint8)
        pixels = cv2.imdecode(buf, cv2.IMREAD_UNCHANGED)
        if pixels is None:
            raise ValueError(f"cannot decode a {msg.format!r} compressed image")
        if pixels.ndim == 2:
            encoding = "mono8"
        else:
            pixels = cv2.cvtColor(pixels, cv2.COLOR_BGR2RGB)
            encoding = "rgb8"
    else:
        channels = {"rgb8": 3, "bgr8": 3, "mono8": 1}.get(msg.encoding)
        if channels is None:
            raise ValueError(f"unsupported image encoding {msg.encoding!r}")
        rows = np.frombuffer(data, dtype=np.uint8).reshape(msg.height, msg.step)
        pixels = rows[:, :msg.width * channels].reshape(
            (msg.height, msg.width) + ((channels,) if channels > 1 else ()))
        encoding = msg.encoding
        if encoding == "bgr8":
            pixels, encoding = pixels[..., ::-1], "rgb8"
        pixels = np.ascontiguousarray(pixels)
    height, width = pixels.shape[:2]
    channels = 1 if pixels.ndim == 2 else pixels.shape[2]
    return Image(header=_header(msg.header), height=height, width=width, encoding=encoding,
                 is_bigendian=0, step=width * channels, data=pixels)


def to_camera_info(msg) -> CameraInfo:
    """sensor_msgs/CameraInfo -> stack.msgs.CameraInfo."""
    return CameraInfo(
        header=_header(msg.header), height=msg.height, width=msg.width,
        distortion_model=msg.distortion_model,
        d=tuple(msg.d), k=tuple(msg.k), r=tuple(msg.r), p=tuple(msg.p),
        binning_x=msg.binning_x, binning_y=msg.binning_y,
    )


__all__ = [
    "TraceError",
    "TraceIterator",
    "TraceMessage",
    "read_trace",
    "to_camera_info",
    "to_image",
    "to_laser_scan",
    "to_odometry",
    "to_pose_with_covariance",
]
