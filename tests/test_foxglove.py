"""Foxglove: the shipped layout (harness/trace/foxglove_layout.json, `twin layout foxglove`)
checked against a recorded run's trace, and every message of a trace decoded with
Foxglove's own decoders (tools/foxglove_decode: @mcap/core, @foxglove/rosmsg,
@foxglove/rosmsg2-serialization from npm), the decoded values compared with rosbags' and
the layout's user scripts type-checked and run on them (docs/traces.md "Foxglove").

The decode tests need node and the tool's node_modules (`npm ci --prefix
tools/foxglove_decode`, run here when missing, as .ci/run does). Without node they skip:
no other decoder stands in. rosbags, the comparison's other side, decodes with its own type
store (where the schemas come from), not with the file's schema text, which is what
Foxglove's decoders read."""

import json
import os
import shutil
import subprocess
from pathlib import Path

import pytest
from mcap.reader import make_reader
from mcap.writer import Writer as McapWriter
from rosbags.highlevel import AnyReader

from harness.cli import main
from harness.scenario.loader import load_scenario
from harness.scenario.runner import run_scenario
from harness.trace.foxglove import LAYOUT_FILE, foxglove_layout
from harness.trace.msg_definitions import SEPARATOR, typestore
from harness.trace.writer import TOPICS
from test_trace import make_inputs, write_all

ROOT = Path(__file__).resolve().parents[1]
TOOL = ROOT / "tools" / "foxglove_decode"
LAYOUT = json.loads(foxglove_layout())
SCRIPT_PREFIX = "/studio_script/"

# A short SFML run (a grid method: it also publishes /localizer/best_probability and its
# samples on /particle_cloud) with the camera on and a kidnap (a WARN line on /rosout):
# every topic a run records (the raw /camera/image_raw only comes from the writer, see
# `every_topic_trace`).
SCENARIO = """
name: foxglove_trace
description: a short run recorded for the Foxglove layout and decode tests
world: {preset: paper001_corridor, overrides: {floors: [5]}, floor: 5}
robot: {name: kobuki, camera: true, lidar: {range_max: 8.0}}
stack:
  method: sfml
  params: {cell_size: 0.2, heading_step_deg: 8.0, heading_window_deg: 16.0}  # coarse: a quick run
start:
  pose: {x: 1.0, y: 0.925, yaw_deg: 0}
  initial_pose_known: true
  initial_covariance: [0.05, 0.05, 2.0]
script:
  - drive: {distance: 1.0, speed: 0.5}
events:
  - kidnap: {after_distance: 0.6, x: 2.0, y: 0.925, yaw_deg: 0}
duration_limit: 30
expect:
  run:
    - {metric: wrong_floor, "==": 0, source: "goal: a trace to look at, not a localization check"}
"""

# The ROS types Foxglove's 3D panel draws (its ros.ts datatype lists, ROS 2 names) that the
# traces use, and /robot_description's URDF as std_msgs/String.
THREE_D_TYPES = {
    "nav_msgs/msg/OccupancyGrid", "sensor_msgs/msg/LaserScan", "visualization_msgs/msg/MarkerArray",
    "geometry_msgs/msg/PoseStamped", "geometry_msgs/msg/PoseWithCovarianceStamped", "tf2_msgs/msg/TFMessage",
    "std_msgs/msg/String",
}
NUMERIC = {"float32", "float64", "int8", "uint8", "int16", "uint16", "int32", "uint32", "int64", "uint64",
           "byte", "char", "bool"}

