"""The twin's step trims (issue 14 part 1) give the old computation's numbers exactly: each
is checked against the code it replaced (kept here as the oracle)."""

import math

import numpy as np
import pybullet as p
import pytest

from twin.collision import RAY_MASK
from twin.odometry import YawGyro
from twin.presets import preset
from twin.robot import SimRobot
from twin.robots import robot_profile
from twin.sim import Simulation


def _old_set_wheel_speeds(robot, left, right):
    p.setJointMotorControlArray(robot.body, robot.wheels, p.VELOCITY_CONTROL, targetVelocities=[left, right],
                                forces=[robot.profile.drive.wheel_max_torque] * 2, physicsClientId=robot.client)


def _commands(i):
    if i < 120:
        return 0.5, 0.0  # ramps up, then cruises: the same wheel targets step after step
    if i < 180:
        return 0.0, 1.2  # stops and turns
    if i < 260:
        return 0.4, -0.3
    return 0.0, 0.0


def _run(old_motors: bool, monkeypatch=None):
    out = []
    with Simulation(preset("paper001_corridor"), robot_profile("kobuki"), (3.0, 0.925, 0.0), seed=3,
                    with_plates=False) as sim:
        if old_motors:
            monkeypatch.setattr(SimRobot, "set_wheel_speeds", _old_set_wheel_speeds)
        for i in range(320):
            if i == 200:
                sim.kidnap(9.0, 0.925, 0.5)
            o = sim.step(*_commands(i))
            out.append((sim.true_pose(), sim.robot.wheel_angles(), [s.ranges.tobytes() for s in o.scans],
                        [repr(m) for m in o.odometry]))
        if old_motors:
            monkeypatch.undo()
    return out


def test_wheel_motors_told_only_on_a_change_step_as_when_told_every_step(monkeypatch):
    new = _run(False)
    old = _run(True, monkeypatch)
    assert new == old
    assert sum(1 for _, _, scans, _ in new if scans) >= 30  # scans were compared, not only poses


def test_gyro_noise_in_blocks_is_the_scalar_draws():
    spec = robot_profile("kobuki").odometry
    assert spec.gyro_noise_density > 0
    gyro = YawGyro(spec, np.random.default_rng(11), 100.0)
    rng = np.random.default_rng(11)
    bias = rng.normal(0.0, spec.gyro_bias_sigma) if spec.gyro_bias_sigma > 0 else 0.0
    assert gyro.bias == bias
    heading = 0.0
    for i in range(2 * YawGyro.NOISE_BLOCK + 5):  # across block boundaries
        rate = 0.3 * math.sin(i / 40)
        gyro.sample(rate, 0.01)
        heading += (rate + bias + rng.normal(0.0, gyro.noise_sigma)) * 0.01  # the old sample()
        assert gyro.heading == heading


def test_scan_scalars_are_the_specs_in_float32():
    profile = robot_profile("kobuki")
    with Simulation(preset("paper001_corridor"), profile, (3.0, 0.925, 0.0), seed=1, with_plates=False) as sim:
        scans = [s for _ in range(40) for s in sim.step(0.3, 0.0).scans]
    spec = profile.lidar
    assert scans
    for scan in scans:
        for name in ("angle_min", "angle_max", "angle_increment", "time_increment", "scan_time",
                     "range_min", "range_max"):
            assert getattr(scan, name) == float(np.float32(getattr(spec, name)))


def test_static_rays_cast_in_the_ray_world_as_pybullet_casts_them_in_the_world():
    """The ray world (twin/wall_rays.py: Bullet's triangle test on a grid of our own) against
    the old computation: pybullet.rayTestBatch in the world's client, every body in the rays'
    broadphase."""
    profile = robot_profile("kobuki")
    with Simulation(preset("paper001_corridor"), profile, (3.0, 0.925, 0.2), seed=2, with_plates=False) as sim:
        lidar = sim.lidar
        assert lidar.static_rays is sim.world.ray_world is not None
        compared = 0
        for i in range(300):
            sim.step(0.5, 0.6 if 100 < i < 160 else 0.0)
            if i % 37 == 0:
                got = lidar._cast_scan()
                lidar.static_rays = None  # the old computation
                old = lidar._cast_scan()
                lidar.static_rays = sim.world.ray_world
                assert got.tobytes() == old.tobytes()
                assert np.isfinite(got).sum() > 100
                compared += 1
        assert compared >= 8


