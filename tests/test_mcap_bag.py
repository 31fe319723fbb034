"""harness.trace.mcap_bag reads a one-file MCAP bag directory as rosbags does (the reader it
replaces for such bags, kept as the oracle: harness.trace.bag._read_rosbags): the same topics,
types, counts, skipped and unread topics, the same messages in the same order, and the same
stream (every delivery of harness.trace.source equal, arrays to the bit); its messages in
rosbags' order when log times go back across chunks; and what it does not cover (split
files, another storage, a damaged chunk, bad metadata) left to rosbags, as before."""

from __future__ import annotations

import dataclasses
import math
import shutil

import numpy as np
import pytest
import yaml

import harness.trace.bag as bag_module
from harness.trace.bag import read_bag
from harness.trace.inputs import BagInputs
from harness.trace.mcap_bag import mcap_file, read_mcap_bag
from harness.trace.source import TraceSource, _wanted


@pytest.fixture(scope="module")
def bag_dir(tmp_path_factory, drive_scenario):
    from harness.scenario.loader import load_scenario
    from harness.scenario.runner import run_scenario

    out = tmp_path_factory.mktemp("mcap_bag")
    (out / "s.yaml").write_text(drive_scenario(distance=1.5))
    run_scenario(load_scenario(out / "s.yaml"), seed=0, record=out / "run")
    return out / "run"


def _rosbags(path, wanted=None):
    return bag_module._read_rosbags(path, path, None, wanted)


def deep_equal(a, b, where="") -> list[str]:
    """Differences between two decoded values: dataclasses, objects and tuples field by field, arrays
    by dtype, shape and bytes, floats by value and sign (NaN equal to NaN)."""
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        a, b = np.asarray(a), np.asarray(b)
        return [] if (a.dtype, a.shape, a.tobytes()) == (b.dtype, b.shape, b.tobytes()) else [f"{where}: arrays"]
    if type(a) is not type(b):
        return [f"{where}: {type(a).__name__} vs {type(b).__name__}"]
    if dataclasses.is_dataclass(a):
        return [d for f in dataclasses.fields(a) for d in deep_equal(getattr(a, f.name), getattr(b, f.name),
                                                                       f"{where}.{f.name}")]
    if isinstance(a, (tuple, list)):
        if len(a) != len(b):
            return [f"{where}: lengths {len(a)} vs {len(b)}"]
        return [d for i, (x, y) in enumerate(zip(a, b, strict=True)) for d in deep_equal(x, y, f"{where}[{i}]")]
    if hasattr(a, "__dict__") and not isinstance(a, type):  # OccupancyGrid and other plain classes
        return [d for k in vars(a) for d in deep_equal(vars(a)[k], vars(b).get(k), f"{where}.{k}")]
    if isinstance(a, float):
        same = (a == b and math.copysign(1, a) == math.copysign(1, b)) or (math.isnan(a) and math.isnan(b))
        return [] if same else [f"{where}: {a!r} vs {b!r}"]
    return [] if a == b else [f"{where}: {a!r} vs {b!r}"]


def test_the_listing_and_messages_are_rosbags(bag_dir):
    wanted = lambda listing: _wanted(listing, BagInputs())  # noqa: E731
    for w in (None, wanted):
        fast, slow = read_mcap_bag(bag_dir, w), _rosbags(bag_dir, w)
        assert fast is not None and fast.how == "mcap-index"
        assert (fast.types, fast.skipped, fast.unread, fast.files) == (slow.types, slow.skipped, slow.unread, slow.files)
        assert fast.counts() == slow.counts() and fast.message_count == slow.message_count
        assert [(m.topic, m.log_time_ns) for m in fast.messages] == [(m.topic, m.log_time_ns) for m in slow.messages]
    assert read_bag(bag_dir).how == "mcap-index"