# Values read by both decoders, per topic: every topic of TOPICS has some.
PROBES = {
    "/scan": ["header.stamp.sec", "header.stamp.nanosec", "header.frame_id", "angle_increment", "ranges",
              "intensities.length"],
    "/odom": ["child_frame_id", "pose.pose.position.x", "pose.covariance", "twist.twist.angular.z"],
    "/camera/image_raw/compressed": ["format", "data.length"],
    "/camera/image_raw": ["encoding", "width", "height", "step", "data"],
    "/camera/camera_info": ["distortion_model", "k", "p"],
    "/ground_truth": ["header.frame_id", "pose.position.x", "pose.position.y", "pose.orientation.z",
                      "pose.orientation.w"],
    "/amcl_pose": ["pose.pose.position.x", "pose.pose.position.y", "pose.covariance"],
    "/initialpose": ["pose.pose.position.x", "pose.covariance"],
    "/particle_cloud": ["particles.length", "particles[].weight", "particles[].pose.position.x",
                        "particles[].pose.orientation.z"],
    "/tf": ["transforms[].header.frame_id", "transforms[].child_frame_id", "transforms[].transform.translation.x"],
    "/tf_static": ["transforms[].child_frame_id", "transforms[].transform.rotation.w"],
    "/localizer/tf": ["transforms[].transform.translation.y", "transforms[].transform.rotation.z"],
    "/map": ["info.width", "info.height", "info.resolution", "info.origin.position.x", "data"],
    "/events": ["data"],
    "/rosout": ["stamp.sec", "level", "name", "msg"],
    "/localizer/status": ["data"],
    "/localizer/hypotheses": ["data"],
    "/localizer/best_probability": ["data"],
    "/twin/position_error": ["data"],
    "/twin/heading_error": ["data"],
    "/robot_description": ["data"],
    "/joint_states": ["name", "position"],
    "/world_markers": ["markers[].ns", "markers[].type", "markers[].text", "markers[].scale.x"],
}
SCRIPT_PROBES = {  # the layout's user scripts' outputs, against their inputs' values (paths of PROBES)
    "/studio_script/particle_poses": {"poses.length": ("/particle_cloud", "particles.length"),
                                      "poses[].position.x": ("/particle_cloud", "particles[].pose.position.x"),
                                      "poses[].orientation.z": ("/particle_cloud", "particles[].pose.orientation.z")},
    "/studio_script/true_pose": {"pose.position.x": ("/ground_truth", "pose.position.x"),
                                 "pose.orientation.w": ("/ground_truth", "pose.orientation.w")},
}


@pytest.fixture(scope="module")
def run_bag(tmp_path_factory):
    folder = tmp_path_factory.mktemp("foxglove")
    scenario = folder / "foxglove_trace.yaml"
    scenario.write_text(SCENARIO)
    out = folder / "run"
    run_scenario(load_scenario(scenario), seed=0, record=out)
    return out


@pytest.fixture(scope="module")
def every_topic_trace(tmp_path_factory):
    """The writer's every topic once, /camera/image_raw included, as one MCAP file."""
    path = tmp_path_factory.mktemp("foxglove") / "every_topic.mcap"
    write_all(path, make_inputs(), every_topic=True)
    return path


# ------------------------------------------------------------------ the trace, as Foxglove lists it
def _mcap(bag: Path) -> Path:
    return bag if bag.suffix == ".mcap" else next(bag.glob("*.mcap"))


def _channels(bag: Path) -> dict[str, tuple[str, str]]:
    """topic -> (schema name, ros2msg schema text) of the trace's channels."""
    with open(_mcap(bag), "rb") as f:
        summary = make_reader(f).get_summary()
    return {c.topic: (summary.schemas[c.schema_id].name, summary.schemas[c.schema_id].data.decode())
            for c in summary.channels.values()}


def _definitions(name: str, schema: str) -> dict[str, dict[str, str]]:
    """The ros2msg schema text parsed: 'pkg/Type' -> {field: type}; the top type as `name`."""
    out = {}
    for i, section in enumerate(schema.split(SEPARATOR)):
        lines = section.strip().splitlines()
        if i:
            assert lines[0].startswith("MSG: "), section
            msg, lines = lines[0][5:].strip(), lines[1:]
        else:
            msg = name.replace("/msg/", "/")
        fields = {}
        for line in lines:
            parts = line.split("#", 1)[0].split()
            if len(parts) < 2 or "=" in parts[1] or (len(parts) > 2 and parts[2].startswith("=")):
                continue  # blank, a comment or a constant (NAME=VALUE)
            kind, field = parts[:2]
            base = kind.split("[")[0].split("<")[0]
            fields[field] = kind if "/" in kind or base in NUMERIC | {"string", "wstring"} else f"{msg.split('/')[0]}/{kind}"
        out[msg] = fields
    return out


