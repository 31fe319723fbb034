"""A robot as a URDF plus a profile file (twin/robot_files.py, twin/urdf_source.py,
docs/robots.md): the shipped pairs reproduce the profiles the code had before the files,
mistakes are refused with file:line:field, package:// and xacro resolve without ROS, and
the TurtleBot3 Burger, written from public numbers alone, is tracked by AMCL."""

from __future__ import annotations

import math
import shutil
from dataclasses import replace
from pathlib import Path

import pytest

from harness.scenario import ScenarioError, load_scenario
from stack.core.mount import SensorMount
from twin.robot_files import load_robot
from twin.robots import (URDF_DIR, CameraSpec, DriveSpec, LidarSpec, OdometrySpec, RobotProfile, RobotProfileError,
                         kara, kobuki, nominal_geometry, with_lidar)
from twin.urdf_frames import UrdfError
from twin.urdf_source import resolve_urdf

ROOT = Path(__file__).resolve().parents[1]
DATA = Path(__file__).resolve().parent / "robot_files"
BURGER_URDF = ROOT / "scenarios" / "robots" / "turtlebot3_burger.urdf"  # a team's own robot, beside its scenario
BURGER_PROFILE = ROOT / "scenarios" / "robots" / "turtlebot3_burger.profile.yaml"


# --- the shipped pairs: the Python profiles as they were written before the files ---------------
def _kobuki_before() -> RobotProfile:
    return RobotProfile(
        name="kobuki", urdf=URDF_DIR / "kobuki_rplidar_camera.urdf", base_frame="base_footprint",
        lidar=LidarSpec(
            frame_id="laser_link", angle_min=-math.pi, angle_increment=math.radians(0.45),
            beam_count=800, rate_hz=10.0, sweep_fraction=1.0, range_min=0.15, range_max=12.0,
            noise_sigma_near=0.0005, noise_near_limit=1.5, noise_sigma_rel=0.01,
            systematic_error=0.0, samples_per_second=8000.0),
        camera=CameraSpec(frame_id="camera_optical_frame", width=1280, height=960,
                          horizontal_fov=math.radians(70.0), rate_hz=30.0),
        drive=DriveSpec(max_linear=0.7, max_angular=math.pi, max_linear_accel=1.0,
                        max_angular_accel=2.0, wheel_max_torque=1.0, wheel_armature=2.5e-4),
        odometry=OdometrySpec(ticks_per_revolution=2578.33, encoder_bits=16, rate_hz=50.0,
                              use_gyro_heading=True, gyro_noise_density=math.radians(0.03),
                              gyro_bias_sigma=math.radians(0.005)),
        caster_link="caster_front_link")  # robot.py took this link's contact by name


def _kara_before() -> RobotProfile:
    return RobotProfile(
        name="kara", urdf=URDF_DIR / "kara.urdf", base_frame="base_footprint",
        lidar=LidarSpec(
            frame_id="laser_link", angle_min=-math.pi / 2, angle_increment=math.radians(0.5),
            beam_count=361, rate_hz=37.5, sweep_fraction=0.25, range_min=0.10, range_max=4.0,
            noise_sigma_near=0.005, noise_near_limit=math.inf, noise_sigma_rel=0.0,
            systematic_error=0.015),
        camera=CameraSpec(frame_id="camera_optical_frame", width=640, height=480,
                          horizontal_fov=math.radians(70.0), rate_hz=15.0),
        drive=DriveSpec(max_linear=0.5, max_angular=math.pi / 2, max_linear_accel=0.5,
                        max_angular_accel=1.0, wheel_max_torque=20.0),
        odometry=OdometrySpec(ticks_per_revolution=40000.0, encoder_bits=32, rate_hz=20.0,
                              use_gyro_heading=False),
        caster_link="caster_front_link")


def test_shipped_profile_files_reproduce_the_python_profiles_exactly():
    assert kobuki() == _kobuki_before()
    assert kara() == _kara_before()


# --- refusals: file:line:field ----------------------------------------------------------------------
def _profile_with(tmp_path: Path, old: str, new: str) -> tuple[Path, int]:
    text = BURGER_PROFILE.read_text()
    assert old in text
    text = text.replace(old, new, 1)
    path = tmp_path / "robot.profile.yaml"
    path.write_text(text)
    last = new.strip().splitlines()[-1]
    line = next(i for i, row in enumerate(text.splitlines(), 1) if last in row)
    return path, line


