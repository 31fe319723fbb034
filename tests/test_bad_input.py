"""Issue 11 item 2: no user input gives a traceback, and every value that sizes memory or
time has a bound with a clear refusal naming file:line:field. One test per measured
problem (lidar rate_hz 100000, x 1.0e+300, a width .inf, a billion laughs, 1e9 particles,
1e12 seeds, a 2 km world and its PGM, --resolution 0.0001, z-weights all 0, '1.0e9' read
as text), the bounds themselves, and the command line on nasty files."""

from __future__ import annotations

import re
import struct
import subprocess
import sys
import time
import zlib
from pathlib import Path

import numpy as np
import pytest
import yaml

from harness.scenario.loader import ScenarioError, load_scenario
from harness.scenario.model import MAX_RUNS, MAX_SEEDS, MAX_START_LOCATIONS
from stack.core.yaml_input import MAX_YAML_DEPTH, MAX_YAML_NODES, YamlInputError, load_yaml
from stack.localizer import StackConfigError
from stack.maps.occupancy_grid import MAX_CELLS, MapFormatError, OccupancyGrid
from twin.robots import LIDAR_BEAMS, RobotProfileError, kara, kobuki, robot_profile, with_lidar
from twin.world_spec import WorldSpecError, load_world_spec, world_spec_from_dict

ROOT = Path(__file__).resolve().parents[1]
BAD_INPUT = 2

BASE = """\
name: bad_input
world: {preset: paper001_corridor, overrides: {floors: [5]}, floor: 5}
robot: {name: kobuki, lidar: {range_max: 8.0}}
stack: {method: amcl, params: {max_particles: 2000}}
start:
  pose: {x: 1.0, y: 0.925, yaw_deg: 0}
  initial_pose_known: true
script:
  - drive: {distance: 2.0, speed: 0.5}
duration_limit: 60
expect:
  run:
    - {metric: final_position_error, "<=": 0.10, unit: m, source: "goal"}
"""

# 945 bytes of nested aliases: 9 ** 9 = 387 M "lol"s once expanded
LAUGHS = ("lol0: &l0 [lol, lol, lol, lol, lol, lol, lol, lol, lol]\n"
          + "".join(f"lol{d}: &l{d} [{', '.join([f'*l{d - 1}'] * 9)}]\n" for d in range(1, 9)))


def write(tmp_path: Path, text: str, name: str = "s.yaml") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def refused(tmp_path: Path, text: str, field: str | None, *fragments: str) -> str:
    path = write(tmp_path, text)
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    message = str(info.value)
    assert re.match(rf"{re.escape(str(path))}:\d+: ", message), message
    if field is not None:
        assert f"field '{field}'" in message, message
    for fragment in fragments:
        assert fragment in message, message
    return message


# --- the measured problems -----------------------------------------------------------------------
@pytest.mark.parametrize("old, new, field, fragment", [
    ("lidar: {range_max: 8.0}", "lidar: {range_max: 8.0, rate_hz: 100000}", "robot.lidar.rate_hz", "LIDAR_RATE_HZ"),
    ("lidar: {range_max: 8.0}", "lidar: {range_max: 8.0, rate_hz: 0.5}", "robot.lidar.rate_hz", "1 to 100 Hz"),
    ("lidar: {range_max: 8.0}", "lidar: {range_max: 1.0e+9}", "robot.lidar.range_max", "LIDAR_MAX_RANGE"),
    ("lidar: {range_max: 8.0}", "lidar: {range_max: 8.0, noise_scale: 1.0e+9}", "robot.lidar.noise_scale",
     "LIDAR_MAX_NOISE_SCALE"),
    ("x: 1.0,", "x: 1.0e+300,", "start.pose.x", "MAX_COORDINATE"),
    ("x: 1.0,", "x: .nan,", "start.pose.x", "finite"),
    ("yaw_deg: 0}", "yaw_deg: -1.0e+12}", "start.pose.yaw_deg", "MAX_ANGLE_DEG"),
    ("distance: 2.0,", "distance: 1.0e+300,", "script[0].drive.distance", "MAX_DISTANCE"),
    ("duration_limit: 60", "duration_limit: 1.0e+9", "duration_limit", "MAX_DURATION"),
    ("duration_limit: 60", "duration_limit: .inf", "duration_limit", "finite"),
    ("duration_limit: 60", "duration_limit: 1.0e9", "duration_limit",
     "YAML reads 1.0e9 as text; write 1.0e+9"),
    ("duration_limit: 60", "duration_limit: 60\nseeds: 1000000000000", "seeds", "MAX_SEEDS"),
    ("duration_limit: 60", "duration_limit: 60\nseeds: 1e12", "seeds", "YAML reads 1e12 as text; write 1000000000000"),
    ('"<=": 0.10', '"<=": 1.0e+300', "expect.run[0].<=", "MAX_NUMBER"),
    ("floor: 5}", "floor: 100000}", "world.floor", "MAX_FLOOR_NUMBER"),
])
def test_a_value_past_its_bound_is_refused_naming_the_field(tmp_path, old, new, field, fragment):
    assert old in BASE
    refused(tmp_path, BASE.replace(old, new, 1), field, fragment)


