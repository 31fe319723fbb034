"""A recorded trace (the twin's) or a real robot's bag as the run's stream.

`harness.trace.bag` reads the messages (rosbag2 directory, MCAP or sqlite3 storage, split
files, or a single .mcap); `harness.trace.inputs` chooses the topics; /tf and /tf_static
fill a TF buffer (`harness.trace.tf_buffer`) from which come the sensors' mounts (the
chain from the base frame to each scan's header.frame_id, delivered as TF_STATIC
`SensorMount`s), the odometry when the bag has no odometry topic (TF odom -> base frame),
and the ground truth when it is a TF frame pair (`--truth-tf map:base_link`).

Messages come in receive-time order, ties in the order they were written: the order the
live run delivered them. Outputs of the run that wrote a twin trace (/amcl_pose, /localizer/tf's
map -> odom, /particle_cloud, /localizer/status, the localizer's own notes in /events) are
not inputs: replay computes them again. `run_metadata` reads back what
`harness.scenario.runner` stored about the run (seed, method, parameters, success criterion).

A bag that cannot be a run's stream is refused with :class:`~harness.trace.TraceError`
saying why: not a bag, no messages at all (an empty file, or cut short or damaged before
its first message), no LaserScan topic, no odometry (topic or TF), a topic given by name
that is not in the bag, a frame TF cannot resolve, or a message that is not its topic's type.
"""

from __future__ import annotations

import json
import math
import re
from pathlib import Path

import numpy as np
from mcap.reader import make_reader

from harness.stream import (EVENT, GROUND_TRUTH, IMAGE, INITIAL_POSE, LOCALIZER_NOTE, MAP, ODOM, SCAN, TF_STATIC,
                            Delivery, Event, SensorMount, TruePose)
from stack.maps import OccupancyGrid
from stack.msgs import (Header, LaserScan, Odometry, Point, Pose, PoseWithCovariance, Quaternion, Time, Twist,
                        TwistWithCovariance)

from .bag import BagContents, read_bag
from .inputs import ODOMETRY, POSE_STAMPED, ROLES, BagInputs, choose_topics, tf_topics
from .reader import TraceError, to_camera_info, to_image, to_laser_scan, to_pose, to_pose_with_covariance
from .recorder import RUN_METADATA
from .tf_buffer import TfBuffer, TfError, quaternion_tilt, tilt_of

_FLOOR_FRAME = re.compile(r"map_(-?\d+)$")
BASE_FRAMES = ("base_footprint", "base_link")  # what a robot's base frame is called when nothing says
MAX_TILT_DEG = 45.0  # a laser tilted further than this from level: its scan is not a horizontal fan