@pytest.mark.parametrize("old, new, field, fragment", [
    ("  wheel_radius: 0.033 ", "  wheel_radius: -0.033 ", "drive.wheel_radius", "must be above 0"),
    ("  wheel_radius: 0.033 ", "  wheel_radius: 0.040 ", "drive.wheel_radius", "the URDF"),
    ("  max_linear: 0.22 ", "  max_linear: .nan ", "drive.max_linear", "finite"),
    ("  range_max: 3.5 ", "  range_max: fast ", "lidar.range_max", "must be a number"),
    ("  beam_count: 360", "  beam_count: 360.5", "lidar.beam_count", "integer"),
    ("  rate_hz: 5\n", "  rate_hz: 5\n  spin_direction: ccw\n", "lidar.spin_direction", "unknown key"),
    ("  frame_id: base_scan", "  frame_id: laser_frame", "lidar.frame_id", "'laser_frame'"),
    ("caster_link: caster_back_link", "caster_link: caster_front_link", "caster_link", "not in"),
    ("  use_gyro_heading: true", "  use_gyro_heading: 1", "odometry.use_gyro_heading", "true or false"),
    ("  range_min: 0.12 ", "  range_min: 4.0 ", "lidar.range_max", "above range_min"),
    ("  wheel_armature: 6.7e-4 ", "  wheel_armature: -1.0e-3 ", "drive.wheel_armature", "from 0 to 10"),
])
def test_a_profile_mistake_is_refused_with_file_line_field(tmp_path, old, new, field, fragment):
    path, line = _profile_with(tmp_path, old, new)
    with pytest.raises(RobotProfileError) as err:
        load_robot(path, BURGER_URDF)
    text = str(err.value)
    if field == "lidar.range_max":  # the pair is checked where range_max is
        line = next(i for i, row in enumerate(path.read_text().splitlines(), 1) if row.startswith("  range_max:"))
    assert text.startswith(f"{path}:{line}: field '{field}': "), text
    assert fragment in text, text


def test_a_missing_section_and_a_missing_field_are_refused(tmp_path):
    text = BURGER_PROFILE.read_text()
    path = tmp_path / "p.yaml"
    path.write_text(text.replace("  max_linear: 0.22 ", "  # no max_linear "))
    with pytest.raises(RobotProfileError, match=r"p\.yaml:\d+: field 'drive\.max_linear': required"):
        load_robot(path, BURGER_URDF)
    path.write_text("name: x\ndrive: {}\n")
    with pytest.raises(RobotProfileError, match="field 'drive.max_linear': required"):
        load_robot(path, BURGER_URDF)
    path.write_text("- a list\n")
    with pytest.raises(RobotProfileError, match="a robot profile is a mapping"):
        load_robot(path, BURGER_URDF)


# --- package:// and xacro -----------------------------------------------------------------------------
def test_package_uris_resolve_against_the_search_path(tmp_path, monkeypatch):
    monkeypatch.delenv("ROS_PACKAGE_PATH", raising=False)
    monkeypatch.delenv("AMENT_PREFIX_PATH", raising=False)
    urdf = tmp_path / "mesh.urdf"
    urdf.write_text(BURGER_URDF.read_text().replace(
        '<geometry><cylinder radius="0.070" length="0.140"/></geometry>\n      <material name="burger_grey">',
        '<geometry><mesh filename="package://test_robot_meshes/meshes/plate.obj"/></geometry>\n'
        '      <material name="burger_grey">', 1))
    with pytest.raises(UrdfError) as err:
        resolve_urdf(urdf)
    assert str(err.value).startswith(f"{urdf}: 'package://test_robot_meshes/meshes/plate.obj': package "
                                     "'test_robot_meshes' not found"), err.value
    resolved = resolve_urdf(urdf, [DATA])
    assert str(DATA / "test_robot_meshes" / "meshes" / "plate.obj") in resolved.read_text()
    monkeypatch.setenv("ROS_PACKAGE_PATH", str(DATA))  # the ROS way finds it too
    assert resolve_urdf(urdf) == resolved
    urdf.write_text(urdf.read_text().replace("plate.obj", "missing.stl"))
    with pytest.raises(UrdfError, match=r"mesh\.urdf: 'package://test_robot_meshes/meshes/missing\.stl': file not found"):
        resolve_urdf(urdf)
    assert resolve_urdf(BURGER_URDF) == BURGER_URDF  # nothing to resolve: the file itself


def test_a_xacro_urdf_is_expanded_and_simulated(tmp_path):
    from twin.bullet import pybullet as p

    profile = load_robot(BURGER_PROFILE, DATA / "two_wheels.urdf.xacro", [DATA])
    geometry = nominal_geometry(profile.urdf)
    assert (geometry.wheel_radius, geometry.wheel_separation) == pytest.approx((0.033, 0.160))
    client = p.connect(p.DIRECT)
    try:
        body = p.loadURDF(str(profile.urdf), physicsClientId=client)  # the mesh path is one PyBullet opens
        assert p.getNumJoints(body, physicsClientId=client) == 5
    finally:
        p.disconnect(client)
    broken = tmp_path / "broken.urdf.xacro"
    broken.write_text((DATA / "two_wheels.urdf.xacro").read_text().replace("${wheel_radius - 0.010}",
                                                                           "${wheel_diameter / 2}"))
    with pytest.raises(RobotProfileError, match=r"broken\.urdf\.xacro: xacro expansion failed"):
        load_robot(BURGER_PROFILE, broken, [DATA])