def test_the_stream_is_the_one_rosbags_gave(bag_dir, monkeypatch):
    fast = TraceSource(bag_dir)
    monkeypatch.setattr(bag_module, "read_mcap_bag", lambda *a: None)
    slow = TraceSource(bag_dir)
    assert (fast.bag.how, slow.bag.how) == ("mcap-index", "rosbags")
    assert len(fast.deliveries) == len(slow.deliveries) > 100
    assert {d.topic for d in fast.deliveries} >= {"/scan", "/odom", "/ground_truth", "/map", "/tf_static"}
    diffs = [d for i, (a, b) in enumerate(zip(fast.deliveries, slow.deliveries, strict=True))
             for d in deep_equal(a, b, f"delivery {i} {a.topic}")]
    assert not diffs, diffs[:5]
    assert (fast.describe(), fast.messages, fast.truncated) == (slow.describe(), slow.messages, slow.truncated)


def test_log_times_going_back_across_chunks_come_in_rosbags_order(tmp_path):
    """A bag written with tiny chunks and messages whose log times go back and repeat."""
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore

    ts = get_typestore(Stores.ROS2_HUMBLE)
    String = ts.types["std_msgs/msg/String"]
    path = tmp_path / "bag"
    with Writer(path, version=8, storage_plugin=StoragePlugin.MCAP) as w:
        a = w.add_connection("/a", String.__msgtype__, typestore=ts)
        b = w.add_connection("/b", String.__msgtype__, typestore=ts)
        for k, t in enumerate([5, 3, 3, 9, 1, 3, 7, 7, 2, 8, 0, 3]):
            w.write(a if k % 3 else b, t * 1000, ts.serialize_cdr(String(data=f"m{k}"), String.__msgtype__))
    fast, slow = read_mcap_bag(path), _rosbags(path)
    # one indexed, chunked MCAP file is what rosbags writes by default: the reader must take it
    assert fast is not None, "read_mcap_bag left a plain rosbags-written MCAP bag to rosbags"
    got = [(m.topic, m.log_time_ns, m.ros_msg.data) for m in fast.messages]
    assert got == [(m.topic, m.log_time_ns, m.ros_msg.data) for m in slow.messages]
    assert [t for _, t, _ in got] == sorted(t for _, t, _ in got)


def test_what_it_does_not_cover_is_left_to_rosbags(bag_dir, tmp_path):
    split = tmp_path / "split"
    shutil.copytree(bag_dir, split)
    (mcap,) = split.glob("*.mcap")
    shutil.copy(mcap, split / "run_1.mcap")  # a second file: split bags go through rosbags
    assert mcap_file(split) is None and read_mcap_bag(split) is None

    other = tmp_path / "other"
    shutil.copytree(bag_dir, other)
    meta = other / "metadata.yaml"
    doc = yaml.safe_load(meta.read_text())
    doc["rosbag2_bagfile_information"]["storage_identifier"] = "sqlite3"
    meta.write_text(yaml.safe_dump(doc))
    assert read_mcap_bag(other) is None
    meta.write_text("rosbag2_bagfile_information: [not, a, mapping")
    assert read_mcap_bag(other) is None

    damaged = tmp_path / "damaged"
    shutil.copytree(bag_dir, damaged)
    (mcap,) = damaged.glob("*.mcap")
    data = bytearray(mcap.read_bytes())
    from mcap.reader import make_reader

    with open(mcap, "rb") as f:
        chunk = sorted(make_reader(f).get_summary().chunk_indexes, key=lambda c: c.chunk_start_offset)[1]
    data[chunk.chunk_start_offset + chunk.chunk_length - 5] ^= 0xFF  # inside the chunk's compressed records
    mcap.write_bytes(bytes(data))
    assert read_mcap_bag(damaged) is None  # rosbags reads it and says what is wrong, as before


def test_a_replay_of_the_bag_directory_imports_no_rosbags(bag_dir):
    """rosbags (its metadata, QoS and type-store parsing) is what this reader saves: a replay of a
    one-file MCAP bag directory never imports it, nor ruamel.yaml (docs/amcl_speed.md)."""
    import subprocess
    import sys

    code = f"""
import sys
from harness.replay import replay
r = replay({str(bag_dir)!r}, method="amcl")
assert r.scans > 0 and r.scored
print(sorted(m for m in sys.modules if m.split(".")[0] in ("rosbags", "ruamel")))
"""
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip().splitlines()[-1] == "[]"