@pytest.mark.parametrize("override, field, fragment", [
    ("{floors: [5], corridor: {width: .inf}}", "world.overrides.corridor.width", "finite"),
    ("{floors: [5], corridor: {length: 1.0e+300}}", "world.overrides.corridor.length", "MAX_WORLD_EXTENT"),
    ("{floors: [5], corridor: {length: 999.0, width: 999.0}}", "world.overrides.corridor.length", "MAX_CELLS"),
    ("{floors: [5], corridor: {doors: {position: 3}}}", "world.overrides.corridor.doors", "a list"),
    ("{floors: [5], corridor: {plate: {offset: abc}}}", "world.overrides.corridor.plate.offset", "a number"),
    ("{floors: [1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18, 19, 20, 21]}", "world.overrides.floors",
     "MAX_FLOORS"),
    ("{floors: [5], corridor: {1: 2}}", "world.overrides.corridor", "keys are names"),
])
def test_an_impossible_world_is_a_scenario_error(tmp_path, override, field, fragment):
    text = BASE.replace("overrides: {floors: [5]}", f"overrides: {override}")
    path = write(tmp_path, text)
    with pytest.raises(ScenarioError) as info:  # at load (placement checks build it) or at build
        load_scenario(path).world.build()
    assert f"field '{field}'" in str(info.value) and fragment in str(info.value), str(info.value)


def test_a_2km_outline_is_refused_before_any_map_is_made():
    with pytest.raises(WorldSpecError, match=r"MAX_WORLD_EXTENT"):
        world_spec_from_dict({"name": "big", "outline": [2000.0, 2000.0]})
    # within the extent bound but not the map's cell budget (62 500 m^2 at 0.05 m)
    with pytest.raises(WorldSpecError, match=r"field 'outline'.*M map cells at 0.05 m; at most 25 M"):
        world_spec_from_dict({"name": "big", "outline": [300.0, 300.0]})
    world_spec_from_dict({"name": "ok", "outline": [240.0, 240.0]})  # under the cap
    world_spec_from_dict({"name": "long", "corridor": {"length": 999.0, "width": 1.85}})


def test_a_billion_laughs_is_refused_at_once_and_anchors_still_work(tmp_path):
    assert len(LAUGHS) < 1000
    t0 = time.perf_counter()
    refused(tmp_path, LAUGHS + BASE, None, "MAX_YAML_NODES")
    # the laughs inside a free-form mapping (stack.params), where values are constructed
    refused(tmp_path, LAUGHS + BASE.replace("params: {max_particles: 2000}", "params: {x: *l8}"), None,
            "MAX_YAML_NODES")
    assert time.perf_counter() - t0 < 2.0
    shared = BASE.replace("expect:\n  run:", "expect: &e\n  run:") + "success: {max_position_error: 0.05}\n"
    assert load_scenario(write(tmp_path, shared)).expect.run
    for name in ("paper001_table3_global.yaml", "paper001_table3_global_smoke.yaml"):  # &amcl_expect
        assert "&amcl_expect" in (ROOT / "scenarios" / name).read_text()
        load_scenario(ROOT / "scenarios" / name)