def _resolve(channels, path: str) -> str:
    """The type of the field a Foxglove message path ('/topic.field.field') names; fails
    with the step that does not resolve."""
    topic = next((t for t in sorted(channels, key=len, reverse=True) if path.startswith(t + ".")), None)
    assert topic is not None, f"{path}: names no topic of the trace"
    name, schema = channels[topic]
    defs = _definitions(name, schema)
    kind = name.replace("/msg/", "/")
    for field in path[len(topic) + 1:].split("."):
        fields = defs.get(kind.split("[")[0])
        assert fields is not None and field in fields, f"{path}: {kind} has no field {field!r}"
        kind = fields[field]
    return kind


def _layout_tree_leaves(node) -> list[str]:
    if isinstance(node, str):
        return [node]
    assert set(node) <= {"first", "second", "direction", "splitPercentage"} and node["direction"] in ("row", "column")
    return _layout_tree_leaves(node["first"]) + _layout_tree_leaves(node["second"])


def _scripts() -> dict[str, list[str]]:
    """output topic -> input topics of the layout's user scripts (their `export const` lines)."""
    out = {}
    for node in LAYOUT["userNodes"].values():
        code = node["sourceCode"]
        inputs = json.loads(code.split("export const inputs = ", 1)[1].split(";", 1)[0])
        output = json.loads(code.split("export const output = ", 1)[1].split(";", 1)[0])
        out[output] = inputs
    return out


def _panels(kind: str) -> list[dict]:
    return [c for pid, c in LAYOUT["configById"].items() if pid.split("!", 1)[0] == kind]


# ------------------------------------------------------------------ the layout
def test_the_layout_is_an_exported_foxglove_layout():
    assert set(LAYOUT) == {"configById", "globalVariables", "userNodes", "playbackConfig", "layout"}
    leaves = _layout_tree_leaves(LAYOUT["layout"])
    assert sorted(leaves) == sorted(LAYOUT["configById"])  # every panel placed once
    kinds = {pid.split("!", 1)[0] for pid in leaves}
    assert kinds == {"3D", "Image", "Plot", "RosOut", "RawMessages"}
    assert all(set(n) == {"name", "sourceCode"} for n in LAYOUT["userNodes"].values())


def test_the_layout_names_only_topics_and_fields_the_trace_has(run_bag):
    channels = _channels(run_bag)
    scripts = _scripts()
    (scene,) = _panels("3D")
    for topic in scene["topics"]:
        assert topic in channels or topic in scripts, f"3D panel: {topic} is in no trace and no user script's output"
    for inputs in scripts.values():
        assert set(inputs) <= set(channels)
    (image,) = _panels("Image")
    assert channels[image["imageMode"]["imageTopic"]][0] == "sensor_msgs/msg/CompressedImage"
    assert channels[image["imageMode"]["calibrationTopic"]][0] == "sensor_msgs/msg/CameraInfo"
    plotted = [p["value"] for plot in _panels("Plot") for p in plot["paths"]]
    assert {p.split(".")[0] for p in plotted} == {"/twin/position_error", "/twin/heading_error",
                                                  "/localizer/hypotheses", "/localizer/best_probability"}
    for path in plotted:
        assert _resolve(channels, path) in NUMERIC - {"bool"}, f"{path}: a plot needs a number"
    for raw in _panels("RawMessages"):
        _resolve(channels, raw["topicPath"])
    (log,) = _panels("RosOut")
    assert channels[log["topicToRender"]][0] == "rcl_interfaces/msg/Log"


