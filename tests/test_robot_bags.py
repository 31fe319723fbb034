"""A robot's ROS 2 bag through `twin replay` (issue 13 parts 1, 2, 3, 5, 9): bags written with
rosbags' own writer (tests/robot_bags.py) as `ros2 bag record` leaves them -- a directory with
metadata.yaml, MCAP or sqlite3 storage, split into files -- with a SICK-like 180-beam scan on a
topic of another name, the laser two /tf_static hops and a 3-D offset from base_link, odometry
only in TF, ground truth from a motion-capture system; and AMCL tracks on them."""

from __future__ import annotations

import json
import math
import shutil
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).parent))
import robot_bags as rb  # noqa: E402

from harness.cli import main  # noqa: E402
from harness.replay import replay  # noqa: E402
from harness.stream import GROUND_TRUTH, ODOM, SCAN, TF_STATIC  # noqa: E402
from harness.trace import TraceError  # noqa: E402
from harness.trace.inputs import BagInputs  # noqa: E402
from harness.trace.source import TraceSource  # noqa: E402
from stack.msgs import Quaternion  # noqa: E402

BAD_INPUT = 2
SCANS = 150  # 30 s at 5 Hz
ODOMS = 600  # 30 s at 20 Hz
# AMCL: nav2's defaults but the likelihood_field_prob model with sigma_hit 0.1 (the project's
# Kobuki file, scenarios/params/nav2_amcl_kobuki.yaml), an update every 0.1 m / 0.1 rad, and
# likelihood_field_subdivision 5 because these scans are ray cast on a map whose walls lie on
# cell edges (as scenarios/turtlebot3_amcl_tracking.yaml does for the twin's exact map)
AMCL = {"laser_model_type": "likelihood_field_prob", "sigma_hit": 0.1, "max_beams": 90,
        "update_min_d": 0.1, "update_min_a": 0.1, "likelihood_field_subdivision": 5}
# The bound: paper 001's success criterion is 5 cm of position error (the project's goal);
# the RMSE over the whole drive must meet it and no estimate may be off by twice that.
# Measured: RMSE 0.013 m, max 0.036 m (this bag, seed 0); dead reckoning ends 1.07 m off.
APE_RMSE = 0.05
APE_MAX = 0.10


@pytest.fixture(scope="module")
def log():
    return rb.drive()


@pytest.fixture(scope="module")
def bags(tmp_path_factory, log):
    """(name, BagSpec fields) -> bag directory, each variant written once for the module."""
    out = tmp_path_factory.mktemp("robot_bags")
    made = {}

    def make(name, **spec):
        key = repr(sorted(spec.items()))
        if key not in made:
            made[key] = rb.write_bag(out / f"{name}_{len(made)}", log, rb.BagSpec(**spec))
        return made[key]
    return make


def deliveries(source, topic):
    return [d for d in source.deliveries if d.topic == topic]


# ------------------------------------------------------------------ reading what ros2 bag record writes
@pytest.mark.parametrize("storage, split", [("mcap", 1), ("sqlite3", 1), ("mcap", 3), ("sqlite3", 2)])
def test_bag_directories_of_both_storage_plugins_and_split_files_read_alike(bags, storage, split):
    bag = bags(f"{storage}_{split}", storage=storage, split=split, odom_topic=None, scan_topic="/sick_lms/scan")
    files = sorted(p.name for p in bag.iterdir())
    assert len([f for f in files if f != "metadata.yaml"]) == split and "metadata.yaml" in files
    source = TraceSource(bag, BagInputs(truth_topic="/mocap/pose"))
    assert len(deliveries(source, SCAN)) == SCANS  # the only LaserScan topic, under its own name
    assert len(deliveries(source, ODOM)) == ODOMS  # from TF odom -> base_link
    assert len(deliveries(source, GROUND_TRUTH)) == ODOMS
    assert source.grid is not None and source.grid.width == 240
    reference = TraceSource(bags("mcap_1", storage="mcap", split=1, odom_topic=None, scan_topic="/sick_lms/scan"),
                            BagInputs(truth_topic="/mocap/pose"))
    assert [(d.time, d.topic) for d in source.deliveries] == [(d.time, d.topic) for d in reference.deliveries]
    for a, b in zip(deliveries(source, SCAN), deliveries(reference, SCAN), strict=True):
        assert np.array_equal(a.msg.ranges, b.msg.ranges) and a.msg.header == b.msg.header