@pytest.mark.parametrize("value, fragment", [
    ("&a [1, *a]", "contains it"),
    ("&a {b: *a}", "contains it"),
    ("[" * 5000 + "]" * 5000, "MAX_YAML_DEPTH"),
    ("{b: " * (MAX_YAML_DEPTH + 1) + "1" + "}" * (MAX_YAML_DEPTH + 1), "MAX_YAML_DEPTH"),
    ("9" * 5000, "cannot read the value"),
    ("2001-13-45", "cannot read the value"),
    ("{<<: 1}", "not valid YAML"),
    ("!!binary 'a'", "not valid YAML"),
    ("!!python/object:os.system x", "not valid YAML"),
])
def test_yaml_that_the_reader_cannot_take_is_a_scenario_error(tmp_path, value, fragment):
    """Each value in a free-form mapping, where the loader constructs what it finds."""
    t0 = time.perf_counter()
    refused(tmp_path, BASE.replace("params: {max_particles: 2000}", f"params: {{x: {value}}}"), None, fragment)
    assert time.perf_counter() - t0 < 2.0
    refused(tmp_path, BASE.replace("pose: {x: 1.0,", "pose: {<<: 1, x: 1.0,"), None, "not valid YAML")


def test_yaml_bounds_apply_to_every_yaml_reader(tmp_path):
    with pytest.raises(YamlInputError, match="MAX_YAML_NODES"):
        load_yaml(LAUGHS)
    with pytest.raises(YamlInputError, match="MAX_YAML_BYTES"):
        load_yaml("a: '" + "x" * 2_000_000 + "'")
    assert load_yaml("a: &a [1, 2]\nb: *a\n") == {"a": [1, 2], "b": [1, 2]}
    assert MAX_YAML_NODES >= 40 * 407  # the largest shipped scenario: 407 values
    with pytest.raises(WorldSpecError, match="MAX_YAML_NODES"):
        load_world_spec(write(tmp_path, LAUGHS + "name: x\noutline: [10, 10]\n", "w.yaml"))
    with pytest.raises(WorldSpecError, match="UTF-8"):
        (tmp_path / "bin.yaml").write_bytes(b"\xff\xfe\x00")
        load_world_spec(tmp_path / "bin.yaml")
    nav2 = write(tmp_path, LAUGHS + "amcl: {ros__parameters: {}}\n", "nav2.yaml")
    from stack.amcl.params import resolve_params
    with pytest.raises(StackConfigError, match="MAX_YAML_NODES"):
        resolve_params({"params_file": str(nav2)})
    (tmp_path / "m.pgm").write_bytes(b"P5\n2 2\n255\n" + bytes(4))
    with pytest.raises(MapFormatError, match="MAX_YAML_NODES"):
        OccupancyGrid.load(write(tmp_path, LAUGHS + "image: m.pgm\n", "map.yaml"))


@pytest.mark.parametrize("start, fragment", [
    ("named: [" + ", ".join(f"{{name: L{i}, x: 1.0, y: 0.925}}" for i in range(MAX_START_LOCATIONS + 1)) + "]",
     "MAX_START_LOCATIONS"),
    ("named: [" + ", ".join(f"{{name: L{i}, x: 1.0, y: 0.925}}" for i in range(20)) + "]", "MAX_RUNS"),
])
def test_start_locations_and_runs_are_bounded(tmp_path, start, fragment):
    text = BASE.replace("  pose: {x: 1.0, y: 0.925, yaw_deg: 0}\n  initial_pose_known: true", "  " + start)
    text += f"seeds: {MAX_SEEDS}\n" if fragment == "MAX_RUNS" else ""
    assert MAX_RUNS < 20 * MAX_SEEDS
    refused(tmp_path, text, None, fragment)


# --- the stack's parameters -------------------------------------------------------------------------
@pytest.mark.parametrize("params, fragment", [
    ({"max_particles": 10**9}, "MAX_PARTICLES"),
    ({"max_particles": "1e9"}, "YAML reads 1e9 as text; write 1000000000"),
    ({"min_particles": 10**9, "max_particles": 10**9}, "MAX_PARTICLES"),
    ({"max_beams": 10**6}, "MAX_BEAMS"),
    ({"max_particles": 100_000, "max_beams": 1000}, "MAX_PARTICLE_BEAMS"),
    ({"z_hit": 0.0, "z_rand": 0.0}, "must sum to more than 0"),
    ({"laser_model_type": "beam", "z_hit": 0, "z_short": 0, "z_max": 0, "z_rand": 0}, "must sum to more than 0"),
])
def test_amcl_parameters_that_size_an_update_are_bounded(params, fragment):
    from stack.amcl.params import resolve_params
    with pytest.raises(StackConfigError, match=re.escape(fragment)):
        resolve_params(params)