# --- mounts: any frame name ---------------------------------------------------------------------------
def test_the_laser_mount_follows_the_frame_the_scan_names():
    from harness.scenario.runner import sensor_mounts

    # /tf_static carries base_footprint -> base_scan composed along base_joint and scan_joint
    (tf,) = sensor_mounts(load_robot(BURGER_PROFILE, BURGER_URDF))
    assert (tf.parent, tf.child) == ("base_footprint", "base_scan")
    assert tf.xyz == pytest.approx((-0.032, 0.0, 0.010 + 0.172)) and tf.quaternion == pytest.approx((0, 0, 0, 1))
    mount = SensorMount()
    assert not mount.on_static_transform("base_footprint", "base_scan", -0.032, 0.0, 0.0)  # not 'laser*'
    assert mount.for_frame("base_scan") and mount.pose == (-0.032, 0.0, 0.0)
    given = SensorMount((0.1, 0.0, 0.0), given=True)
    given.on_static_transform("base_footprint", "base_scan", -0.032, 0.0, 0.0)
    assert not given.for_frame("base_scan") and given.pose == (0.1, 0.0, 0.0)


# --- scenarios --------------------------------------------------------------------------------------
def _scenario(tmp_path: Path, robot: str) -> Path:
    path = tmp_path / "s.yaml"
    path.write_text(f"""name: s
world: {{preset: paper000_lab}}
robot: {robot}
start: {{pose: {{x: 1.0, y: 1.25, yaw_deg: 0}}}}
script:
  - drive: {{distance: 1.0, speed: 0.2}}
expect:
  run:
    - {{metric: distance_travelled, ">=": 0.5, unit: m, source: "goal: it moves"}}
""")
    return path


def test_scenarios_name_a_robot_by_its_files_or_a_shipped_name(tmp_path):
    shutil.copy(BURGER_URDF, tmp_path / "b.urdf")
    shutil.copy(BURGER_PROFILE, tmp_path / "b.profile.yaml")
    s = load_scenario(_scenario(tmp_path, "{urdf: b.urdf, profile: b.profile.yaml, lidar: {range_max: 3.0}}"))
    profile, _ = s.robot.build()
    assert (s.robot.name, profile.lidar.range_max, profile.lidar.frame_id) == ("turtlebot3_burger", 3.0, "base_scan")
    assert replace(profile, urdf=BURGER_URDF) == with_lidar(load_robot(BURGER_PROFILE, BURGER_URDF), range_max=3.0)
    assert load_scenario(_scenario(tmp_path, "{name: kara}")).robot.build()[0] == kara()
    with pytest.raises(ScenarioError, match=r"s\.yaml:3: field 'robot.camera': robot 'turtlebot3_burger' has no camera"):
        load_scenario(_scenario(tmp_path, "{urdf: b.urdf, profile: b.profile.yaml, camera: true}"))
    with pytest.raises(ScenarioError, match=r"s\.yaml:3: field 'robot.profile': file not found"):
        load_scenario(_scenario(tmp_path, "{urdf: b.urdf, profile: nope.yaml}"))
    with pytest.raises(ScenarioError, match="give either name"):
        load_scenario(_scenario(tmp_path, "{name: kobuki, urdf: b.urdf, profile: b.profile.yaml}"))
    (tmp_path / "b.profile.yaml").write_text(BURGER_PROFILE.read_text().replace("  max_linear: 0.22 ",
                                                                                "  max_linear: -1 "))
    with pytest.raises(ScenarioError) as err:  # the profile file's own line and field
        load_scenario(_scenario(tmp_path, "{urdf: b.urdf, profile: b.profile.yaml}"))
    assert "field 'robot.profile'" in str(err.value)
    assert f"{tmp_path / 'b.profile.yaml'}:11: field 'drive.max_linear': must be above 0" in str(err.value)


def test_a_loaded_scenario_runs_the_robot_it_read_at_load(tmp_path, monkeypatch):
    """The loader keeps the robot it read (a sweep's runs do not read the files again); a robot
    reference naming other files reads those."""
    import twin.robot_files
    shutil.copy(BURGER_URDF, tmp_path / "b.urdf")
    shutil.copy(BURGER_PROFILE, tmp_path / "b.profile.yaml")
    s = load_scenario(_scenario(tmp_path, "{urdf: b.urdf, profile: b.profile.yaml}"))
    expected_kara = kara()
    reads = []
    real = twin.robot_files.load_robot
    monkeypatch.setattr(twin.robot_files, "load_robot", lambda *a: reads.append(a) or real(*a))
    assert s.robot.build()[0] == s.robot.build()[0] and not reads
    assert replace(s.robot, camera_band=None).build()[0] == s.robot.build()[0] and not reads
    kara_ref = replace(s.robot, name="kara", urdf=None, profile=None, package_path=())
    assert kara_ref.build()[0] == expected_kara and len(reads) == 1


def test_the_turtlebot3_scenario_passes_with_amcl():
    from harness.scenario.runner import run_scenario

    scenario = load_scenario(ROOT / "scenarios" / "turtlebot3_amcl_tracking.yaml")
    result = run_scenario(scenario, seed=0)
    assert result.metrics["distance_travelled"] > 10.5
    assert result.verdict and len(result.checks) == 3, (result.checks, result.failures)