def _their_fractions(sim, origins, ends):
    theirs = p.rayTestBatch(origins, ends, numThreads=1, collisionFilterMask=RAY_MASK, physicsClientId=sim.client)
    return [t[2] if t[0] >= 0 else 1.0 for t in theirs]


def test_ray_world_fractions_are_rayTestBatch_s_on_random_rays_between_the_planes():
    """Hit or not and the hit fraction, against the whole boxes in the world's client, on rays
    from anywhere in the corridor (both floors) in any direction that keep between the floor
    and the lintels; a batch with one ray outside is not taken."""
    world = preset("paper001_corridor")
    with Simulation(world, robot_profile("kobuki"), (3.0, 0.925, 0.0), seed=0, with_plates=False) as sim:
        rays = sim.world.ray_world
        rng = np.random.default_rng(5)
        n = 3000
        for floor in world.floors:
            z0 = world.floor_z(floor)
            assert {0.0, 2.05, 2.1, 2.6} <= set(np.round(rays.planes - z0, 9).tolist())  # floor, lintels, tops
            origins = np.column_stack([rng.uniform(-2, 56, n), rng.uniform(-3, 5, n), z0 + rng.uniform(0.05, 1.95, n)])
            a = rng.uniform(-np.pi, np.pi, n)
            ends = origins + np.column_stack([9.0 * np.cos(a), 9.0 * np.sin(a), rng.uniform(-0.004, 0.004, n)])
            ours = rays.fractions(origins, ends)
            theirs = _their_fractions(sim, origins, ends)
            hit = np.array(theirs) < 1.0
            assert 0.2 * n < hit.sum() < 0.95 * n  # both kinds compared
            assert ours.tolist() == theirs
            assert rays.ranges(origins, ends, 9.0).tolist() == np.where(hit, np.array(theirs) * 9.0, np.inf).tolist()
            for i, z in ((7, z0 - 1e-9), (8, z0 + 2.05), (9, z0 + 2.3)):  # below the floor, onto a lintel, past one
                spanning = ends.copy()
                spanning[i, 2] = z
                assert rays.fractions(origins, spanning) is None
                assert rays.ranges(origins, spanning, 9.0) is None
            bad = origins.copy()
            bad[3, 0] = np.nan  # a broken pose: pybullet's cast decides
            assert rays.fractions(bad, ends) is None