def test_all_zero_weights_no_longer_reach_numpy(recwarn):
    from stack.amcl.params import resolve_params
    with pytest.raises(StackConfigError):
        resolve_params({"z_hit": 0, "z_rand": 0, "z_short": 0, "z_max": 0})
    resolve_params({"z_hit": 0.0, "z_rand": 1.0})  # one weight is enough
    assert not [w for w in recwarn if issubclass(w.category, RuntimeWarning)]


@pytest.mark.parametrize("params, fragment", [
    ({"particles": 10**9}, "MAX_PARTICLES"),
    ({"laser_candidates": 10**9}, "MAX_CANDIDATES"),
])
def test_text_mcl_particles_and_candidates_are_bounded(params, fragment):
    from stack.core.params import resolve
    from stack.text.text_mcl import PARAMS
    with pytest.raises(StackConfigError, match=fragment):
        resolve("text_mcl", PARAMS, {"landmarks": "x.yaml", **params})


def _open_grid(size_m: float = 20.0, resolution: float = 0.05) -> OccupancyGrid:
    n = int(size_m / resolution)
    data = np.zeros((n, n), dtype=np.int8)
    data[0, :] = data[-1, :] = data[:, 0] = data[:, -1] = 100
    return OccupancyGrid(data, resolution)


@pytest.mark.parametrize("method, params", [
    ("markov", {"cell_size": 0.001}),
    ("markov", {"heading_step_deg": 0.01}),
    ("angle_histogram", {"cell_size": 0.05, "heading_step_deg": 0.1}),
])
@pytest.mark.parametrize("memory, refusal", [({}, "max_memory_mb"), ({"max_memory_mb": 10**7}, "MAX_GRID_STATES")])
def test_grid_methods_refuse_more_states_than_the_cap(method, params, memory, refusal):
    """Refused at once, before any allocation: by the memory bound (stack/grid/memory.py) at
    its default, and by the state cap when the bound is raised past what the states need."""
    from stack.registry import create_localizer
    t0 = time.perf_counter()
    with pytest.raises(StackConfigError, match=refusal):
        create_localizer(method, _open_grid(), params | memory, np.random.default_rng(0))
    assert time.perf_counter() - t0 < 2.0


@pytest.mark.parametrize("params, fragment", [
    ({"lowpass_half_window": 10**9}, "MAX_LOWPASS_HALF_WINDOW"),
    ({"peaks": 10**6}, "MAX_PEAKS"),
])
def test_angle_histogram_windows_are_bounded(params, fragment):
    from stack.registry import create_localizer
    with pytest.raises(StackConfigError, match=fragment):
        create_localizer("angle_histogram", _open_grid(), params, np.random.default_rng(0))


# --- the robot ---------------------------------------------------------------------------------------
def test_lidar_and_camera_bounds():
    for name in ("kobuki", "kara"):
        robot_profile(name)  # the shipped profiles are within the bounds
    assert with_lidar(kobuki(), rate_hz=1.0).lidar.beam_count == 8000 <= LIDAR_BEAMS[1]
    assert with_lidar(kobuki(), rate_hz=100.0).lidar.beam_count == 80
    with pytest.raises(RobotProfileError, match="LIDAR_RATE_HZ"):
        with_lidar(kara(), rate_hz=1.0e5)  # no sample rate: the rate alone would be 1e5 scans/s
    with pytest.raises(RobotProfileError, match="camera width"):
        kobuki().camera.at_resolution(100_000, 100)
    with pytest.raises(RobotProfileError, match="CAMERA_MAX_RATE_HZ"):
        from dataclasses import replace
        replace(kobuki().camera, rate_hz=1e6).check()


# --- maps ------------------------------------------------------------------------------------------------
MAP_META = {"resolution": 0.05, "origin": [0.0, 0.0, 0.0], "negate": 0, "occupied_thresh": 0.65,
            "free_thresh": 0.196}


def _map(tmp_path: Path, image: str, **changes) -> Path:
    path = tmp_path / "map.yaml"
    path.write_text(yaml.safe_dump({**MAP_META, "image": image, **changes}))
    return path