def test_the_3d_panel_shows_what_foxglove_draws(run_bag):
    """Each visible topic is of a type the 3D panel renders; the particles and the truth come
    through the user scripts: no renderer for nav2_msgs/ParticleCloud, no transform from
    map_<floor> (the truth's frame) to map."""
    channels = _channels(run_bag)
    (scene,) = _panels("3D")
    shown = {t for t, s in scene["topics"].items() if s.get("visible")}
    assert {"/map", "/scan", "/amcl_pose", "/world_markers"} <= shown
    for topic in shown - set(_scripts()):
        assert channels[topic][0] in THREE_D_TYPES, topic
    assert channels["/particle_cloud"][0] not in THREE_D_TYPES
    assert set(_scripts()) <= shown and all(t.startswith(SCRIPT_PREFIX) for t in _scripts())
    assert _scripts() == {"/studio_script/particle_poses": ["/particle_cloud"],
                          "/studio_script/true_pose": ["/ground_truth"]}
    with AnyReader([run_bag]) as reader:
        truth_frames = {typestore().deserialize_cdr(raw, c.msgtype).header.frame_id
                        for c, _, raw in reader.messages([c for c in reader.connections if c.topic == "/ground_truth"])}
    assert truth_frames == {"map_5"}  # why the truth needs its script


def test_the_display_frame_hangs_from_the_map(run_bag):
    """The 3D panel follows the robot's base frame; the map is its root through the stack's
    map -> odom (/localizer/tf, a TF topic the 3D panel reads) and the robot's /tf."""
    (scene,) = _panels("3D")
    parents = {}
    with AnyReader([run_bag]) as reader:
        tf = [c for c in reader.connections if c.msgtype == "tf2_msgs/msg/TFMessage"]
        assert {c.topic for c in tf} == {"/tf", "/tf_static", "/localizer/tf"}
        for c, _, raw in reader.messages(tf):
            for t in typestore().deserialize_cdr(raw, c.msgtype).transforms:
                parents[t.child_frame_id] = t.header.frame_id
    frame, chain = scene["followTf"], [scene["followTf"]]
    while frame in parents:
        frame = parents[frame]
        chain.append(frame)
    assert chain == ["base_footprint", "odom", "map"]