def test_ray_world_on_rays_that_graze_corners_run_along_faces_and_start_on_them():
    """Where a grid of our own could part from Bullet's BVH: rays aimed at every box corner of
    the corridor and passing it 1e-9 to 1 mm to either side (inside Bullet's edge tolerance and
    past it), rays along a face's plane, rays that start or end on a face, and very short
    and axis-parallel rays."""
    world = preset("paper001_corridor")
    with Simulation(world, robot_profile("kobuki"), (3.0, 0.925, 0.0), seed=0, with_plates=False) as sim:
        rays = sim.world.ray_world
        z = world.floor_z(sim.floor) + 0.3
        corners = np.array([c for b in sim.world.floors[sim.floor].boxes if b.kind != "slab" for c in b.corners_xy()])
        rng = np.random.default_rng(3)
        corners = corners[rng.choice(len(corners), min(len(corners), 400), replace=False)]
        origins, ends = [], []
        for cx, cy in corners:
            a = rng.uniform(-np.pi, np.pi)
            d = np.array([np.cos(a), np.sin(a)])
            side = np.array([-d[1], d[0]])
            for offset in (0.0, 1e-9, -1e-9, 1e-6, -1e-6, 1e-4, -1e-4, 3e-4, -3e-4, 1e-3, -1e-3):
                target = np.array([cx, cy]) + side * offset
                start = target - d * rng.uniform(0.2, 4.0)
                origins.append((*start, z))
                ends.append((*(start + d * 8.0), z))
        for b in sim.world.floors[sim.floor].boxes[:80]:  # along a face, from on a face, ending on one
            (x0, y0), (x1, y1) = b.corners_xy()[:2]
            origins += [(x0, y0, z), (x0 - (x1 - x0), y0 - (y1 - y0), z), ((x0 + x1) / 2, (y0 + y1) / 2, z)]
            ends += [(x1 + (x1 - x0), y1 + (y1 - y0), z), (x0, y0, z), ((x0 + x1) / 2 + 0.7, (y0 + y1) / 2 + 0.4, z)]
        for x, y in rng.uniform((-1, -2), (50, 4), (200, 2)):  # short, and parallel to the axes
            for dx, dy in ((1e-7, 0.0), (0.0, 3.0), (-3.0, 0.0), (0.0, -1e-5)):
                origins.append((x, y, z))
                ends.append((x + dx, y + dy, z))
        origins, ends = np.array(origins), np.array(ends)
        ours = rays.fractions(origins, ends)
        theirs = _their_fractions(sim, origins, ends)
        assert 0.2 * len(theirs) < sum(f < 1.0 for f in theirs) < 0.95 * len(theirs)
        assert ours.tolist() == theirs


def test_a_scan_that_spans_a_plane_is_cast_in_the_world(monkeypatch):
    """The lidar casts a batch the ray world does not take (here: all of them) in the world's
    client, pybullet's own cast, with the same ranges."""
    from twin import wall_rays

    with Simulation(preset("paper001_corridor"), robot_profile("kobuki"), (3.0, 0.925, 0.2), seed=2,
                    with_plates=False) as sim:
        for _ in range(12):
            sim.step(0.3, 0.2)
        lidar = sim.lidar
        taken = lidar._cast_scan()
        monkeypatch.setattr(wall_rays.WallRays, "_slab", lambda self, origins, ends: None)
        assert lidar._cast_scan().tobytes() == taken.tobytes()


def _scan_without_ray_world(monkeypatch, breaks):
    """A scan from a world whose ray world `breaks` (a monkeypatch), its warnings, and the same
    scan cast with the ray world working."""
    from twin import world_builder

    def scan_after_a_drive(sim):
        with sim:
            for _ in range(40):
                sim.step(0.4, 0.2)
            return sim.world.ray_world, sim.lidar._cast_scan()

    ray_world, expected = scan_after_a_drive(
        Simulation(preset("paper000_lab"), robot_profile("kobuki"), (1.0, 1.0, 0.0), with_plates=False))
    assert ray_world is not None
    monkeypatch.setattr(world_builder, "_RAY_WORLD_WARNED", False)
    with monkeypatch.context() as m:
        breaks(m)
        with pytest.warns(RuntimeWarning, match="rayTestBatch, not the faster ray world") as caught:
            sim = Simulation(preset("paper000_lab"), robot_profile("kobuki"), (1.0, 1.0, 0.0), with_plates=False)
    ray_world, scan = scan_after_a_drive(sim)
    assert ray_world is None
    assert np.isfinite(scan).sum() > 100
    return scan, expected, caught


def test_a_ray_world_that_casts_differently_is_dropped_for_pybullet_s_cast(monkeypatch):
    """world_builder checks the ray world against pybullet's cast: a caster that casts wrongly
    (here: every fraction nudged) is not used; the lidar casts through pybullet.rayTestBatch,
    with a warning giving the reason, never a silently wrong lidar."""
    from twin import wall_rays

    real = wall_rays.WallRays.fractions

    def nudged(self, origins, ends):
        out = real(self, origins, ends)
        return None if out is None else np.nextafter(out, 2.0)

    scan, expected, caught = _scan_without_ray_world(
        monkeypatch, lambda m: m.setattr(wall_rays.WallRays, "fractions", nudged))
    assert "hit differently from pybullet.rayTestBatch" in str(caught[0].message)
    assert scan.tobytes() == expected.tobytes()


