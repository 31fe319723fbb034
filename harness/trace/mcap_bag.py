"""The messages of a rosbag2 directory stored as one indexed MCAP file (what `twin run
--record DIR` and `ros2 bag record -s mcap` write), read straight from its chunks.

rosbags' AnyReader reads the same bag in about four times the CPU (docs/amcl_speed.md): it
parses every topic's QoS profiles in metadata.yaml and in the MCAP channels with ruamel.yaml,
every message definition, builds the ROS 2 Humble type store, and reads each record through
small file-like reads. Here the MCAP summary comes from the `mcap` package (schemas,
channels, chunk indexes, statistics), each chunk is read whole, checked against its CRC,
decompressed and walked record by record with `struct`, and only the wanted channels'
messages are kept. Their order is rosbags': by log time, ties in file order (rosbags sorts
each chunk by log time and merges the chunks by log time, then chunk offset), and, as rosbags
reads through the chunk index, only messages within their chunk's stated time range.
Messages are decoded by `fixed_layout` (the bulk types) or `mcap_ros2`'s decoder built from
the file's own schema (what `harness.trace.reader` uses for a single .mcap).

Anything this reader does not cover (another storage, split files, no summary, chunk
index or statistics, an unknown compression, a CRC or length that does not fit) returns
None, and the caller reads the bag through rosbags as before, which reads it or says
what is wrong.
"""

from __future__ import annotations

import struct
import zlib
from pathlib import Path

from . import fixed_layout
from .reader import TraceError, TraceMessage

_RECORD = struct.Struct("<BQ")  # opcode, length
_MESSAGE = struct.Struct("<HIQQ")  # channel id, sequence, log time, publish time
_MESSAGE_OP = 0x05
_CHUNK_CRC = struct.Struct("<I")  # at offset 1 + 8 + 3 * 8 of the chunk record
_STRING_LEN = struct.Struct("<I")
_U64 = struct.Struct("<Q")


class Unsupported(Exception):
    """The bag is not of the form this reader covers: read it through rosbags."""


def mcap_file(directory: Path) -> Path | None:
    """The one MCAP file of a rosbag2 directory whose metadata.yaml names only it, else None."""
    import yaml  # PyYAML's C loader: the metadata's QoS strings stay strings

    try:
        doc = yaml.load((directory / "metadata.yaml").read_text(), Loader=getattr(yaml, "CSafeLoader", yaml.SafeLoader))
        info = doc["rosbag2_bagfile_information"]
        files = info["relative_file_paths"]
        if info.get("storage_identifier") != "mcap" or not isinstance(files, list) or len(files) != 1:
            return None
        path = directory / str(files[0])
    except Exception:  # noqa: BLE001 - any doubt about the metadata: rosbags reads it and says what is wrong
        return None
    mcaps = list(directory.glob("*.mcap"))
    return path if path.suffix == ".mcap" and path.is_file() and mcaps == [path] else None


def read_mcap_bag(directory: Path, wanted=None):
    """BagContents of the bag directory (harness.trace.bag.read_bag's `wanted`), or None
    when it is not one indexed MCAP file this reader covers (module docstring)."""
    from .bag import USED_TYPES, BagContents, _selection

    path = mcap_file(directory)
    if path is None:
        return None
    try:
        with open(path, "rb") as f:
            summary, chunks = _index(f)
            channels = dict(sorted(summary.channels.items()))
            kinds = {cid: summary.schemas[c.schema_id].name for cid, c in channels.items()}
            counts_by_id = summary.statistics.channel_message_counts
            types: dict[str, str] = {}
            counts: dict[str, int] = {}
            for cid, c in channels.items():
                types[c.topic] = kinds[cid]
                counts[c.topic] = counts.get(c.topic, 0) + int(counts_by_id.get(cid, 0))
            chosen = _selection(directory, wanted, types, counts)
            contents = BagContents(directory, types=types, files=[path], how="mcap-index")
            used = {}
            for cid, c in channels.items():
                n = int(counts_by_id.get(cid, 0))
                if kinds[cid] not in USED_TYPES:
                    contents.skipped[c.topic] = contents.skipped.get(c.topic, 0) + n
                elif chosen is not None and c.topic not in chosen:
                    contents.unread[c.topic] = contents.unread.get(c.topic, 0) + n
                else:
                    used[cid] = c
            raw = _messages(f, chunks, used)
    except Unsupported:
        return None
    decoders = _Decoders(summary)
    reads = {cid: fixed_layout.decoder(kinds[cid], decoders.general(cid, c)) for cid, c in used.items()}
    append = contents.messages.append
    for log_time, cid, data in raw:
        try:
            msg = reads[cid](data)
        except Exception as err:  # noqa: BLE001 - any decoding failure is this message's
            raise TraceError(f"{directory}: cannot decode the message on {used[cid].topic} at "
                             f"t={log_time * 1e-9:.9f} s as {kinds[cid]}: {err}") from err
        append(TraceMessage(used[cid].topic, log_time, msg))
    return contents