class TraceSource:
    """Reads the whole bag or trace at once (`deliveries`; `grid` from its map topic when it
    has one), then iterates as a stream. `inputs` chooses the bag's topics and frames
    (harness.trace.inputs). Raises TraceError naming the bag and what is wrong: nothing to
    read, no LaserScan topic, no odometry (topic or TF), a frame TF cannot resolve."""

    def __init__(self, path, inputs: BagInputs | None = None) -> None:
        self.path = Path(path)
        inputs = inputs or BagInputs()
        bag = read_bag(self.path, lambda listing: _wanted(listing, inputs))
        if not bag.messages and not bag.unread:
            raise TraceError(_no_messages(self.path, bag))
        self.bag = bag
        self.topics = choose_topics(bag, inputs)
        if self.topics["scan"] is None:
            raise TraceError(_missing(bag, "scan"))
        try:
            self.tf = _tf_buffer(bag)
            self._build(bag, inputs)
        except TfError as err:
            raise TraceError(f"{self.path}: {err}") from None
        self.messages = bag.message_count
        self.truncated = bag.truncated

    def __iter__(self):
        return iter(self.deliveries)

    def has(self, topic: str) -> bool:
        return any(d.topic == topic for d in self.deliveries)

    def describe(self) -> dict[str, str]:
        """What feeds the replay: role -> the topic (and type), or the TF it came from."""
        out = {role: f"{t} ({self.bag.types[t]})" for role, t in self.topics.items() if t and role != "events"}
        if self.odom_from_tf:
            out["odom"] = f"TF {self.odom_frame} -> {self.odom_child}"
        if any(d.topic == GROUND_TRUTH for d in self.deliveries) and "truth" not in out:
            out["truth"] = f"TF {self.truth_tf}"
        for m in self.mounts:
            out[f"mount {m.child}"] = (f"on {m.parent}: x {m.xyz[0]:.4g} y {m.xyz[1]:.4g} z {m.xyz[2]:.4g} m, "
                                       f"yaw {np.degrees(Quaternion(*m.quaternion).yaw()):.4g} deg")
        return out

    def truth_candidates(self) -> list[str]:
        """The bag's PoseStamped and Odometry topics that could be ground truth (for the message
        when none was chosen; PoseWithCovarianceStamped topics are mostly a localizer's output)."""
        used = {t for t in self.topics.values() if t}
        return sorted(f"{t} ({k})" for t, k in self.bag.types.items() if k in (POSE_STAMPED, ODOMETRY) and t not in used)

    # ------------------------------------------------------------------ building the stream
    def _build(self, bag: BagContents, inputs: BagInputs) -> None:
        role_of = {topic: role for role, topic in self.topics.items() if topic}
        info_topic = self.topics["camera_info"]
        # an image goes with the camera_info of its own stamp (a recorder may log either first),
        # else with the latest one before it
        infos = {_stamp_ns(m.ros_msg.header.stamp): to_camera_info(m.ros_msg) for m in bag.messages
                 if m.topic == info_topic}
        self.grid: OccupancyGrid | None = None
        self.deliveries: list[Delivery] = []
        last_info = None
        scan_frames: dict[str, float] = {}  # the scans' frames, with the stamp of the first scan from each
        self.odom_child: str | None = None
        self.odom_frame: str | None = None
        order: list[int] = []  # each delivery's place in the bag: ties in receive time keep it
        for k, m in enumerate(bag.messages):
            role = role_of.get(m.topic)
            if role is None:
                continue
            if role == "camera_info":
                last_info = infos[_stamp_ns(m.ros_msg.header.stamp)]
                continue
            info = infos.get(_stamp_ns(m.ros_msg.header.stamp), last_info) if role == "image" else None
            if role == "image" and info is None:
                continue
            try:
                d = _delivery(m.log_time_s, role, m.ros_msg, info, bag.types[m.topic])
            except (AttributeError, TypeError, ValueError) as err:
                raise TraceError(f"{self.path}: the message on {m.topic} at t={m.log_time_s:.9f} s is not what the "
                                 f"topic carries ({type(err).__name__}: {err})") from err
            if d is None:
                continue
            if d.topic == MAP and self.grid is None:
                self.grid = d.msg
            elif d.topic == SCAN:
                scan_frames.setdefault(d.msg.header.frame_id.lstrip("/"), d.msg.header.stamp.to_seconds())
            elif d.topic == ODOM and self.odom_child is None:
                self.odom_child, self.odom_frame = d.msg.child_frame_id, d.msg.header.frame_id
            self.deliveries.append(d)
            order.append(k)
        self.base_frame = self._base_frame(inputs)
        self.odom_from_tf = self.topics["odom"] is None
        derived: list[tuple[Delivery, int]] = []
        if self.odom_from_tf:
            derived += self._odometry_from_tf(inputs)
        truth = inputs.truth_frames()
        self.truth_tf = inputs.truth_tf
        if truth is not None:
            derived += self._truth_from_tf(*truth)
        self.deliveries += [d for d, _ in derived]
        order += [k for _, k in derived]
        self.mounts = self._mounts(scan_frames)
        if self.mounts:
            self.deliveries.append(Delivery(min(d.time for d in self.deliveries), TF_STATIC, self.mounts))
            order.append(-1)  # first of all
        ranked = sorted(range(len(self.deliveries)), key=lambda i: (self.deliveries[i].time, order[i]))
        self.deliveries = [self.deliveries[i] for i in ranked]

    def _base_frame(self, inputs: BagInputs) -> str | None:
        if inputs.base_frame:
            return inputs.base_frame.lstrip("/")
        if self.odom_child:
            return self.odom_child.lstrip("/")
        if not self.tf:
            return None
        found = next((f for f in BASE_FRAMES if self.tf.has(f)), None)
        if found is None:
            raise TfError(f"no base frame: the odometry names none and TF has neither {' nor '.join(BASE_FRAMES)}; "
                          f"give it with --base-frame (frames: {', '.join(self.tf.frames())})")
        return found

    def _odometry_from_tf(self, inputs: BagInputs) -> list[tuple[Delivery, int]]:
        """Odometry messages from TF odom -> base frame, one per /tf transform on that chain,
        when the bag has no odometry topic (many robots publish only the transform)."""
        if not self.tf or self.base_frame is None:
            raise TraceError(_missing(self.bag, "odom", tf_note=self.tf.describe()))
        base = self.base_frame
        odom = (inputs.odom_frame or "").lstrip("/") or self.tf.parent(base) or "odom"
        if not (self.tf.has(odom) and self.tf.has(base)):
            absent = " nor ".join(f"'{f}'" for f in (odom, base) if not self.tf.has(f))
            raise TraceError(_missing(self.bag, "odom", tf_note=f"TF has no frame {absent}; {self.tf.describe()}"))
        dynamic = self.tf.dynamic_edges(odom, base)
        if not dynamic:
            raise TraceError(_missing(self.bag, "odom", tf_note=f"TF {odom} -> {base} does not change in time "
                                      f"({self.tf.describe()})"))
        stamps = np.unique(np.concatenate([self.tf.stamps(c)[0] for c in dynamic]))
        xyz, rot, valid = self.tf.lookup(odom, base, stamps)
        log_t, order = _receive_times(self.tf, dynamic[-1], stamps)
        quat = rot.as_quat()
        out = []
        zero6 = np.zeros(36)
        for i in np.flatnonzero(valid):
            pose = Pose(Point(*map(float, xyz[i])), Quaternion(*map(float, quat[i])))
            out.append((Delivery(float(log_t[i]), ODOM, Odometry(
                header=Header(stamp=Time.from_seconds(float(stamps[i])), frame_id=odom), child_frame_id=base,
                pose=PoseWithCovariance(pose, zero6), twist=TwistWithCovariance(Twist(), zero6))), int(order[i])))
        self.odom_frame, self.odom_child = odom, base
        return out

    def _truth_from_tf(self, parent: str, child: str) -> list[tuple[Delivery, int]]:
        dynamic = self.tf.dynamic_edges(parent, child)
        if not dynamic:
            raise TfError(f"--truth-tf {parent}:{child}: the transform does not change in time: no ground truth "
                          f"({self.tf.describe()})")
        stamps = np.unique(np.concatenate([self.tf.stamps(c)[0] for c in dynamic]))
        xyz, rot, valid = self.tf.lookup(parent, child, stamps)
        log_t, order = _receive_times(self.tf, dynamic[-1], stamps)
        quat = rot.as_quat()
        floor = _FLOOR_FRAME.match(parent)
        return [(Delivery(float(log_t[i]), GROUND_TRUTH,
                          TruePose(float(stamps[i]), Pose(Point(*map(float, xyz[i])), Quaternion(*map(float, quat[i]))),
                                   int(floor.group(1)) if floor else None)), int(order[i]))
                for i in np.flatnonzero(valid)]

    def _mounts(self, scan_frames: dict[str, float]) -> tuple[SensorMount, ...]:
        """Each scan frame's pose on the base frame, composed along TF as nav2 looks it up;
        none when the bag has no TF (the method's parameters say where the laser is)."""
        if not self.tf:
            return ()
        base = self.base_frame
        frames = dict(scan_frames)
        for d in self.deliveries:
            if d.topic == IMAGE:
                frames.setdefault(d.msg[0].header.frame_id, d.msg[0].header.stamp.to_seconds())
        mounts = []
        for frame, stamp in frames.items():
            frame = frame.lstrip("/")
            if frame == base:
                mounts.append(SensorMount(base, frame, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0, 1.0)))
                continue
            down_base, down_frame = self.tf.chain(base, frame)
            if not down_base and down_frame == [frame] and self.tf.is_static(frame):
                mount = self.tf.raw(frame)  # one /tf_static transform: as the bag stored it, bit for bit
                tilt = math.degrees(quaternion_tilt(mount.quaternion))  # (no scipy import for it)
            else:
                xyz, rot, _ = self.tf.lookup(base, frame, [stamp], clamp=True)
                tilt = float(np.degrees(tilt_of(rot)[0]))
                mount = SensorMount(base, frame, tuple(float(v) for v in xyz[0]),
                                    tuple(float(v) for v in rot[0].as_quat()))
            if frame in scan_frames and tilt > MAX_TILT_DEG:  # a camera's optical frame looks sideways: fine
                raise TfError(f"frame '{frame}' is tilted {tilt:.0f} deg from level on '{base}' (more than "
                              f"{MAX_TILT_DEG:g} deg, e.g. mounted upside down): its scan is not a horizontal fan "
                              "the stack can use")
            mounts.append(mount)
        return tuple(mounts)


