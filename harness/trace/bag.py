"""Read what `ros2 bag record` writes, or a twin trace, as one list of messages.

Accepted: a rosbag2 directory (its metadata.yaml, MCAP or sqlite3 storage, split into
several files), that directory's metadata.yaml, a single .db3, and a single .mcap (a twin
trace or a bag file). A bag directory of one indexed MCAP file is read from its chunks
(`harness.trace.mcap_bag`, in rosbags' order and with its checks); other bag directories and
.db3 files are read through rosbags
(`rosbags.highlevel.AnyReader`, messages without embedded definitions decoded with the
ROS 2 Humble typestore). A single .mcap, and the .mcap files of a directory rosbags
cannot open (a recording killed before it wrote metadata.yaml, or a file cut short), go
through `harness.trace.reader.read_trace`, which reads a damaged file up to its damage.
"""

from __future__ import annotations

import logging
import re
from dataclasses import dataclass, field
from pathlib import Path

from . import fixed_layout
from .mcap_bag import read_mcap_bag
from .reader import TraceError, TraceMessage, read_trace

log = logging.getLogger(__name__)

METADATA = "metadata.yaml"
# the message types a replay can use (harness.trace.inputs); a bag's other topics (point
# clouds, diagnostics, a team's own messages) are listed but never decoded
USED_TYPES = frozenset({
    "sensor_msgs/msg/LaserScan", "nav_msgs/msg/Odometry", "geometry_msgs/msg/PoseStamped",
    "geometry_msgs/msg/PoseWithCovarianceStamped", "nav_msgs/msg/OccupancyGrid", "tf2_msgs/msg/TFMessage",
    "sensor_msgs/msg/Image", "sensor_msgs/msg/CompressedImage", "sensor_msgs/msg/CameraInfo", "std_msgs/msg/String",
})


@dataclass
class BagContents:
    path: Path
    messages: list[TraceMessage] = field(default_factory=list)  # in the order read (time order for rosbags)
    types: dict[str, str] = field(default_factory=dict)  # topic -> message type, e.g. sensor_msgs/msg/LaserScan
    truncated: bool = False  # a file was cut short or damaged: its messages up to the damage
    error: str | None = None
    files: list[Path] = field(default_factory=list)  # the storage files read
    how: str = ""  # "rosbags" or "mcap" (the damage-tolerant reader)
    skipped: dict[str, int] = field(default_factory=dict)  # topics of types replay never uses -> messages, not decoded
    unread: dict[str, int] = field(default_factory=dict)  # topics of used types this reading did not want -> messages

    @property
    def message_count(self) -> int:
        return len(self.messages) + sum(self.skipped.values()) + sum(self.unread.values())

    def counts(self) -> dict[str, int]:
        out: dict[str, int] = dict.fromkeys(self.types, 0)
        out.update(self.skipped)
        out.update(self.unread)
        for m in self.messages:
            out[m.topic] = out.get(m.topic, 0) + 1
        return out

    def listing(self) -> str:
        """The bag's topics with their types and message counts, for error messages."""
        counts = self.counts()
        return ", ".join(f"{t} ({self.types.get(t, '?')}, {n})" for t, n in sorted(counts.items())) or "none"


def read_bag(path, wanted=None) -> BagContents:
    """Every message of the bag or trace at `path`; raises TraceError naming the path when it
    is none of the accepted forms or cannot be read. `wanted(listing)`, when given, is called
    with a BagContents holding only the bag's topics, types and message counts (`unread`,
    from the bag's metadata or index) and returns the topics to decode (None: all); the
    others stay counted in `unread`. A file without an index is decoded whole. The
    ground truth's PoseStamped and TF's TFMessage come as `fixed_layout` tuples."""
    path = Path(path)
    if path.name == METADATA and path.is_file():
        path = path.parent
    if path.is_dir():
        return _read_directory(path, wanted)
    if path.suffix == ".db3":
        return _read_rosbags(path, path, [path], wanted)
    return _read_mcap_files(path, [path], wanted)


def _selection(path: Path, wanted, types: dict[str, str], counts: dict[str, int]) -> set[str] | None:
    """The topics to decode: those of used types that `wanted` asks for (None: all of them)."""
    if wanted is None:
        return None
    listing = BagContents(path, types=dict(types), unread={t: counts.get(t, 0) for t in types})
    chosen = wanted(listing)
    return None if chosen is None else set(chosen)


def _read_directory(path: Path, wanted=None) -> BagContents:
    mcaps = sorted(path.glob("*.mcap"), key=_split_index)
    db3s = sorted(path.glob("*.db3"), key=_split_index)
    if (path / METADATA).is_file():
        fast = read_mcap_bag(path, wanted)  # one indexed MCAP file: its chunks read directly
        if fast is not None:
            return fast
        try:
            return _read_rosbags(path, path, None, wanted)
        except TraceError as err:
            if not mcaps:
                raise
            log.warning("%s; reading its .mcap files up to any damage instead", err)
            return _read_mcap_files(path, mcaps, wanted)
    if mcaps:
        log.warning("%s: no %s (a recording stopped before it closed?): reading its %d .mcap file(s)",
                    path, METADATA, len(mcaps))
        return _read_mcap_files(path, mcaps, wanted)
    if db3s:
        log.warning("%s: no %s: reading its %d .db3 file(s)", path, METADATA, len(db3s))
        contents = BagContents(path, how="rosbags")
        for f in db3s:
            part = _read_rosbags(f, f, [f])  # split files of an unfinished bag: every topic
            contents.messages += part.messages
            contents.types.update(part.types)
            contents.files.append(f)
        return contents
    raise TraceError(f"{path}: a directory that is no rosbag2 bag: no {METADATA}, no .mcap or .db3 files "
                     f"(it holds {', '.join(sorted(p.name for p in path.iterdir())[:10]) or 'nothing'})")