def test_the_metadata_yaml_a_db3_and_a_directory_without_metadata_are_bags_too(bags, tmp_path):
    bag = bags("sqlite3_1", storage="sqlite3", split=1)
    assert len(deliveries(TraceSource(bag / "metadata.yaml"), SCAN)) == SCANS
    assert len(deliveries(TraceSource(next(bag.glob("*.db3"))), SCAN)) == SCANS
    killed = tmp_path / "killed"  # a recording stopped before it wrote metadata.yaml
    shutil.copytree(bags("mcap_3", storage="mcap", split=3, odom_topic=None, scan_topic="/sick_lms/scan"), killed)
    (killed / "metadata.yaml").unlink()
    assert len(deliveries(TraceSource(killed, BagInputs(truth_topic="/mocap/pose")), SCAN)) == SCANS
    empty = tmp_path / "empty"
    empty.mkdir()
    with pytest.raises(TraceError, match="a directory that is no rosbag2 bag: no metadata.yaml"):
        TraceSource(empty)


@pytest.mark.parametrize("storage", ["mcap", "sqlite3"])
def test_topics_replay_has_no_use_for_are_listed_not_decoded(bags, capsys, storage):
    bag = bags(f"points_{storage}", storage=storage, points=True)
    source = TraceSource(bag, BagInputs(truth_topic="/mocap/pose"))
    assert source.bag.skipped == {"/velodyne_points": 3}
    assert not any(m.topic == "/velodyne_points" for m in source.bag.messages)
    assert main(["replay", str(bag), "--truth-topic", "/nope"]) == BAD_INPUT
    assert "/velodyne_points (sensor_msgs/msg/PointCloud2, 3)" in capsys.readouterr().err


def test_a_bag_with_a_file_cut_short_replays_up_to_the_damage(bags, tmp_path, capsys):
    bag = tmp_path / "cut"
    shutil.copytree(bags("mcap_3", storage="mcap", split=3, odom_topic=None, scan_topic="/sick_lms/scan"), bag)
    last = sorted(bag.glob("*.mcap"))[-1]
    last.write_bytes(last.read_bytes()[:100])  # rosbags refuses it; the MCAP reader reads what is there
    source = TraceSource(bag, BagInputs(truth_topic="/mocap/pose"))
    assert source.truncated and source.bag.how == "mcap"
    assert SCANS // 2 < len(deliveries(source, SCAN)) < SCANS
    assert main(["replay", str(bag)]) == 0
    assert "(trace truncated: replayed up to the damage)" in capsys.readouterr().out


@pytest.mark.parametrize("damage, says", [
    ("metadata", "cannot read the bag: "),
    ("db3", "cannot read the bag: "),
])
def test_a_damaged_bag_is_exit_2_naming_it(bags, tmp_path, capsys, damage, says):
    bag = tmp_path / "bag"
    shutil.copytree(bags("sqlite3_1", storage="sqlite3", split=1), bag)
    if damage == "metadata":
        (bag / "metadata.yaml").write_text("rosbag2_bagfile_information: [not, a, mapping\n")
    else:
        next(bag.glob("*.db3")).write_bytes(b"not a database" * 100)
    assert main(["replay", str(bag)]) == BAD_INPUT
    err = capsys.readouterr().err
    assert f"twin: error: {bag}: {says}" in err and "Traceback" not in err, err


# ------------------------------------------------------------------ TF
def test_the_laser_mount_is_the_tf_chain_from_the_base_to_the_scan_frame(bags):
    source = TraceSource(bags("mcap_1", storage="mcap", split=1, odom_topic=None, scan_topic="/sick_lms/scan"))
    (mount,) = deliveries(source, TF_STATIC)[0].msg
    x, y, yaw = rb.composed_mount()
    assert (mount.parent, mount.child) == ("base_link", "laser")
    assert mount.xyz == pytest.approx((x, y, 0.35), abs=1e-12)
    assert Quaternion(*mount.quaternion).yaw() == pytest.approx(yaw, abs=1e-12)
    assert source.deliveries[0].topic == TF_STATIC  # before any scan reaches the stack