def test_boxes_the_ray_world_refuses_are_cast_through_rayTestBatch(monkeypatch):
    """Triangles the ray world does not take (here: it refuses all) still give the same scans,
    through pybullet.rayTestBatch, with the reason in a warning."""
    from twin import wall_rays

    def refuse(self, vertices, indices, horizontal):
        raise wall_rays.WallRaysError("a triangle not flagged horizontal is not vertical")

    scan, expected, caught = _scan_without_ray_world(
        monkeypatch, lambda m: m.setattr(wall_rays.WallRays, "add_boxes", refuse))
    assert "is not vertical" in str(caught[0].message)
    assert scan.tobytes() == expected.tobytes()


def _old_rotation_matrices(q):
    x, y, z, w = q[:, 0], q[:, 1], q[:, 2], q[:, 3]
    m = np.empty((len(q), 3, 3))
    m[:, 0, 0], m[:, 0, 1], m[:, 0, 2] = 1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)
    m[:, 1, 0], m[:, 1, 1], m[:, 1, 2] = 2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)
    m[:, 2, 0], m[:, 2, 1], m[:, 2, 2] = 2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)
    return m


def _old_cast_beams(lidar, beams, track=None):
    """SimulatedLidar._cast_beams before the trims (clip, einsum, unwrap, per-entry matrices)."""
    from twin.lidar import RAY_EXTRA
    track = lidar._track if track is None else track
    times = np.array([t for t, _ in track])
    positions = np.array([pose[0] for _, pose in track])
    rotations = _old_rotation_matrices(np.array([pose[1] for _, pose in track]))
    yaws = np.unwrap(np.arctan2(rotations[:, 1, 0], rotations[:, 0, 0]))
    beam_t = lidar.beam_time(beams)
    origins = np.stack([np.interp(beam_t, times, positions[:, k]) for k in range(3)], axis=1)
    nearest = np.clip(np.searchsorted(times, beam_t), 0, len(times) - 1)
    dirs = np.einsum("bij,bj->bi", rotations[nearest], lidar._local_dirs.T[beams])
    back = np.interp(beam_t, times, yaws) - yaws[nearest]
    c, s = np.cos(back), np.sin(back)
    dirs[:, 0], dirs[:, 1] = c * dirs[:, 0] - s * dirs[:, 1], s * dirs[:, 0] + c * dirs[:, 1]
    length = lidar.spec.range_max + RAY_EXTRA
    return origins, origins + dirs * length


def test_beam_rays_are_the_old_computation_s(monkeypatch):
    """Every scan's ray origins and ends of a drive with turns, a spin past +-pi and a kidnap,
    bit for bit against the code before the trims."""
    from twin import wall_rays

    cast = []
    real = wall_rays.WallRays.ranges

    def spy(self, origins, ends, length):
        cast.append((origins.tobytes(), ends.tobytes()))
        return real(self, origins, ends, length)

    monkeypatch.setattr(wall_rays.WallRays, "ranges", spy)
    old = []
    with Simulation(preset("paper001_corridor"), robot_profile("kobuki"), (3.0, 0.925, 3.1), seed=4,
                    with_plates=False) as sim:
        real_cast = sim.lidar._cast_beams

        def both(beams, track=None):
            o, e = _old_cast_beams(sim.lidar, np.arange(sim.lidar.spec.beam_count) if beams is None else beams, track)
            old.append((o.tobytes(), e.tobytes()))
            return real_cast(beams, track)

        sim.lidar._cast_beams = both
        for i in range(700):
            if i == 400:
                sim.kidnap(12.0, 0.925, -3.1)
            sim.step(*((0.0, 2.5) if i < 150 else _commands(i - 150)))
    assert len(cast) >= 60 and cast == old


