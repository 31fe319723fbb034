"""Table 3's speed-ups of the second round give the old path's numbers exactly: each change is
checked here against the computation it replaced (kept in this file as the oracle)."""

import math
from dataclasses import replace

import numpy as np
import pybullet as p
import pytest

from harness.scenario.sweep import _load, _one
from stack.text.doorplate_reader import DoorplateReader, shared_reader
from twin.camera import SimulatedCamera
from twin.collision import RAY_MASK
from twin.lidar import _rotation_matrix, ranges_from_hits
from twin.presets import preset
from twin.robots import robot_profile, with_camera_band
from twin.sim import Simulation


def _old_root_pose(robot):
    pos, orn = p.getBasePositionAndOrientation(robot.body, physicsClientId=robot.client)
    return p.multiplyTransforms(pos, orn, *robot._inertial_inv)


def _old_link_pose(robot, name):
    return p.multiplyTransforms(*_old_root_pose(robot), *robot.frames[name])


def test_poses_read_once_a_step_are_the_poses_of_that_step():
    profile = robot_profile("kobuki")
    frames = [profile.base_frame] + [s.frame_id for s in profile.lidars + profile.cameras]
    with Simulation(preset("paper001_corridor"), profile, (3.0, 0.925, 0.0), seed=1) as sim:
        for i in range(120):
            sim.step(0.4, 0.8 if i > 60 else 0.0)
            if i == 80:
                sim.kidnap(20.0, 0.925, 3.0)  # a teleport between steps is seen at once
            assert sim.robot.root_pose() == _old_root_pose(sim.robot)
            for name in frames:
                assert sim.robot.link_pose(name) == _old_link_pose(sim.robot, name)
        x, y, yaw, _ = sim.robot.planar_pose()
        assert math.hypot(x - 20.0, y - 0.925) < 1.5  # the kidnap moved it


def test_ranges_from_hits_are_the_old_comprehensions():
    profile = robot_profile("kobuki")
    with Simulation(preset("paper001_corridor"), profile, (12.0, 0.925, 0.3), seed=1) as sim:
        lidar = sim.lidars[0]
        origin = np.asarray(sim.robot.link_pose(lidar.spec.frame_id)[0])
        a = lidar.angles
        dirs = np.stack([np.cos(a), np.sin(a), np.zeros_like(a)], axis=1)
        length = 8.05
        origins = np.tile(origin, (len(a), 1))
        hits = p.rayTestBatch(origins, origins + dirs * length, numThreads=1, collisionFilterMask=RAY_MASK,
                              physicsClientId=sim.client)
    old = np.where(np.array([h[0] for h in hits]) >= 0, np.array([h[2] for h in hits]) * length, np.inf)
    got = ranges_from_hits(hits, length)
    assert np.isfinite(old).sum() > 100 and np.isinf(old).sum() > 0  # hits and misses both
    np.testing.assert_array_equal(got, old)


def test_rotation_matrices_are_the_stacked_ones():
    q = np.random.default_rng(2).normal(size=(50, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    x, y, z, w = q.T
    old = np.stack([
        np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)], axis=1),
        np.stack([2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)], axis=1),
        np.stack([2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)], axis=1),
    ], axis=1)
    np.testing.assert_array_equal(np.array([_rotation_matrix(tuple(r)) for r in q.tolist()]).reshape(-1, 3, 3), old)


@pytest.mark.parametrize("band, columns", [((0.0, 0.5), (0.0, 1.0)), ((0.25, 0.75), (0.0, 1.0)), (None, None),
                                           ((0.0, 0.5), (0.25, 0.75))])
