"""Re-shaped copies of an MCAP trace for the replay tests: topics left out, renamed, delayed or
doubled, messages thinned (`from trace_copies import copy_trace`; tests/ is on sys.path)."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

from mcap.reader import make_reader
from mcap.writer import Writer


def copy_trace(src: Path, dst: Path, *, drop=(), keep: Callable[[str, int], bool] | None = None,
               rename: dict[str, str] | None = None, delay: dict[str, float] | None = None,
               double: dict[str, str] | None = None,
               metadata: Callable[[str, dict[str, str]], dict[str, str]] | None = None) -> Path:
    """The trace at `src` written to `dst`, metadata records included: without the topics in
    `drop` (not even their channels), with only the messages for which keep(topic, index on its
    topic) holds, topics renamed by `rename`, the messages of the topics in `delay` logged that
    many seconds later, and those of each topic in `double` also on a second channel of the
    name it maps to (the same messages on two topics). Topics are named as in `src`.
    `metadata(name, record)` gives each metadata record's new key -> string pairs."""
    rename, delay, double = rename or {}, delay or {}, double or {}
    with open(src, "rb") as f, open(dst, "wb") as out:
        reader, writer = make_reader(f), Writer(out)
        writer.start(profile="ros2", library="test")
        summary = reader.get_summary()
        schemas = {sid: writer.register_schema(s.name, s.encoding, s.data) for sid, s in summary.schemas.items()}
        channels = {cid: [writer.register_channel(name, c.message_encoding, schemas[c.schema_id], c.metadata)
                          for name in (rename.get(c.topic, c.topic), double.get(c.topic)) if name]
                    for cid, c in summary.channels.items() if c.topic not in drop}
        for record in reader.iter_metadata():
            writer.add_metadata(record.name, metadata(record.name, dict(record.metadata)) if metadata
                                else record.metadata)
        seen: dict[str, int] = {}
        for _, channel, m in reader.iter_messages(log_time_order=False):
            index = seen[channel.topic] = seen.get(channel.topic, -1) + 1
            if channel.id not in channels or (keep is not None and not keep(channel.topic, index)):
                continue
            log_time = m.log_time + int(delay.get(channel.topic, 0.0) * 1e9)
            for written in channels[channel.id]:
                writer.add_message(written, log_time, m.data, m.publish_time, m.sequence)
        writer.finish()
    return dst