def test_beam_subsets_rays_are_the_old_computation_s():
    """A moving world casts each step's beams on the step's two poses: every subset's rays (and
    the whole scan's, on a track past its last pose) bit for bit against the code before the trims."""
    with Simulation(preset("paper001_corridor"), robot_profile("kobuki"), (3.0, 0.925, 0.4), seed=6,
                    with_plates=False) as sim:
        lidar = sim.lidar
        cast = []

        class Spy:  # the static ray cast, recording the rays it is given
            def ranges(self, origins, ends, length):
                cast.append((origins.tobytes(), ends.tobytes()))
                return np.full(len(origins), np.inf)

        lidar.static_rays = Spy()
        compared = 0
        for i in range(120):
            sim.step(0.5, 0.9 if i > 40 else 0.0)
            if i % 7 == 3:
                n = lidar.spec.beam_count
                for beams, track in ((np.arange(0, 80), lidar._track[-2:]), (np.arange(415, 500), lidar._track[-2:]),
                                     (np.arange(n - 3, n), None), (np.array([700, 3, 400]), None), (None, None)):
                    cast.clear()
                    lidar._cast_beams(beams, track)
                    o, e = _old_cast_beams(lidar, np.arange(n) if beams is None else beams, track)
                    assert cast == [(o.tobytes(), e.tobytes())]
                    compared += 1
        assert compared >= 80


def _old_finish_scan(lidar, true):
    """SimulatedLidar._finish_scan before the trims (np.where chains, the keyword constructors)."""
    from stack.msgs import Header, LaserScan, Time
    s = lidar.spec
    n = s.beam_count
    finite = np.isfinite(true)
    sigma = s.noise_sigma(np.where(finite, true, 0.0)) * lidar.noise_scale
    noise = lidar.rng.normal(0.0, 1.0, n) * sigma
    ranges = np.where(finite, true + lidar.bias + noise, np.inf)
    if s.dropout_prob > 0:
        ranges = np.where(lidar.rng.random(n) < s.dropout_prob, np.inf, ranges)
    ranges = np.where(ranges > s.range_max, np.inf, ranges)
    ranges = np.where(ranges < s.range_min, -np.inf, ranges)
    intensities = np.where(np.isfinite(ranges), s.intensity, 0.0).astype(np.float32)
    scalars = {name: float(np.float32(getattr(s, name))) for name in (
        "angle_min", "angle_max", "angle_increment", "time_increment", "scan_time", "range_min", "range_max")}
    return LaserScan(header=Header(stamp=Time.from_seconds(lidar._scan_start), frame_id=s.frame_id),
                     ranges=ranges.astype(np.float32), intensities=intensities, **scalars)


@pytest.mark.parametrize("robot, overrides, noise_scale", [
    ("kobuki", {}, 1.0), ("kobuki", {"dropout_prob": 0.2}, 1.0), ("kobuki", {"noise_scale": 2.5}, 4.0),
    ("kara", {}, 1.0), ("kara", {"dropout_prob": 0.05, "range_max": 6.0}, 0.5)])