def test_camera_noise_is_rng_normal_of_the_whole_frame(band, columns):
    profile = robot_profile("kobuki")
    if band is not None:
        profile = with_camera_band(profile, *band, columns=columns)
    spec = profile.camera
    first, end = spec.rendered_rows
    left, right = spec.rendered_columns
    cam = SimulatedCamera(0, spec, np.random.default_rng(7))
    oracle = np.random.default_rng(7)
    rows = np.random.default_rng(1).integers(0, 256, (end - first, right - left, 3), dtype=np.uint8)
    rows[:4] = 255  # saturated and black pixels: the clip at both ends
    rows[4:8] = 0
    for _ in range(2):  # the stream advances by a whole frame a capture
        noise = oracle.normal(0.0, spec.pixel_noise_sigma, (spec.height, spec.width, 3))[first:end, left:right]
        old = np.clip(np.rint(rows.astype(np.float32) + noise.astype(np.float32)), 0, 255).astype(np.uint8)
        np.testing.assert_array_equal(cam._add_noise(rows, first, end, left, right), old)
    assert cam.rng.random() == oracle.random()


def test_camera_noise_kept_by_generator_state_is_the_drawn_noise(monkeypatch):
    """A second camera whose stream starts where the first one's did (the next run of the seed)
    takes each capture's noise from the cache: the same pixels and the generator where drawing
    would have left it; a stream in another state draws its own; the cache stays in its bytes."""
    import twin.camera as camera
    monkeypatch.setattr(camera, "_NOISE", camera.OrderedDict())
    spec = with_camera_band(robot_profile("kobuki"), 0.0, 0.5, columns=(0.25, 0.75)).camera
    (first, end), (left, right) = spec.rendered_rows, spec.rendered_columns
    band = np.random.default_rng(1).integers(0, 256, (end - first, right - left, 3), dtype=np.uint8)
    oracle = np.random.default_rng(11)
    expected = []
    for _ in range(3):
        noise = oracle.normal(0.0, spec.pixel_noise_sigma, (spec.height, spec.width, 3))[first:end, left:right]
        expected.append(np.clip(np.rint(band.astype(np.float32) + noise.astype(np.float32)), 0, 255).astype(np.uint8))
    after = oracle.bit_generator.state
    for _ in range(2):  # two runs of the seed
        cam = SimulatedCamera(0, spec, np.random.default_rng(11))
        for shot in expected:
            np.testing.assert_array_equal(cam._add_noise(band, first, end, left, right), shot)
        assert cam.rng.bit_generator.state == after
        assert len(camera._NOISE) == 3  # the second run drew nothing new
    other = SimulatedCamera(0, spec, np.random.default_rng(12))
    assert not np.array_equal(other._add_noise(band, first, end, left, right), expected[0])
    assert len(camera._NOISE) == 4
    monkeypatch.setattr(camera, "NOISE_CACHE_BYTES", 2 * camera._NOISE[next(iter(camera._NOISE))][0].nbytes)
    SimulatedCamera(0, spec, np.random.default_rng(13))._add_noise(band, first, end, left, right)
    assert len(camera._NOISE) == 2  # the oldest left


def _plate_shots():
    """Captures of two doors' plates (the reader's input in Table 3)."""
    world = preset("paper001_corridor")
    profile = with_camera_band(robot_profile("kobuki"), 0.0, 0.5)
    shots = []
    for door in world.corridor.doors[:2]:
        with Simulation(world, profile, (door.position, 0.925, math.pi / 2), seed=3) as sim:
            for _ in range(30):
                sim.step(0.0, 0.0)
            shots.append(sim.capture_image()[0])
    return shots


def test_a_shared_reader_reads_as_a_fresh_one():
    shots = _plate_shots()
    fresh = []
    for shot in shots:
        reader = DoorplateReader()
        fresh.append(reader.read(shot))
        reader.close()
    assert [r.text for r in fresh] == ["501", "502"]  # (the world's first two rooms) something was read
    shared = shared_reader()
    assert shared_reader() is shared
    for shot, expected in zip(shots[::-1] + shots, fresh[::-1] + fresh, strict=True):
        assert shared.read(shot) == expected