def _read_rosbags(path: Path, bag: Path, files: list[Path] | None, wanted=None) -> BagContents:
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    contents = BagContents(path, how="rosbags")
    try:
        with AnyReader([bag], default_typestore=get_typestore(Stores.ROS2_HUMBLE)) as reader:
            contents.types = {c.topic: c.msgtype for c in reader.connections}
            contents.files = files or sorted(p for p in bag.iterdir() if p.suffix in (".mcap", ".db3"))
            counts: dict[str, int] = {}
            for c in reader.connections:
                counts[c.topic] = counts.get(c.topic, 0) + c.msgcount
            chosen = _selection(path, wanted, contents.types, counts)
            used = []
            for c in reader.connections:
                if c.msgtype not in USED_TYPES:
                    contents.skipped[c.topic] = contents.skipped.get(c.topic, 0) + c.msgcount
                elif chosen is not None and c.topic not in chosen:
                    contents.unread[c.topic] = contents.unread.get(c.topic, 0) + c.msgcount
                else:
                    used.append(c)
            for connection, log_time, raw in reader.messages(connections=used):
                try:
                    msg = fixed_layout.decode(raw, connection.msgtype, reader.deserialize)
                except Exception as err:  # noqa: BLE001 - any decoding failure is this message's
                    raise TraceError(f"{path}: cannot decode the message on {connection.topic} at "
                                     f"t={log_time * 1e-9:.9f} s as {connection.msgtype}: {err}") from err
                contents.messages.append(TraceMessage(connection.topic, log_time, msg))
    except TraceError:
        raise
    except Exception as err:  # noqa: BLE001 - rosbags' errors (ReaderError, AnyReaderError, sqlite3, mcap)
        raise TraceError(f"{path}: cannot read the bag: {type(err).__name__}: {err}") from err
    return contents


def _read_mcap_files(path: Path, files: list[Path], wanted=None) -> BagContents:
    contents = BagContents(path, files=list(files), how="mcap")
    listings = [_listing(f) for f in files]
    chosen = None
    if wanted is not None and all(x is not None for x in listings):
        types, counts = {}, {}
        for listing in listings:
            for topic, (kind, n) in listing.items():
                types.setdefault(topic, kind)
                counts[topic] = counts.get(topic, 0) + n
        chosen = _selection(path, wanted, types, counts)
    for f, listing in zip(files, listings, strict=True):
        skipped = None if listing is None else {t: kn for t, kn in listing.items() if kn[0] not in USED_TYPES}
        unread = {} if listing is None or chosen is None else {
            t: kn for t, kn in listing.items() if kn[0] in USED_TYPES and t not in chosen}
        topics = None if listing is None or not (skipped or unread) else set(listing) - set(skipped) - set(unread)
        it = read_trace(f, topics=topics, fixed_layout=True)
        contents.messages += list(it)
        for into, part in ((contents.skipped, skipped or {}), (contents.unread, unread)):
            for topic, (kind, n) in part.items():
                contents.types.setdefault(topic, kind)
                into[topic] = into.get(topic, 0) + n
        for topic, kind in it.types.items():
            contents.types.setdefault(topic, kind)
        if it.truncated:
            contents.truncated = True
            contents.error = it.error if len(files) == 1 else f"{f.name}: {it.error}"
    return contents


def _summary(f: Path):
    from mcap.reader import make_reader

    try:
        with open(f, "rb") as stream:
            return make_reader(stream).get_summary()
    except Exception:  # noqa: BLE001 - a damaged summary: read_trace reads the file linearly
        return None


def _listing(f: Path) -> dict[str, tuple[str, int]] | None:
    """The topics of an indexed .mcap with their types and message counts; None when the
    file has no readable summary (then every topic is read)."""
    summary = _summary(f)
    if summary is None or summary.statistics is None:
        return None
    counts = summary.statistics.channel_message_counts
    out: dict[str, tuple[str, int]] = {}
    for cid, c in summary.channels.items():
        schema = summary.schemas.get(c.schema_id)
        kind, n = (schema.name if schema is not None else "?"), int(counts.get(cid, 0))
        out[c.topic] = (kind, out[c.topic][1] + n if c.topic in out else n)
    return out


def _split_index(p: Path) -> tuple[int, str]:
    """rosbag2 names split files <bag>_0.mcap, <bag>_1.mcap, ..., <bag>_10.mcap: by number."""
    m = re.search(r"_(\d+)$", p.stem)
    return (int(m.group(1)) if m else -1, p.name)