def test_twin_layout_foxglove_writes_the_layout_and_never_overwrites(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert main(["layout", "foxglove"]) == 0
    assert (tmp_path / LAYOUT_FILE).read_text() == foxglove_layout()
    mine = tmp_path / "mine.json"
    mine.write_text("my own layout")
    capsys.readouterr()
    assert main(["layout", "foxglove", str(mine)]) == 2
    assert f"{mine} exists; refusing to overwrite it" in capsys.readouterr().err
    assert mine.read_text() == "my own layout"
    assert main(["layout", "foxglove", str(tmp_path / "no" / "such" / "dir.json")]) == 2
    assert "cannot write" in capsys.readouterr().err and not (tmp_path / "no").exists()
    assert main(["layout", "foxglove", str(tmp_path)]) == 2
    assert "is a directory" in capsys.readouterr().err
    assert main(["layout", "foxglove", "-"]) == 0
    assert json.loads(capsys.readouterr().out) == LAYOUT


# ------------------------------------------------------------------ Foxglove's decoders
def _installed() -> bool:
    """node_modules holds what package-lock.json pins (npm ci's record, .package-lock.json)."""
    record = TOOL / "node_modules" / ".package-lock.json"
    if not record.is_file():
        return False
    have = json.loads(record.read_text())["packages"]
    want = json.loads((TOOL / "package-lock.json").read_text())["packages"]
    return all(have.get(name, {}).get("version") == v["version"] for name, v in want.items() if name)


@pytest.fixture(scope="module")
def decoder():
    """The node command that runs tools/foxglove_decode/decode.mjs, its packages installed."""
    node, npm = shutil.which("node"), shutil.which("npm")
    if node is None:
        pytest.skip("node is not on PATH: Foxglove's decoders (tools/foxglove_decode) cannot run here, "
                    "and no other decoder stands in for them")
    if not _installed():
        if npm is None:
            pytest.skip(f"npm is not on PATH to install {TOOL}'s packages (npm ci --prefix {TOOL})")
        done = subprocess.run([npm, "ci", "--no-audit", "--no-fund", "--prefix", str(TOOL)], capture_output=True,
                              text=True, timeout=600)
        if done.returncode != 0:
            why = f"npm ci --prefix {TOOL} failed (is the npm registry reachable?): {done.stderr.strip()[-500:]}"
            if os.environ.get("CI"):
                pytest.fail(why)  # CI installs them (.ci/run): a failure there is no reason to skip
            pytest.skip(why)
    return [node, str(TOOL / "decode.mjs")]


def _decode(decoder, trace, probes, *extra):
    args = [a for topic, paths in probes.items() for path in paths for a in ("--probe", f"{topic}={path}")]
    done = subprocess.run([*decoder, str(trace), *args, *extra], capture_output=True, text=True, timeout=120)
    assert done.returncode in (0, 1), done.stderr
    return done.returncode, json.loads(done.stdout)["topics"]


def _js(value):
    """A rosbags value as decode.mjs writes Foxglove's: lists, non-finite floats as strings."""
    if hasattr(value, "tolist"):
        value = value.tolist()
    if isinstance(value, (list, tuple)):
        return [_js(v) for v in value]
    if isinstance(value, float) and not (value == value and abs(value) != float("inf")):
        return "NaN" if value != value else ("Infinity" if value > 0 else "-Infinity")
    return value


def _probe(msg, path: str):
    head, _, rest = path.partition(".")
    if head == "length":
        return len(msg)
    if head.endswith("[]"):
        return [_probe(item, rest) if rest else _js(item) for item in getattr(msg, head[:-2])]
    value = getattr(msg, head)
    return _probe(value, rest) if rest else _js(value)


def _rosbags(trace, probes):
    """topic -> (message count, {path: [value per message]}) read with rosbags."""
    out = {}
    with AnyReader([trace]) as reader:
        for c, _, raw in reader.messages():
            msg = typestore().deserialize_cdr(raw, c.msgtype)
            count, values = out.setdefault(c.topic, [0, {p: [] for p in probes.get(c.topic, [])}])
            out[c.topic][0] = count + 1
            for path, got in values.items():
                got.append(_probe(msg, path))
    return out


def _check_every_message(decoder, trace, *extra, script_probes=None):
    expected = _rosbags(trace, PROBES)
    probes = {t: p for t, p in PROBES.items() if t in expected} | {
        out: list(paths) for out, paths in (script_probes or {}).items()}
    rc, fox = _decode(decoder, trace, probes, *extra)
    failures = {t: s["failures"] for t, s in fox.items() if s["failures"]}
    assert rc == 0 and not failures
    recorded = {t: s for t, s in fox.items() if s["schema"] != "user script"}
    assert set(recorded) == set(expected)
    for topic, (count, values) in expected.items():
        assert recorded[topic]["count"] == recorded[topic]["decoded"] == count, topic
        assert recorded[topic]["schema"] == TOPICS[topic]
        for path, got in values.items():
            assert fox[topic]["probes"][path] == got, f"{topic} {path}"
    return fox, expected


def _check_scripts(fox, expected):
    """The layout's user scripts' outputs: one per input message, the input's poses."""
    for output, paths in SCRIPT_PROBES.items():
        (source,) = {topic for topic, _ in paths.values()}
        assert fox[output]["count"] == fox[output]["decoded"] == expected[source][0], output
        for path, (topic, source_path) in paths.items():
            assert fox[output]["probes"][path] == expected[topic][1][source_path], f"{output} {path}"
        assert fox[output]["first"]["frame_id"] == "map"


def test_foxglove_decodes_every_message_of_a_run_and_runs_the_layout_scripts(decoder, run_bag, tmp_path):
    layout = tmp_path / LAYOUT_FILE
    layout.write_text(foxglove_layout())
    fox, expected = _check_every_message(decoder, run_bag, "--layout", str(layout), script_probes=SCRIPT_PROBES)
    assert set(expected) == set(TOPICS) - {"/camera/image_raw"}  # the recorder's every topic
    _check_scripts(fox, expected)
    levels = fox["/rosout"]["probes"]["level"]
    assert levels.count(30) == 1 and set(levels) <= {20, 30}  # the kidnap, WARN; the stack's notes, INFO


def test_foxglove_decodes_every_topic_the_writer_has(decoder, every_topic_trace, tmp_path):
    layout = tmp_path / LAYOUT_FILE
    layout.write_text(foxglove_layout())
    fox, expected = _check_every_message(decoder, every_topic_trace, "--layout", str(layout),
                                         script_probes=SCRIPT_PROBES)
    assert set(expected) == set(TOPICS) == set(PROBES)
    assert "NaN" in expected["/scan"][1]["ranges"][0] and "Infinity" in expected["/scan"][1]["ranges"][0]
    _check_scripts(fox, expected)
    assert expected["/particle_cloud"][1]["particles.length"] == [3]


@pytest.mark.parametrize("compression", ["lz4", "none"])
def test_foxglove_decodes_the_writer_s_other_chunk_compressions(decoder, tmp_path, compression):
    path = tmp_path / f"every_topic_{compression}.mcap"
    write_all(path, make_inputs(), every_topic=True, compression=compression)
    with open(path, "rb") as f:
        assert {c.compression for c in make_reader(f).get_summary().chunk_indexes} == {
            "" if compression == "none" else compression}
    _, expected = _check_every_message(decoder, path)
    assert set(expected) == set(TOPICS)


def test_the_decoder_reports_a_message_its_schema_does_not_describe(decoder, tmp_path):
    """A schema that does not match its messages' bytes is a failure named per message
    (exit 1), not a silent partial read."""
    path = tmp_path / "bad.mcap"
    with open(path, "wb") as f:
        writer = McapWriter(f)
        writer.start(profile="ros2")
        schema = writer.register_schema("std_msgs/msg/Int8", "ros2msg", b"int8 data\n")
        channel = writer.register_channel("/bad", "cdr", schema)
        cdr_header = b"\x00\x01\x00\x00"
        for i, payload in enumerate([b"\x07", b"\x00" * 8, b""]):  # fits; 7 bytes too many; too short
            writer.add_message(channel, log_time=i, publish_time=i, data=cdr_header + payload)
        writer.finish()
    rc, fox = _decode(decoder, path, {"/bad": ["data"]})
    assert rc == 1
    assert fox["/bad"]["count"] == 3 and fox["/bad"]["decoded"] == 1 and fox["/bad"]["probes"]["data"] == [7]
    reasons = [f["reason"] for f in fox["/bad"]["failures"]]
    assert [f["index"] for f in fox["/bad"]["failures"]] == [1, 2]
    assert "7 bytes left over" in reasons[0] and reasons[1].startswith("decode: ")


def test_a_user_script_that_does_not_fit_the_messages_fails_its_type_check(decoder, every_topic_trace, tmp_path):
    """The scripts are type-checked against the trace's definitions as Foxglove's editor
    does: a field the message does not have, or one the returned schema does not, is an
    error naming the script's line."""
    layout = json.loads(foxglove_layout())
    particles, truth = layout["userNodes"]["loctwin-particles"], layout["userNodes"]["loctwin-truth"]
    particles["sourceCode"] = particles["sourceCode"].replace("particle.pose)", "particle.pos)")
    truth["sourceCode"] = truth["sourceCode"].replace('frame_id: "map",', 'frame: "map",')
    path = tmp_path / "broken_layout.json"
    path.write_text(json.dumps(layout))
    rc, fox = _decode(decoder, every_topic_trace, {}, "--layout", str(path))
    assert rc == 1
    (poses,) = [f["reason"] for f in fox["/studio_script/particle_poses"]["failures"]]
    (pose,) = [f["reason"] for f in fox["/studio_script/true_pose"]["failures"]]
    assert poses.startswith("type check: loctwin-particles.ts:") and "Property 'pos' does not exist" in poses
    assert pose.startswith("type check: loctwin-truth.ts:") and "'frame' does not exist" in pose