def test_a_worker_parses_its_scenario_once(monkeypatch):
    import harness.scenario.loader as loader
    path = "scenarios/paper001_table3_global_smoke.yaml"
    calls = []
    parse = loader.load_scenario
    monkeypatch.setattr(loader, "load_scenario", lambda f: calls.append(f) or parse(f))
    loaded: dict = {}
    first = _one(path, "AMCL 500", "L01", 0, loaded=loaded)
    assert first.error is None and calls == [path]
    assert _load(path, loaded) is loaded[path] and calls == [path]
    assert loaded[path] == parse(path)  # the run changed nothing in the Scenario it shares with the next


def test_a_landmark_file_parsed_once_gives_each_caller_a_map_of_its_own(tmp_path):
    from stack.text.landmark_map import TextLandmarkMap
    path = "scenarios/maps/paper001_text_landmarks.yaml"
    first, second = TextLandmarkMap.load(path), TextLandmarkMap.load(path)
    assert first is not second and first.landmarks == second.landmarks and len(first) > 10
    first.landmarks.clear()  # a mapping run adds to its own map only
    assert TextLandmarkMap.load(path).landmarks == second.landmarks
    copy = tmp_path / "landmarks.yaml"
    copy.write_text(open(path).read().replace("501", "599", 1))  # a changed file is read again
    assert "599" in TextLandmarkMap.load(copy).landmarks


def test_a_nav2_file_parsed_once_gives_each_caller_parameters_of_its_own(tmp_path):
    from stack.amcl.params import _parse_nav2_yaml, load_nav2_yaml
    path = tmp_path / "amcl.yaml"
    source = open("scenarios/params/nav2_amcl_kobuki.yaml").read()
    path.write_text(source)
    first = load_nav2_yaml(path)
    assert first == _parse_nav2_yaml(path, source, "stack.params.", None) and len(first) > 10  # the old parse
    first["alpha1"] = -1.0  # a caller's change stays its own
    second = load_nav2_yaml(path)
    assert second is not first and second == _parse_nav2_yaml(path, source, "stack.params.", None)
    path.write_text(source.replace("alpha1: 0.05", "alpha1: 0.3"))  # a changed file is read again
    assert load_nav2_yaml(path)["alpha1"] == 0.3


def _old_wall_line(along, lateral, at):
    """moving_strategy._wall_line before the speed-up: np.polyfit, nanmax / nanmin."""
    from stack.text.moving_strategy import MIN_RECESS_BEAMS, WALL_TOLERANCE
    level = _old_wall_level(along, lateral)
    on = np.abs(lateral - level) <= 2 * WALL_TOLERANCE
    if on.sum() < MIN_RECESS_BEAMS or np.ptp(along[on]) < 0.5:
        return np.full_like(at, level)
    for _ in range(2):
        slope, offset = np.polyfit(along[on], lateral[on], 1)
        on = np.abs(lateral - (offset + slope * along)) <= WALL_TOLERANCE
        if on.sum() < MIN_RECESS_BEAMS:
            break
    return offset + slope * at


def _old_wall_level(along, lateral):
    from stack.text.moving_strategy import MIN_RECESS_BEAMS, WALL_EXTENT, WALL_SHARE, WALL_TOLERANCE
    levels = np.unique(np.round(lateral / WALL_TOLERANCE)) * WALL_TOLERANCE
    member = np.abs(lateral[None, :] - levels[:, None]) <= 1.5 * WALL_TOLERANCE
    spread = np.where(member, along[None, :], np.nan)
    enough = member.sum(axis=1) >= max(MIN_RECESS_BEAMS, WALL_SHARE * len(lateral))
    extent = np.where(enough, np.nanmax(spread, axis=1, initial=-np.inf) - np.nanmin(spread, axis=1, initial=np.inf),
                      0.0)
    wide = extent >= WALL_EXTENT * extent.max()
    return float(levels[np.argmax(wide)])