def _index(f):
    """The file's summary and its chunk indexes in file order; Unsupported when it has no
    summary, no statistics or no chunks, or a chunk compressed other than zstd or not at all."""
    from mcap.reader import make_reader

    try:
        summary = make_reader(f).get_summary()
    except Exception as err:  # noqa: BLE001 - a damaged summary: rosbags decides
        raise Unsupported(str(err)) from err
    if summary is None or summary.statistics is None or not summary.chunk_indexes:
        raise Unsupported("no summary, statistics or chunk index")
    if any(c.compression not in ("", "zstd") for c in summary.chunk_indexes):
        raise Unsupported("chunk compression")
    if any(c.schema_id not in summary.schemas for c in summary.channels.values()):
        raise Unsupported("a channel without its schema")
    return summary, sorted(summary.chunk_indexes, key=lambda c: c.chunk_start_offset)


def _messages(f, chunks, used: dict) -> list[tuple[int, int, memoryview]]:
    """(log time, channel id, data) of the messages on `used` channels, in rosbags' order."""
    import zstandard

    decompress = zstandard.ZstdDecompressor().decompress
    out: list[tuple[int, int, memoryview]] = []
    in_order = True
    last = -1
    for chunk in chunks:
        f.seek(chunk.chunk_start_offset)
        record = f.read(chunk.chunk_length)
        if len(record) != chunk.chunk_length or record[0] != 0x06:
            raise Unsupported("chunk record")
        (crc,) = _CHUNK_CRC.unpack_from(record, 33)
        (n,) = _STRING_LEN.unpack_from(record, 37)
        pos = 41 + n
        (size,) = _U64.unpack_from(record, pos)
        data = record[pos + 8:pos + 8 + size]
        if len(data) != size or size != chunk.compressed_size:
            raise Unsupported("chunk length")
        try:
            body = decompress(data, max_output_size=chunk.uncompressed_size) if chunk.compression else data
        except zstandard.ZstdError as err:
            raise Unsupported(f"chunk: {err}") from err
        if len(body) != chunk.uncompressed_size or (crc and zlib.crc32(body) != crc):
            raise Unsupported("chunk size or CRC")
        view = memoryview(body)
        start, stop = chunk.message_start_time, chunk.message_end_time + 1
        p, end = 0, len(body)
        unpack_record, unpack_message = _RECORD.unpack_from, _MESSAGE.unpack_from
        while p < end:
            if p + 9 > end:
                raise Unsupported("record header")
            op, length = unpack_record(body, p)
            nxt = p + 9 + length
            if nxt > end:
                raise Unsupported("record length")
            if op == _MESSAGE_OP:
                if length < 22:
                    raise Unsupported("message record length")
                cid, _, log_time, _ = unpack_message(body, p + 9)
                if cid in used and start <= log_time < stop:
                    out.append((log_time, cid, view[p + 31:nxt]))
                    in_order = in_order and log_time >= last
                    last = log_time
            p = nxt
    if not in_order:
        out.sort(key=lambda m: m[0])  # stable: ties keep file order
    return out


class _Decoders:
    """A general CDR decoder per channel (mcap_ros2's, from the channel's schema), made on
    first use: most messages never need one."""

    def __init__(self, summary) -> None:
        self.summary = summary
        self._made: dict[int, object] = {}
        self._factory = None

    def general(self, cid: int, channel):
        made = self._made.get(("fn", cid))
        if made is not None:
            return made

        def deserialize(data, kind):
            decoder = self._made.get(cid)
            if decoder is None:
                if self._factory is None:
                    from mcap_ros2.decoder import DecoderFactory

                    self._factory = DecoderFactory()
                decoder = self._factory.decoder_for(channel.message_encoding, self.summary.schemas[channel.schema_id])
                if decoder is None:
                    raise TraceError(f"no ROS 2 decoder for encoding {channel.message_encoding!r}")
                self._made[cid] = decoder
            return decoder(bytes(data))
        self._made[("fn", cid)] = deserialize
        return deserialize