def test_scans_noise_and_message_are_the_old_computation_s(robot, overrides, noise_scale):
    """The scan's noise, bias, dropout, range limits, intensities and message against the code
    before the trims, from the same noise stream, on true ranges near, far, past range_max,
    below range_min, zero and without return; the stream left where the old code left it."""
    import copy
    from twin.lidar import SimulatedLidar
    from twin.robots import with_lidar
    profile = with_lidar(robot_profile(robot), **overrides)
    spec = profile.lidar
    lidar = SimulatedLidar(0, spec, np.random.default_rng(21), first_scan_at=0.37)
    assert (lidar.bias != 0.0) == (spec.systematic_error > 0)
    lidar.noise_scale = noise_scale
    rng = np.random.default_rng(9)
    n = spec.beam_count
    for _ in range(12):
        true = rng.uniform(0.0, spec.range_max + 0.05, n)
        true[rng.random(n) < 0.3] = np.inf
        true[:6] = [0.0, spec.range_min, spec.noise_near_limit, spec.range_max, spec.range_max + 0.05, np.inf]
        true[6:20] = rng.uniform(0.0, spec.range_min, 14)
        state = copy.deepcopy(lidar.rng.bit_generator.state)
        new = lidar._finish_scan(true.copy())
        after = lidar.rng.bit_generator.state
        lidar.rng.bit_generator.state = state
        old = _old_finish_scan(lidar, true.copy())
        assert lidar.rng.bit_generator.state == after
        assert _fields(new) == _fields(old) and repr(new) == repr(old)
        assert np.isinf(new.ranges).any() and (new.ranges == -np.inf).any() and np.isfinite(new.ranges).sum() > n / 3
        lidar._scan_start += spec.scan_time


def _old_wheel_speeds(controller, v_cmd, w_cmd, dt):
    """DiffDriveController.wheel_speeds before the trims (the builtins min and max)."""
    d = controller.drive
    v_cmd = min(max(v_cmd, -d.max_linear), d.max_linear)
    w_cmd = min(max(w_cmd, -d.max_angular), d.max_angular)
    controller.v += min(max(v_cmd - controller.v, -d.max_linear_accel * dt), d.max_linear_accel * dt)
    controller.w += min(max(w_cmd - controller.w, -d.max_angular_accel * dt), d.max_angular_accel * dt)
    half_track = controller.nominal.wheel_separation / 2.0
    r = controller.nominal.wheel_radius
    return (controller.v - controller.w * half_track) / r, (controller.v + controller.w * half_track) / r


def test_wheel_speeds_are_the_min_max_clamps():
    """The smoother's clamps as conditionals against min(max(...)) on commands inside, at and past
    the limits, signed zeros, infinities and NaN: the same floats step after step."""
    import dataclasses
    from twin.drive import DiffDriveController
    from twin.robots import nominal_geometry
    profile = robot_profile("kobuki")
    d = profile.drive
    new = DiffDriveController(d, nominal_geometry(profile.urdf))
    old = dataclasses.replace(new)
    rng = np.random.default_rng(4)
    special = [0.0, -0.0, d.max_linear, -d.max_linear, d.max_angular, -d.max_angular, math.inf, -math.inf]
    commands = [(a, b) for a in special for b in special]
    commands += [tuple(row) for row in rng.normal(0, 1.5, (3000, 2)).tolist()]
    commands[-500:-490] = [(math.nan, 0.1)] + [(0.3, 0.2)] * 9
    dts = [0.01, 0.0, 1e-9, 10.0]
    for i, (v, w) in enumerate(commands):
        if i == len(commands) - 490:  # NaN taken as the builtins take it; restart both from rest
            assert math.isnan(new.v) and math.isnan(old.v)
            new.stop()
            old.stop()
        dt = dts[i % 4]
        got, expected = new.wheel_speeds(v, w, dt), _old_wheel_speeds(old, v, w, dt)
        assert repr(got) == repr(expected) and repr((new.v, new.w)) == repr((old.v, old.w))
    assert new.v != 0.0