def _wanted(listing: BagContents, inputs: BagInputs) -> set[str] | None:
    """The topics a replay decodes: its inputs' (harness.trace.inputs) and TF's; None (all)
    when the choice fails, so that its error is raised after the bag is read, as before."""
    try:
        topics = choose_topics(listing, inputs)
    except TraceError:
        return None
    return {t for t in topics.values() if t} | {t for t, _ in tf_topics(listing)}


def _tf_buffer(bag: BagContents) -> TfBuffer:
    tf = TfBuffer()
    static = dict(tf_topics(bag))
    for k, m in enumerate(bag.messages):
        if m.topic in static:
            for transform in m.ros_msg:  # a list of fixed_layout.Transform
                tf.add(transform, static[m.topic], m.log_time_s, k)
    return tf


def _receive_times(tf: TfBuffer, child: str, stamps: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """When the bag received the transform stamped at each of `stamps` (the first one on
    `child`'s edge at or after it), and its message's place in the bag: when and in which
    order its derived message is delivered."""
    t, log_t, order = tf.stamps(child)
    i = np.clip(np.searchsorted(t, stamps, side="left"), 0, len(t) - 1)
    return np.maximum(log_t[i], 0.0), order[i]


def _no_messages(path: Path, bag: BagContents) -> str:
    if path.is_file() and path.stat().st_size == 0:
        return f"{path}: an empty file (0 bytes): no messages to replay"
    if bag.truncated:
        return f"{path}: no messages to replay: the file is cut short or damaged before its first message ({bag.error})"
    return f"{path}: the trace holds no messages"


def _missing(bag: BagContents, role: str, tf_note: str = "") -> str:
    r = ROLES[role]
    kinds = " or ".join(r.types)
    extra = {"scan": "nothing to localize with",
             "odom": "no odometry topic and no TF odometry (odom -> base frame) to take it from"}[role]
    note = f" ({tf_note})" if tf_note else ""
    return (f"{bag.path}: no {r.defaults[0]} messages ({kinds}) in the trace, nor any other {kinds.rsplit('/', 1)[-1]} "
            f"topic: {extra}{note}. Its topics: {bag.listing()}; a bag that has it under another name: {r.option} NAME")


def _stamp_ns(t) -> int:
    return int(t.sec) * 1_000_000_000 + int(t.nanosec)


def _delivery(t: float, role: str, msg, info, kind: str) -> Delivery | None:
    if role == "odom":
        return Delivery(t, ODOM, msg)  # read as stack.msgs.Odometry (fixed_layout)
    if role == "scan":  # read as stack.msgs.LaserScan by fixed_layout, else converted
        return Delivery(t, SCAN, msg if isinstance(msg, LaserScan) else to_laser_scan(msg))
    if role == "image":
        return Delivery(t, IMAGE, (to_image(msg), info))
    if role == "truth":
        return Delivery(t, GROUND_TRUTH, _true_pose(msg, kind))
    if role == "initialpose":
        return Delivery(t, INITIAL_POSE, to_pose_with_covariance(msg.pose))
    if role == "map":
        return Delivery(t, MAP, to_occupancy_grid(msg))
    if role == "events":
        event = _event(msg.data)
        return None if event is None or event.kind == LOCALIZER_NOTE else Delivery(t, EVENT, event)
    return None


def _true_pose(msg, kind: str) -> TruePose:
    """PoseStamped (read as a fixed_layout.StampedPose), Odometry or PoseWithCovarianceStamped
    -> TruePose at the header's stamp."""
    if kind == POSE_STAMPED:
        return TruePose(msg.sec + msg.nanosec * 1e-9, Pose(Point(*msg.position), Quaternion(*msg.orientation)),
                        _floor_of(msg.frame_id))
    s = msg.header.stamp
    pose = msg.pose.pose
    floor = _FLOOR_FRAME.match(msg.header.frame_id)
    return TruePose(s.sec + s.nanosec * 1e-9, to_pose(pose), int(floor.group(1)) if floor else None)


def _floor_of(frame_id: str) -> int | None:
    """The floor a ground truth's frame names (map_<n>), else None; per frame name once."""
    if frame_id not in _FLOORS:
        floor = _FLOOR_FRAME.match(frame_id)
        _FLOORS[frame_id] = int(floor.group(1)) if floor else None
        if len(_FLOORS) > 256:
            _FLOORS.pop(next(iter(_FLOORS)))
    return _FLOORS[frame_id]


_FLOORS: dict[str, int | None] = {}


def _event(text: str) -> Event | None:
    try:
        doc = json.loads(text)
        return Event(str(doc["kind"]), str(doc.get("detail", "")))
    except (ValueError, KeyError, TypeError):
        return None  # a bag's own /events in another format: not ours to score


def to_occupancy_grid(msg) -> OccupancyGrid:
    """nav_msgs/OccupancyGrid -> stack.maps.OccupancyGrid (row 0 = smallest y, as ROS)."""
    info = msg.info
    o = info.origin
    data = np.asarray(msg.data, dtype=np.int8).reshape(info.height, info.width)
    # resolution is a float32 on the wire: take the shortest decimal that rounds to it (0.05,
    # not 0.0500000007), the value the map's YAML gave
    resolution = float(str(np.float32(info.resolution)))
    return OccupancyGrid(data, resolution, (o.position.x, o.position.y,
                                                  Quaternion(o.orientation.x, o.orientation.y, o.orientation.z,
                                                             o.orientation.w).yaw()))


def run_metadata(path) -> dict:
    """What the run that wrote the trace stored about itself ({} for a real robot's bag or
    a trace whose summary is damaged)."""
    path = Path(path)
    if path.name == "metadata.yaml":
        path = path.parent
    if path.is_dir():  # a twin's bag directory stores it in its MCAP file; ros2 bag record's stores none
        path = next(iter(sorted(path.glob("*.mcap"))), path)
    if not path.is_file():
        return {}
    try:
        with open(path, "rb") as f:
            for record in make_reader(f).iter_metadata():
                if record.name == RUN_METADATA:
                    return {k: json.loads(v) for k, v in record.metadata.items()}
    except Exception:  # noqa: BLE001 - damage is reported by the message reader, not here
        return {}
    return {}