def _corridor_scans():
    """Scans of Table 3's lidar (8 m) driving past doors, straight and a little askew."""
    world = preset("paper001_corridor")
    profile = robot_profile("kobuki")
    from twin.robots import with_lidar
    profile = with_lidar(profile, range_max=8.0)
    scans = []
    for x, yaw, omega in [(2.0, 0.0, 0.0), (30.0, math.pi + 0.05, 0.02), (12.6, 0.03, 0.15)]:
        with Simulation(world, profile, (x, 0.925, yaw), seed=4) as sim:
            for i in range(700):
                out = sim.step(0.5, omega if i % 200 < 100 else -omega)
                scans += out.scans
    return scans[::3]


@pytest.fixture(scope="module")
def corridor_scans():
    return _corridor_scans()


def test_wall_lines_give_the_old_decisions(corridor_scans):
    """_wall_level picks the old level bit for bit; _wall_line's closed-form fit is np.polyfit's
    line to rounding (1e-12 m), so every decision on it (the wall width, which beams are a
    recess, its side, place and width) is the old one."""
    import stack.text.moving_strategy as ms
    from stack.text.laser_areas import CorridorModel, analyse
    scans = corridor_scans
    model = CorridorModel(1.85, None, recess=(0.05, 1.0))
    found = widths = 0
    for scan in scans:
        reading = analyse(scan, model)
        directions = [0.0, math.pi] if reading.axis is None else [reading.axis, reading.axis + math.pi]
        for direction in directions:
            along, across, ok = ms._beside(scan, direction)
            for side in (+1, -1):
                lateral = side * across
                near = ok & (lateral > 0)
                if near.sum() >= ms.MIN_RECESS_BEAMS:
                    assert ms._wall_level(along[near], lateral[near]) == _old_wall_level(along[near], lateral[near])
            new_w = ms.wall_width(scan, direction)
            with pytest.MonkeyPatch.context() as mp:
                mp.setattr(ms, "_wall_line", _old_wall_line)
                old_w = ms.wall_width(scan, direction)
                old_r = [ms._recesses(scan, direction, cut) for cut in (0.025, 0.075)]
            new_r = [ms._recesses(scan, direction, cut) for cut in (0.025, 0.075)]
            assert (new_w is None) == (old_w is None)
            if new_w is not None:
                widths += 1
                assert abs(new_w - old_w) < 1e-12
            for new, old in zip(new_r, old_r, strict=True):
                assert [(s, a, w) for s, a, _, w in new] == [(s, a, w) for s, a, _, w in old]
                np.testing.assert_allclose([d for _, _, d, _ in new], [d for _, _, d, _ in old], rtol=0, atol=1e-12)
                found += len(new)
    assert found > 50 and widths > 100  # doors were passed and walls measured (204 and 140 of 70 scans)


def test_line_fit_is_polyfits_line():
    from stack.text.moving_strategy import _line_fit
    rng = np.random.default_rng(3)
    for n in (3, 10, 300):
        x = rng.uniform(-2.6, 2.6, n)
        y = 0.9 + 0.01 * x + rng.normal(0, 0.005, n)
        np.testing.assert_allclose(_line_fit(x, y), np.polyfit(x, y, 1), rtol=1e-10, atol=1e-13)
    x = np.full(5, 0.3)  # one along position: the least-norm answer polyfit gives
    y = np.linspace(0.9, 1.0, 5)
    with pytest.warns(np.exceptions.RankWarning):
        np.testing.assert_allclose(_line_fit(x, y), np.polyfit(x, y, 1))


def _old_near(scan, direction, half_width):
    """The whole scan's selection the beam windows replaced: every beam's offset wrapped."""
    from stack.core.se2 import wrap_angle
    a = scan.angle_min + scan.angle_increment * np.arange(len(scan.ranges))
    off = wrap_angle(a - direction)
    sel = np.abs(off) <= half_width
    return np.nonzero(sel)[0], off[sel]