def test_map_images_are_sized_from_their_header_before_decoding(tmp_path):
    (tmp_path / "big.pgm").write_bytes(b"P5\n40000 40000\n255\n" + bytes(1000))
    with pytest.raises(MapFormatError, match=r"40000 x 40000 = 1600.0 M cells.*MAX_CELLS"):
        OccupancyGrid.load(_map(tmp_path, "big.pgm"))
    from PIL import Image
    for side in (6000, 60000):  # above our cap; above Pillow's own
        Image.new("L", (8, 8)).save(tmp_path / "small.png")
        raw = bytearray((tmp_path / "small.png").read_bytes())
        raw[16:24] = struct.pack(">II", side, side)  # the IHDR's width and height
        raw[29:33] = struct.pack(">I", zlib.crc32(bytes(raw[12:29])) & 0xFFFFFFFF)
        (tmp_path / "big.png").write_bytes(bytes(raw))
        with pytest.raises(MapFormatError, match="MAX_CELLS"):
            OccupancyGrid.load(_map(tmp_path, "big.png"))
    assert MAX_CELLS == 25_000_000


@pytest.mark.parametrize("changes, fragment", [
    ({"resolution": 1e-9}, "MIN_RESOLUTION"),
    ({"resolution": 1e9}, "MAX_RESOLUTION"),
    ({"origin": [1.0e+300, 0.0, 0.0]}, "MAX_ORIGIN"),
])
def test_map_yaml_numbers_are_bounded(tmp_path, changes, fragment):
    (tmp_path / "m.pgm").write_bytes(b"P5\n2 2\n255\n" + bytes(4))
    with pytest.raises(MapFormatError, match=fragment):
        OccupancyGrid.load(_map(tmp_path, "m.pgm", **changes))


# --- the command line and pytest collection ------------------------------------------------------------
NASTY = {
    "rate.yaml": BASE.replace("lidar: {range_max: 8.0}", "lidar: {range_max: 8.0, rate_hz: 100000}"),
    "far.yaml": BASE.replace("x: 1.0,", "x: 1.0e+300,"),
    "inf.yaml": BASE.replace("overrides: {floors: [5]}", "overrides: {floors: [5], corridor: {width: .inf}}"),
    "laughs.yaml": LAUGHS + BASE,
    "loop.yaml": "a: &a [1, *a]\n" + BASE,
    "particles.yaml": BASE.replace("max_particles: 2000", "max_particles: 1000000000"),
}


def _cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "harness.cli", *args], capture_output=True, text=True,
                          timeout=120, cwd=ROOT)


def test_twin_run_on_nasty_files_exits_2_without_a_traceback(tmp_path):
    for name, text in NASTY.items():
        proc = _cli("run", str(write(tmp_path, text, name)))
        assert proc.returncode == BAD_INPUT, (name, proc.stdout, proc.stderr)
        assert "Traceback" not in proc.stderr, (name, proc.stderr)
        assert proc.stderr.startswith("twin: error: "), (name, proc.stderr)


def test_twin_world_export_refuses_a_resolution_past_the_cell_cap(tmp_path):
    t0 = time.perf_counter()
    proc = _cli("world", "export", "paper001_corridor", "--resolution", "0.0001", "--out", str(tmp_path / "out"))
    assert proc.returncode == BAD_INPUT and "Traceback" not in proc.stderr, proc.stderr
    assert "MAX_CELLS" in proc.stderr and "or coarser" in proc.stderr, proc.stderr
    assert time.perf_counter() - t0 < 30
    assert not (tmp_path / "out" / "map.pgm").exists()


def test_a_bad_scenario_in_a_folder_does_not_abort_collection(tmp_path):
    """loc-twin's pytest plugin turns a ScenarioError into a failing item; every bad input is one."""
    for name, text in NASTY.items():
        write(tmp_path, text, name)
    proc = subprocess.run([sys.executable, "-m", "pytest", "--collect-only", "-q", "-p", "no:cacheprovider",
                           "-p", "harness.pytest_plugin", "--loc-twin-scenarios", str(tmp_path),
                           "--rootdir", str(tmp_path), "-c", "/dev/null", str(tmp_path)],
                          capture_output=True, text=True, timeout=120, cwd=tmp_path)
    out = proc.stdout + proc.stderr
    assert proc.returncode == 0, out
    assert "error" not in out.lower().replace("scenarioerror", ""), out
    assert out.count("::") >= len(NASTY) - 1, out  # particles.yaml loads (the method checks it when it runs)