def test_trimmed_array_helpers_are_numpy_s_bit_for_bit():
    from twin.lidar import _COLUMNS_01, _beam_poses, _rotation_matrix, _unwrap

    rng = np.random.default_rng(8)
    q = rng.normal(size=(5000, 4))
    q /= np.linalg.norm(q, axis=1)[:, None]
    q[:50, :2] = 0.0  # yaw-only quaternions, as on a flat floor
    q[50:100, :2] = -0.0
    assert np.array([_rotation_matrix(tuple(row)) for row in q.tolist()]).reshape(-1, 3, 3).tobytes() == \
        _old_rotation_matrices(q).tobytes()
    r = _old_rotation_matrices(q)
    v = np.column_stack([rng.normal(size=(5000, 2)), np.zeros(5000)])
    v[:20] = [0.0, -0.0, 0.0]
    v[20:40, 2] = -0.0
    which = rng.integers(0, len(r), 3000)
    columns = np.array([_COLUMNS_01(_rotation_matrix(tuple(row))) for row in q.tolist()]).T
    assert columns.tobytes() == _old_rotation_matrices(q)[:, :, :2].transpose(2, 1, 0).reshape(6, -1).tobytes()
    v[:, 2] = 0.0  # a beam's local direction (x, y, 0)
    # the compiled beam poses: rotations of the steps at the beams' moments (here each beam at a
    # step's own time, so the step is that one), against einsum; origins and back against np.interp
    times = np.arange(len(r), dtype=float) * 0.01
    positions = rng.normal(size=(3, len(r)))
    yaws = np.cumsum(rng.normal(0, 0.05, len(r)))
    beam_t = times[which]
    origins, dirs, back = np.empty((len(which), 3)), np.empty((3, len(which))), np.empty(len(which))
    _beam_poses(beam_t, times, positions, yaws, columns, v[:3000, :2].T.copy(), origins, dirs, back)
    assert dirs.T.tobytes() == np.einsum("bij,bj->bi", r[which], v[:3000]).tobytes()
    assert back.tobytes() == (np.interp(beam_t, times, yaws) - yaws[which]).tobytes()
    k = 12  # a scan's track, and beam moments between, on and past its steps, unsorted
    t = np.sort(rng.uniform(0.0, 0.1, k))
    x = np.concatenate([rng.uniform(-0.01, 0.11, 500), t, [t[0], t[-1], np.nextafter(t[-1], 1.0)]])
    rng.shuffle(x)
    near = np.minimum(np.searchsorted(t, x), k - 1)
    origins, dirs, back = np.empty((len(x), 3)), np.empty((3, len(x))), np.empty(len(x))
    _beam_poses(x, t, positions[:, :k], yaws[:k], columns[:, :k], v[:len(x), :2].T.copy(), origins, dirs, back)
    assert origins.tobytes() == np.stack([np.interp(x, t, positions[i, :k]) for i in range(3)], axis=1).tobytes()
    assert back.tobytes() == (np.interp(x, t, yaws[:k]) - yaws[:k][near]).tobytes()
    for spread in (0.01, 1.0, 4.0):  # 4.0: steps past pi, np.unwrap's own path
        a = np.concatenate([[-0.0], np.cumsum(rng.normal(0, spread, 30))])
        a[5] = -0.0
        assert _unwrap(a).tobytes() == np.unwrap(a).tobytes()


def _old_odometry_message(odometry, stamp, v, w):
    """DiffDriveOdometry._message before the trims: the keyword constructors of stack/msgs.py."""
    from stack.msgs import (Header, Odometry, Point, Pose, PoseWithCovariance, Quaternion, Time, Twist,
                            TwistWithCovariance, Vector3)
    ns = int(round(stamp * 1e9))
    cov = odometry._covariance
    wrapped = math.atan2(math.sin(odometry.yaw), math.cos(odometry.yaw))
    return Odometry(
        header=Header(stamp=Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000), frame_id=odometry.frame_id),
        child_frame_id=odometry.child_frame_id,
        pose=PoseWithCovariance(Pose(Point(odometry.x, odometry.y, 0.0),
                                     Quaternion(0.0, 0.0, math.sin(wrapped / 2.0), math.cos(wrapped / 2.0))), cov),
        twist=TwistWithCovariance(Twist(Vector3(v, 0.0, 0.0), Vector3(0.0, 0.0, w)), cov.copy()),
    )