def test_beams_near_a_direction_are_the_whole_scans(corridor_scans):
    from dataclasses import replace as copy
    from stack.text import beams
    rng = np.random.default_rng(5)
    scan = corridor_scans[0]
    n = len(scan.ranges)
    variants = [scan, copy(scan, angle_min=0.3), copy(scan, angle_min=-1.0, angle_increment=scan.angle_increment / 2),
                copy(scan, angle_increment=2 * math.pi / (n - 7)),  # a little over a turn: beams alias
                copy(scan, ranges=scan.ranges[:300]), copy(scan, ranges=scan.ranges[:1]),
                copy(scan, angle_increment=-scan.angle_increment)]  # clockwise: the whole scan
    checked = 0
    for variant in variants:
        for _ in range(150):
            direction = rng.uniform(-8.0, 8.0)
            for half_width in (math.radians(2.0), math.radians(3.0), math.radians(15.0), math.radians(100.0)):
                index, off = beams.near(variant, direction, half_width)
                old_index, old_off = _old_near(variant, direction, half_width)
                np.testing.assert_array_equal(index, old_index)
                assert off.tobytes() == old_off.tobytes()
                checked += len(index)
    assert checked > 10000


def test_median_is_numpys():
    from stack.text import beams
    rng = np.random.default_rng(6)
    for n in list(range(1, 30)) + [200, 201]:
        for _ in range(20):
            v = rng.normal(1.0, 0.3, n)
            assert beams.median(v) == float(np.median(v))
    assert beams.median(np.array([1.0, 1.0, 2.0, 2.0])) == 1.5


def _old_side_distance(scan, direction):
    from stack.core.se2 import wrap_angle
    from stack.text.laser_areas import SIDE_WINDOW
    r = np.asarray(scan.ranges, dtype=float)
    angles = scan.angle_min + scan.angle_increment * np.arange(len(r))
    off = wrap_angle(angles - direction)
    sel = (np.abs(off) <= SIDE_WINDOW) & np.isfinite(r)
    return float(np.median(r[sel] * np.cos(off[sel]))) if sel.any() else None


def _old_front_wall(scan):
    from stack.core.se2 import wrap_angle
    from stack.text.landmark_map import FRONT_WINDOW, WALL_FIT_BAND, WALL_FIT_MIN_BEAMS, WALL_FIT_WINDOW
    r = np.asarray(scan.ranges, dtype=float)
    a = wrap_angle(scan.angle_min + scan.angle_increment * np.arange(len(r)))
    sel = (np.abs(a) <= FRONT_WINDOW) & np.isfinite(r)
    if not sel.any():
        return None
    ahead = float(np.median(r[sel]))
    sel = (np.abs(a) <= WALL_FIT_WINDOW) & np.isfinite(r)
    sel &= np.abs(r * np.cos(a) - ahead) <= WALL_FIT_BAND
    if sel.sum() < WALL_FIT_MIN_BEAMS:
        return None
    pts = np.column_stack([r[sel] * np.cos(a[sel]), r[sel] * np.sin(a[sel])])
    centre = pts.mean(axis=0)
    _, _, vt = np.linalg.svd(pts - centre, full_matrices=False)
    normal = vt[1] if np.dot(vt[1], centre) > 0 else -vt[1]
    return float(np.dot(normal, centre)), float(math.atan2(normal[1], normal[0]))


