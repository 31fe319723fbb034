"""Replay is honest (issue 11, item 4): a trace that cannot be a run's stream (not MCAP, no
messages, no /scan or no /odom after the topic renames) is exit 2 with the reason, and a
replay whose estimates are off the map for most of the run is never scored a success."""

from __future__ import annotations

import json
import math
import re
from pathlib import Path

import numpy as np
import pytest
from trace_copies import copy_trace

from harness.cli import main
from harness.replay import OFF_MAP_LIMIT, off_map_fraction, replay
from harness.trace import TraceError, TraceWriter
from harness.trace.source import TraceSource
from stack.maps import OccupancyGrid

BAD_INPUT = 2


@pytest.fixture
def recorded(recorded_drive):
    """(folder, RunResult) of the shared recorded drive (tests/conftest.py): run.mcap in the
    folder, where these tests write their copies."""
    return recorded_drive.trace.parent, recorded_drive.result


def error_of(capsys) -> str:
    captured = capsys.readouterr()
    assert "Traceback" not in captured.err
    return captured.err


def tiny_map(directory: Path, origin=(100.0, 100.0)) -> Path:
    """A 1 x 1 free map far from the corridor: the whole trace is off it."""
    grid = OccupancyGrid.from_occupied([[False]], [[True]], 0.05, (*origin, 0.0))
    grid.save(directory / "tiny.yaml")
    return directory / "tiny.yaml"


# ------------------------------------------------------------------ traces that cannot be replayed
@pytest.mark.parametrize("content, reason", [
    (b"", "an empty file (0 bytes): no messages to replay"),
    (b"\x89MCAP", "no messages to replay: the file is cut short or damaged before its first message"),
    (b"\x89MCAP0\r\n" + b"garbage" * 20, "no messages to replay: the file is cut short or damaged"),
    (b"this is not a trace at all\n", "not an MCAP file"),
])
def test_a_trace_with_no_messages_or_not_mcap_is_exit_2(recorded, capsys, content, reason):
    out, _ = recorded
    path = out / "bad.mcap"
    path.write_bytes(content)
    tiny = tiny_map(out)
    for extra in ([], ["--map", str(tiny)]):  # with or without a map: never "0 messages", exit 0
        assert main(["replay", str(path), *extra]) == BAD_INPUT
        err = error_of(capsys)
        assert f"twin: error: {path}: " in err and reason in err, err
    with pytest.raises(TraceError, match=re.escape(reason)):
        TraceSource(path)


def test_the_first_bytes_of_a_real_trace_are_no_trace(recorded, capsys):
    out, _ = recorded
    cut = out / "cut.mcap"
    cut.write_bytes((out / "run.mcap").read_bytes()[:5])
    assert main(["replay", str(cut)]) == BAD_INPUT
    assert "cut short or damaged before its first message" in error_of(capsys)


@pytest.mark.parametrize("topic", ["/scan", "/odom"])
def test_a_trace_without_scan_or_odom_is_exit_2_naming_the_topic(recorded, capsys, topic):
    out, _ = recorded
    # without /tf too: the twin's /tf carries odom -> base_footprint, odometry enough for a replay
    path = copy_trace(out / "run.mcap", out / f"no{topic[1:]}.mcap", drop={topic, "/tf"})
    assert main(["replay", str(path)]) == BAD_INPUT
    err = error_of(capsys)
    assert f"{path}: no {topic} messages" in err and "Its topics: " in err and "/ground_truth" in err
    assert "no /ground_truth" not in err
    option = {"/scan": "--scan-topic", "/odom": "--odom-topic"}[topic]
    assert option in err


def test_a_trace_without_odom_replays_from_its_tf_to_the_same_estimates(recorded):
    out, _ = recorded
    with_odom = replay(out / "run.mcap")
    from_tf = replay(copy_trace(out / "run.mcap", out / "tf_odom.mcap", drop={"/odom"}))
    assert from_tf.inputs["odom"] == "TF odom -> base_footprint"
    a, b = (np.array([pose for _, pose, _ in r.estimates]) for r in (with_odom, from_tf))
    assert a.shape == b.shape and np.abs(a - b).max() < 1e-12
    def scored(r):  # the update times are wall-clock
        return {k: v for k, v in r.metrics.items() if "update" not in k}
    assert scored(from_tf) == pytest.approx(scored(with_odom), abs=1e-12)