def _fields(obj):
    """Every field of a message, recursively, with its type (arrays as dtype and bytes)."""
    import dataclasses
    if dataclasses.is_dataclass(obj):
        return (type(obj), tuple((f.name, _fields(getattr(obj, f.name))) for f in dataclasses.fields(obj)))
    if isinstance(obj, np.ndarray):
        return (np.ndarray, obj.dtype.str, obj.shape, obj.tobytes())
    return (type(obj), repr(obj))


def test_odometry_messages_are_the_keyword_constructors_objects():
    """The odometry's messages through stack.msgs.positional against the keyword constructors:
    the same types, fields, values (bit for bit), equality, hash of the frozen parts and repr;
    and frozen still."""
    import dataclasses
    from twin.odometry import Calibration, DiffDriveOdometry
    from twin.robots import nominal_geometry

    profile = robot_profile("kobuki")
    odometry = DiffDriveOdometry(profile.odometry, nominal_geometry(profile.urdf), Calibration(),
                                 child_frame_id=profile.base_frame)
    rng = np.random.default_rng(12)
    cases = [(0.0, 0.0, 0.0, 0.0, 0.0), (-0.0, -0.0, -0.0, -0.0, -0.0), (1e-9, 3.0, -2.0, math.pi, 0.3),
             (123.456789, 1e300, -1e-300, -math.pi, float("inf"))]
    cases += [tuple(row) for row in rng.normal(0, 50, (300, 5)).tolist()]
    cases[-1] = (1.0, float("nan"), 0.0, 0.0, 0.0)
    for stamp, x, y, yaw, v in cases:
        odometry.x, odometry.y, odometry.yaw = x, y, yaw
        stamp = abs(stamp)
        new, old = odometry._message(stamp, v, -v), _old_odometry_message(odometry, stamp, v, -v)
        assert _fields(new) == _fields(old)
        assert repr(new) == repr(old)
        assert new.header == old.header and new.pose.pose == old.pose.pose and new.twist.twist == old.twist.twist
        if not math.isnan(x):
            assert hash(new.pose.pose) == hash(old.pose.pose) and hash(new.header) == hash(old.header)
        assert new.pose.covariance is odometry._covariance  # shared as before
        assert new.twist.covariance is not new.pose.covariance  # its own copy as before
    with pytest.raises(dataclasses.FrozenInstanceError):
        new.header.stamp.sec = 3


def test_positional_constructors_make_what_the_dataclass_makes():
    import dataclasses
    from stack import msgs

    for cls in (msgs.Time, msgs.Header, msgs.Point, msgs.Quaternion, msgs.Vector3, msgs.Pose, msgs.Twist,
                msgs.PoseWithCovariance, msgs.TwistWithCovariance, msgs.Odometry, msgs.LaserScan, msgs.Image,
                msgs.CameraInfo):  # CameraInfo: fields d, k, r, p
        values = [f.name + "!" for f in dataclasses.fields(cls)]
        made, expected = msgs.positional(cls)(*values), cls(*values)
        assert type(made) is cls and vars(made) == vars(expected) and list(vars(made)) == list(vars(expected))
        assert made == expected and repr(made) == repr(expected) and hash(made) == hash(expected)
        with pytest.raises(dataclasses.FrozenInstanceError):
            setattr(made, dataclasses.fields(cls)[0].name, 0)
        with pytest.raises(TypeError):
            msgs.positional(cls)(*values[:-1])  # every field, no defaults
    for t in (0.0, 1e-9, 0.5, 1.999999999, 12345.678901234, 2.0 ** 40 + 0.1):
        ns = int(round(t * 1e9))
        assert _fields(msgs.Time.from_seconds(t)) == _fields(msgs.Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000))
    for x, y, yaw in ((0.0, -0.0, -0.0), (1.5, -2.5, 3.0), (1e-300, 1e300, -math.pi)):
        assert _fields(msgs.Pose.from_xyyaw(x, y, yaw)) == _fields(
            msgs.Pose(msgs.Point(x, y, 0.0), msgs.Quaternion(0.0, 0.0, math.sin(yaw / 2.0), math.cos(yaw / 2.0))))