def test_a_turtlebot3_base_scan_is_minus_3_2_cm_on_base_footprint(bags):
    bag = bags("tb3", mount_chain=rb.TB3_CHAIN)
    source = TraceSource(bag, BagInputs(truth_topic="/mocap/pose"))
    (mount,) = deliveries(source, TF_STATIC)[0].msg
    assert (mount.parent, mount.child) == ("base_footprint", "base_scan")  # the odometry's child_frame_id
    assert mount.xyz == pytest.approx((-0.032, 0.0, 0.182), abs=1e-12)
    result = replay(bag, method="amcl", params=AMCL, inputs=BagInputs(truth_topic="/mocap/pose"))
    assert result.inputs["mount base_scan"].startswith("on base_footprint: x -0.032 ")


def test_camera_images_from_a_bag_come_with_their_camera_info_and_mount(bags):
    from harness.stream import IMAGE

    source = TraceSource(bags("camera", camera=True), BagInputs(truth_topic="/mocap/pose"))
    images = deliveries(source, IMAGE)
    assert len(images) == ODOMS // 20  # 1 Hz; by type: the only image topic, its sibling camera_info
    image, info = images[3].msg
    assert image.encoding == "rgb8" and image.data.shape == (48, 64, 3) and info.k[0] == 50.0
    assert image.header.stamp == info.header.stamp
    mounts = {m.child: m for m in deliveries(source, TF_STATIC)[0].msg}
    assert mounts[rb.CAMERA_FRAME].parent == "base_link" and mounts[rb.CAMERA_FRAME].xyz == pytest.approx((0.1, 0, 0.25))


def test_odometry_from_tf_is_the_odom_to_base_transform_at_its_stamps(bags, log):
    source = TraceSource(bags("mcap_1", storage="mcap", split=1, odom_topic=None, scan_topic="/sick_lms/scan"))
    odom = deliveries(source, ODOM)
    stamps = np.array([d.msg.header.stamp.to_seconds() for d in odom])
    assert stamps - rb.T0 == pytest.approx(log.times, abs=1e-6)
    xyyaw = np.array([d.msg.pose.pose.xyyaw() for d in odom])
    assert xyyaw[:, :2] == pytest.approx(log.odom[:, :2], abs=1e-9)
    assert {(d.msg.header.frame_id, d.msg.child_frame_id) for d in odom} == {("odom", "base_link")}
    assert source.describe()["odom"] == "TF odom -> base_link"


def test_a_scan_frame_tf_cannot_resolve_is_exit_2_naming_it_and_the_frames(bags, capsys):
    bag = bags("no_static", static_tf=False)
    assert main(["replay", str(bag)]) == BAD_INPUT
    err = capsys.readouterr().err
    assert "Traceback" not in err
    assert "frame 'laser' is not in the bag's TF tree; its frames: base_link, odom" in err
    assert main(["replay", str(bag), "--base-frame", "base_footprint"]) == BAD_INPUT
    assert "frame 'base_footprint' is not in the bag's TF tree" in capsys.readouterr().err


def test_a_laser_mounted_upside_down_is_refused_naming_its_frame(bags, capsys):
    chain = (("base_link", "laser", (0.1, 0.0, 0.3), 0.0, math.pi),)  # rolled 180 deg: the fan is mirrored
    assert main(["replay", str(bags("upside_down", mount_chain=chain))]) == BAD_INPUT
    err = capsys.readouterr().err
    assert "frame 'laser' is tilted 180 deg from level on 'base_link'" in err and "Traceback" not in err