def test_scan_windows_give_the_old_values_bit_for_bit(corridor_scans):
    """The side distances, the range ahead and the front wall on the beam windows: the old
    whole-scan values exactly."""
    from stack.text.landmark_map import front_wall
    from stack.text.laser_areas import _side_distance
    from stack.text.moving_strategy import _range_at
    from stack.core.se2 import wrap_angle
    rng = np.random.default_rng(7)
    walls = 0
    for scan in corridor_scans:
        for direction in rng.uniform(-4.0, 4.0, 4):
            assert _side_distance(scan, direction) == _old_side_distance(scan, direction)
            r = np.asarray(scan.ranges, dtype=float)
            a = scan.angle_min + scan.angle_increment * np.arange(len(r))
            sel = (np.abs(wrap_angle(a - direction)) <= math.radians(5)) & np.isfinite(r)
            assert _range_at(scan, direction) == (float(np.min(r[sel])) if sel.any() else None)
        assert front_wall(scan) == _old_front_wall(scan)
    world = preset("paper001_corridor")
    facing = []  # scans facing a door, as at a plate
    for door, dyaw in zip(world.corridor.doors[:3], (0.0, 0.05, -0.1), strict=True):
        with Simulation(world, robot_profile("kobuki"), (door.position, 0.925, math.pi / 2 + dyaw), seed=2) as sim:
            for _ in range(25):
                facing += sim.step(0.0, 0.0).scans
    for scan in facing:
        turned = replace(scan, angle_min=scan.angle_min + rng.uniform(-0.2, 0.2))  # the door ahead, askew
        for s in (scan, turned):
            assert front_wall(s) == _old_front_wall(s)
            walls += front_wall(s) is not None
    assert walls > 6


def test_the_gauge_wants_a_width_only_where_it_keeps_one():
    """The moving strategy measures the wall width only when the gauge would keep it (every
    `spacing` metres): the samples kept are those of measuring every scan."""
    from stack.text.corridor_gauge import CorridorGauge
    every, asked = CorridorGauge(), CorridorGauge()
    rng = np.random.default_rng(8)
    travelled, measured = 0.0, 0
    for i in range(400):
        travelled += rng.choice([0.0, 0.0, 0.01, 0.03, 0.06])  # standing, creeping, cruising
        width = None if i % 17 == 0 else 1.85 + rng.normal(0, 0.01)  # some scans measure none
        every.add(travelled, width)
        if asked.wants(travelled):
            measured += 1
            asked.add(travelled, width)
    assert list(asked.samples) == list(every.samples) and asked.width == every.width
    assert len(every.samples) > 50 and measured < 300  # scans measured for nothing are skipped


def test_the_front_wall_fitted_when_read_is_the_newest_scans(corridor_scans, monkeypatch):
    """Text-MCL fits the wall ahead only when it reads it (at a plate): the value is the one
    fitting every scan gives, the newest scan with a wall ahead, also past the candidates it
    keeps (FRONT_WALL_CANDIDATES) and across scans without one."""
    import stack.text.text_mcl as tm
    from stack.maps import OccupancyGrid
    from stack.text.landmark_map import front_wall
    monkeypatch.setattr(tm, "FRONT_WALL_CANDIDATES", 3)
    grid = OccupancyGrid(np.zeros((20, 20), dtype=np.int8), 0.05)
    mcl = tm.create(grid, {"landmarks": "scenarios/maps/paper001_text_landmarks.yaml"}, np.random.default_rng(0))
    scans = list(corridor_scans)
    walls = []  # the same scans facing a wall 1.2 m ahead: a line across the front beams
    for scan in scans[::10]:
        angles = scan.angle_min + scan.angle_increment * np.arange(len(scan.ranges))
        ahead = np.abs(np.cos(angles)) > 0.9
        ranges = np.where(ahead & (np.cos(angles) > 0), 1.2 / np.maximum(np.cos(angles), 1e-9), scan.ranges)
        walls.append(replace(scan, ranges=ranges.astype(np.float32)))
    sequence = [s for pair in zip(scans[::10], walls, strict=True) for s in pair] + scans[:40] + walls[:7] + scans[40:60]
    expected, expected_scan, fitted = None, None, 0
    for i, scan in enumerate(sequence):
        mcl.on_scan(scan)
        wall = front_wall(scan.counter_clockwise())
        if wall is not None:
            expected, expected_scan, fitted = wall, scan.counter_clockwise(), fitted + 1
        if i % 5 == 0 or i == len(sequence) - 1:
            assert mcl.last_front_wall == expected
            assert mcl.last_scan is expected_scan or np.array_equal(mcl.last_scan.ranges, expected_scan.ranges)
    assert fitted >= 10 and fitted < len(sequence) - 50  # scans with a wall ahead and many without