def test_topics_are_found_by_type_and_a_wrong_name_is_exit_2_listing_the_topics(recorded, capsys):
    out, result = recorded
    path = copy_trace(out / "run.mcap", out / "bag.mcap", rename={"/scan": "/base_scan", "/odom": "/wheel/odom"})
    assert main(["replay", str(path), "--json"]) == 0  # the only LaserScan and Odometry topics
    doc = json.loads(capsys.readouterr().out)
    assert doc["inputs"]["scan"] == "/base_scan (sensor_msgs/msg/LaserScan)"
    assert doc["inputs"]["odom"] == "/wheel/odom (nav_msgs/msg/Odometry)"
    assert doc["metrics"]["success"] == 1.0 and doc["failures"] == []
    assert doc["schema"] == "loc_twin.replay/1"  # numbers as numbers, an infinite one null and named (docs/json.md)
    assert all(v is None or type(v) in (int, float) for v in doc["metrics"].values())
    assert all(doc["metrics"][k.split(".", 1)[1]] is None for k in doc["infinite"] if k.startswith("metrics."))
    assert {k: v for k, v in doc["infinite"].items() if k.startswith("metrics.")} == \
        {f"metrics.{k}": 1 if v > 0 else -1 for k, v in result.metrics.items() if math.isinf(v)}
    assert len(doc["estimates"]) == len(result.record.samples)
    for option, name, says in [("--odom-topic", "/odom_typo", "the bag has no topic /odom_typo"),
                               ("--scan-topic", "/scan", "the bag has no topic /scan"),
                               ("--truth-topic", "/gt", "the bag has no topic /gt"),
                               ("--truth-topic", "/base_scan", "its messages are sensor_msgs/msg/LaserScan")]:
        assert main(["replay", str(path), option, name]) == BAD_INPUT  # never exit 0 "no ground truth"
        err = error_of(capsys)
        assert f"{option} {name}: {says}" in err, err
        assert "/ground_truth (geometry_msgs/msg/PoseStamped, " in err and "/wheel/odom (nav_msgs/msg/Odometry, " in err


def test_two_scan_topics_and_no_default_name_is_exit_2_naming_both(recorded, capsys):
    out, _ = recorded
    # a second LaserScan topic, same messages
    two = copy_trace(out / "run.mcap", out / "two.mcap", rename={"/scan": "/front/scan"}, double={"/scan": "/rear/scan"})
    assert main(["replay", str(two)]) == BAD_INPUT
    err = error_of(capsys)
    assert "2 LaserScan topics and none named /scan: /front/scan, /rear/scan; choose one with --scan-topic" in err
    assert main(["replay", str(two), "--scan-topic", "/rear/scan"]) == 0
    capsys.readouterr()


def test_a_message_of_the_wrong_type_is_exit_2(recorded, capsys):
    out, _ = recorded
    path = out / "wrong.mcap"
    with TraceWriter(path) as w:
        w.write("/odom", {"data": "not odometry"}, w_stamp(), type_name="std_msgs/msg/String")
        w.write("/scan", {"data": "not a scan"}, w_stamp(), type_name="std_msgs/msg/String")
    assert main(["replay", str(path), "--map", str(tiny_map(out))]) == BAD_INPUT
    assert "the messages on /scan are std_msgs/msg/String: not what the topic carries" in error_of(capsys)


def w_stamp():
    from stack.msgs import Time

    return Time(sec=1, nanosec=0)


# ------------------------------------------------------------------ estimates off the map
def test_estimates_off_the_map_are_never_a_success(recorded, capsys):
    out, result = recorded
    trace, tiny = out / "run.mcap", tiny_map(out)
    own = replay(trace)  # its own /map: the live run's score
    assert own.estimates_off_map == 0.0 and own.failures == [] and own.metrics["success"] == 1.0
    off = replay(trace, OccupancyGrid.load(tiny))
    assert off.estimates_off_map == 1.0 > OFF_MAP_LIMIT and off.scored
    assert off.metrics["success"] == 0.0 and off.failures and "estimates off the map: 100%" in off.failures[0]

    assert main(["replay", str(trace), "--map", str(tiny)]) == 0
    stdout = capsys.readouterr().out
    assert "FAIL: estimates off the map" in stdout
    assert [line.split() for line in stdout.splitlines() if line.split()[:1] in (["success"], ["estimates_off_map"])] \
        == [["estimates_off_map", "1"], ["success", "0"]]
    assert main(["replay", str(trace), "--map", str(tiny), "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["metrics"]["success"] == 0.0 and doc["metrics"]["estimates_off_map"] == 1.0
    assert doc["failures"] and "off the map" in doc["failures"][0]


def test_estimates_in_occupied_or_unknown_cells_count_as_off_the_map():
    grid = OccupancyGrid.from_occupied([[False, True, False]], [[True, False, False]], 1.0)  # free, occupied, unknown
    rows = [(0.0, (x, 0.5, 0.0), 1) for x in (0.5, 1.5, 2.5, 7.0, float("nan"))]
    assert off_map_fraction(grid, rows) == pytest.approx(4 / 5)
    assert off_map_fraction(grid, rows[:1]) == 0.0 and off_map_fraction(grid, []) == 0.0


def test_a_trace_without_ground_truth_still_reports_estimates_off_the_map(recorded, capsys):
    out, _ = recorded
    path = copy_trace(out / "run.mcap", out / "no_truth.mcap", drop={"/ground_truth"})
    assert main(["replay", str(path), "--map", str(tiny_map(out))]) == 0
    stdout = capsys.readouterr().out
    assert "no ground truth in the bag (no /ground_truth; give --truth-topic NAME or --truth-tf PARENT:CHILD): " \
        "estimates not scored" in stdout and "FAIL: estimates off the map" in stdout


# ------------------------------------------------------------------ options
@pytest.mark.parametrize("params", ["[1,2]", '"alpha"', "3", "null"])
def test_params_that_are_not_a_json_object_are_exit_2(recorded, capsys, params):
    out, _ = recorded
    code = main(["replay", str(out / "run.mcap"), "--params", params])
    if params == "null":  # JSON null: no parameters given, the recorded run's are used
        assert code == 0
        return
    assert code == BAD_INPUT
    assert "--params: must be a JSON object" in error_of(capsys)