def test_dynamic_transforms_are_interpolated_and_never_extrapolated():
    from harness.trace.fixed_layout import Transform
    from harness.trace.tf_buffer import TfBuffer, yaw_of

    def tf(parent, child, t, x, yaw):
        return Transform(int(t), int(round((t % 1) * 1e9)), parent, child, (x, 0.0, 0.0),
                         (0.0, 0.0, math.sin(yaw / 2), math.cos(yaw / 2)))
    buf = TfBuffer()
    buf.add(tf("odom", "base", 1.0, 0.0, 0.0), False, 1.0)
    buf.add(tf("odom", "base", 2.0, 1.0, 1.0), False, 2.0)
    buf.add(tf("base", "laser", 0.0, 0.5, 0.0), True, 0.0)
    xyz, rot, valid = buf.lookup("odom", "laser", [0.5, 1.5, 2.0, 2.5])
    assert valid.tolist() == [False, True, True, False]
    assert yaw_of(rot)[1] == pytest.approx(0.5)
    assert xyz[1, 0] == pytest.approx(0.5 + 0.5 * math.cos(0.5))  # the static hop rotated by the interpolated yaw
    xyz, _, _ = buf.lookup("laser", "odom", [2.0])  # the inverse
    assert xyz[0, 0] == pytest.approx(-0.5 - math.cos(1.0))


# ------------------------------------------------------------------ ground truth sources
@pytest.mark.parametrize("truth, option", [("odometry", ["--truth-topic", "/ground_truth/odom"]),
                                           ("tf", ["--truth-tf", "mocap:robot"]),
                                           ("pose", ["--truth-topic", "/mocap/pose"])])
def test_ground_truth_from_odometry_posestamped_or_a_tf_pair(bags, log, capsys, truth, option):
    bag = bags(f"truth_{truth}", truth=truth)
    assert main(["replay", str(bag), *option, "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["scored"] and "final_position_error" in doc["metrics"]
    args = dict(zip(["truth_topic" if option[0] == "--truth-topic" else "truth_tf"], option[1:], strict=True))
    source = TraceSource(bag, BagInputs(**args))
    gt = deliveries(source, GROUND_TRUTH)
    stamps = np.array([d.msg.stamp for d in gt])
    assert stamps - rb.T0 == pytest.approx(log.times, abs=1e-6)  # the header stamps
    assert np.array([(d.msg.x, d.msg.y) for d in gt]) == pytest.approx(log.truth[:, :2], abs=1e-9)


def test_no_ground_truth_chosen_says_which_topics_could_be(bags, capsys):
    assert main(["replay", str(bags("truth_odometry", truth="odometry"))]) == 0
    out = capsys.readouterr().out
    assert "no ground truth in the bag (no /ground_truth; topics that could be: /ground_truth/odom " \
           "(nav_msgs/msg/Odometry); give --truth-topic NAME or --truth-tf PARENT:CHILD)" in out


@pytest.mark.parametrize("args, says", [
    (["--truth-topic", "/ground_truth"], "--truth-topic /ground_truth: the bag has no topic /ground_truth"),
    (["--truth-topic", "/odom"], "--truth-topic /odom: also the odometry topic"),
    (["--truth-topic", "/mocap/pose"], None),
    (["--scan-topic", "/scan_front"], "--scan-topic /scan_front: the bag has no topic /scan_front"),
    (["--truth-tf", "mocap:robot"], "frame 'mocap' is not in the bag's TF tree"),
    (["--truth-tf", "map"], "--truth-tf 'map': must be two frames PARENT:CHILD"),
    (["--map-topic", "/scan"], "--map-topic /scan: its messages are sensor_msgs/msg/LaserScan, not nav_msgs/msg/"),
])
def test_wrong_topic_or_frame_names_are_exit_2_listing_the_bags_topics(bags, capsys, args, says):
    bag = bags("sqlite3_1", storage="sqlite3", split=1)
    code = main(["replay", str(bag), *args])
    captured = capsys.readouterr()
    assert "Traceback" not in captured.err
    if says is None:
        assert code == 0
        return
    assert code == BAD_INPUT and says in captured.err, captured.err
    if "no topic" in says or "its messages" in says:
        assert "Its topics: /initialpose (geometry_msgs/msg/PoseWithCovarianceStamped, 1), /map " in captured.err
        assert "/mocap/pose (geometry_msgs/msg/PoseStamped, 600)" in captured.err


def test_a_bag_without_a_map_needs_map(bags, capsys, tmp_path, log):
    bag = bags("no_map", map=False)
    assert main(["replay", str(bag)]) == BAD_INPUT
    assert "the bag has no map (no nav_msgs/msg/OccupancyGrid topic); give the map (--map map.yaml)" \
        in capsys.readouterr().err
    log.grid.save(tmp_path / "room.yaml")
    assert main(["replay", str(bag), "--map", str(tmp_path / "room.yaml")]) == 0


# ------------------------------------------------------------------ AMCL on a robot's bag
def ape(log, result):
    _, err = rb.position_errors(log, result.estimates)
    return float(np.sqrt(np.mean(err ** 2))), float(err.max()), len(err)


def test_amcl_tracks_a_robot_bag_with_odometry_only_in_tf_within_the_stated_ape(bags, log):
    bag = bags("mcap_3", storage="mcap", split=3, odom_topic=None, scan_topic="/sick_lms/scan")
    result = replay(bag, method="amcl", params=AMCL, inputs=BagInputs(truth_topic="/mocap/pose"))
    rmse, worst, n = ape(log, result)
    assert n >= SCANS // 2 and rmse <= APE_RMSE and worst <= APE_MAX, (rmse, worst, n)
    assert result.scored and result.metrics["final_position_error"] <= APE_RMSE
    dead = replay(bag, method="dead_reckoning", inputs=BagInputs(truth_topic="/mocap/pose"))
    assert ape(log, dead)[1] > 5 * APE_MAX  # the odometry drifts: AMCL's accuracy is the scans' doing


def test_a_scan_with_negative_angle_increment_tracks_the_same(bags, log):
    bag = bags("reversed", reverse_scan=True)
    source = TraceSource(bag)
    scan = deliveries(source, SCAN)[0].msg
    assert scan.angle_increment < 0 and scan.angle_min == pytest.approx(math.pi / 2 - math.pi / 180)
    result = replay(bag, method="amcl", params=AMCL, inputs=BagInputs(truth_topic="/mocap/pose"))
    rmse, worst, n = ape(log, result)
    assert n >= SCANS // 2 and rmse <= APE_RMSE and worst <= APE_MAX, (rmse, worst, n)


def test_counter_clockwise_keeps_every_beam_at_its_angle():
    from stack.msgs import Header, LaserScan

    inc = -math.pi / 180
    scan = LaserScan(Header(), math.pi / 2, math.pi / 2 + 179 * inc, inc, 1e-4, 0.1, 0.05, 8.0,
                     np.arange(180, dtype=np.float32), np.arange(180, dtype=np.float32) * 2)
    ccw = scan.counter_clockwise()
    assert ccw.angle_increment == pytest.approx(math.pi / 180) and ccw.time_increment == 0.0
    order = np.argsort(scan.angles())
    assert ccw.angles() == pytest.approx(scan.angles()[order], abs=1e-12)
    assert np.array_equal(ccw.ranges, scan.ranges[order]) and np.array_equal(ccw.intensities, scan.intensities[order])
    assert ccw.counter_clockwise() is ccw


@pytest.mark.parametrize("method", ["sfml", pytest.param("angle_histogram", marks=pytest.mark.slow),
                                    pytest.param("markov", marks=pytest.mark.slow)])
def test_grid_methods_localize_the_same_from_a_clockwise_scan(tmp_path, method):
    short = rb.drive(duration=6.0)  # 30 scans: the grid methods build their tables per map
    runs = [replay(rb.write_bag(tmp_path / str(rev), short, rb.BagSpec(reverse_scan=rev)), method=method,
                   inputs=BagInputs(truth_topic="/mocap/pose")) for rev in (False, True)]
    forward, reverse = (np.array([p for _, p, _ in r.estimates]) for r in runs)
    assert len(forward) >= 9 and forward.shape == reverse.shape
    assert np.abs(forward - reverse).max() < 1e-3  # measured: 3e-5 (sfml), 9e-7 (angle_histogram), 0 (markov)
