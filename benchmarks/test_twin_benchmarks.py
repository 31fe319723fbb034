"""How fast the twin is: scans, physics steps, simulation steps, camera frames, `twin demo`.

Run with `pytest benchmarks --benchmark-only` (tox -e bench). The default suite skips these
(`--benchmark-skip` in pyproject's addopts, and `testpaths` does not include benchmarks/).

Each measured item sits in a pytest-benchmark group with a BASELINE measured in the same
run: the bare PyBullet call that is the engine's floor for that kind of work, in a world
with next to nothing in it. The ratio item / baseline is what to compare between runs and
machines; absolute times on a shared, noisy machine move by tens of percent. The table at
the end of the run (benchmarks/conftest.py) lists median, baseline median, ratio and the
issue's goal for each item.

Goals are REPORTED, not asserted. What IS asserted: every measured thing produced valid
output (a scan with finite ranges in its range limits, an image with structure and the
doorplate in it, a robot that actually drove, a demo that reached its goal), so a
benchmark can never silently time a broken path.
"""

from __future__ import annotations

import dataclasses
import math
import statistics

import numpy as np
import pybullet as p
import pytest

from harness.demo import DEMO_GOAL_X, DEMO_SPEED, DEMO_START, run_demo
from twin.lidar import RAY_EXTRA, SimulatedLidar
from twin.presets import preset
from twin.robots import robot_profile
from twin.camera import SimulatedCamera
from twin.sim import DEFAULT_PHYSICS_HZ, GRAVITY, Simulation

# --- goals (source: the twin's performance issue, as quoted in the benchmark brief) ------
SCAN_GOAL_S = 2e-3  # "a scan in at most 2 ms" (one full lidar scan, any robot)
DEMO_RTF_GOAL = 50.0  # "the demo at least 50 x real time with the camera off" (judged normalised: docs/timing.md)
# Not from the issue, derived from the demo goal: 50 x real time at 100 Hz physics leaves
# 10 ms / 50 = 200 us of wall time per simulated step, sensors included.
SIM_STEP_DERIVED_GOAL_S = (1.0 / DEFAULT_PHYSICS_HZ) / DEMO_RTF_GOAL

# --- scenes ---------------------------------------------------------------------------
CORRIDOR, LAB = "paper001_corridor", "paper000_lab"
KOBUKI_START = DEMO_START  # corridor centre line, 1 m from the west end, heading +x
KOBUKI_V = 0.5  # m/s; 1000 steps cover ~5 m of the 53 m corridor
# paper000_lab: in the lab, heading east on y = 6 between the desk block (y <= 4.3) and the
# bench (y >= 7.8); ~8 m of free floor before the lab/office wall at x = 9.5.
KARA_START = (1.0, 6.0, 0.0)
KARA_V = 0.4
DOOR_VIEW = (3.0, 0.925, math.pi / 2)  # facing the door of room 501 (plate at x = 3.0 on the y = 2.0 leaf)
DOOR_TEXT = "501"

# --- baselines ------------------------------------------------------------------------
BASELINE_BOX_HALF = (0.1, 6.0, 1.5)  # one wall-like box ...
BASELINE_BOX_POS = (2.0, 0.0, 1.5)  # ... 1.9 m ahead of the rays' origin: ~40 % of 800 rays hit
BASELINE_RAY_Z = 0.25
BASELINE_SPHERE_R = 0.1
# The demo's baseline simulates about as long as the demo does: the nominal drive time.
DEMO_BASELINE_STEPS = int(round((DEMO_GOAL_X - DEMO_START[0]) / DEMO_SPEED * DEFAULT_PHYSICS_HZ))

# Steps per timed round of Simulation.step: one whole sensor cycle, so every round holds
# the same mix of scans and odometry and the median is the amortised per-step cost.
# Kobuki: a 10 Hz scan every 10 steps, 50 Hz odometry every 2nd -> 10 steps.
# KARA: 37.5 Hz scans (15 in 40 steps), 20 Hz odometry every 5th -> 40 steps.
SENSOR_CYCLE = {"kobuki": 10, "kara": 40}


# --- helpers --------------------------------------------------------------------------

@pytest.fixture
def sims():
    """Factory for Simulations that are closed after the test."""
    made = []

    def make(world: str, robot: str, start, *, camera_resolution=None) -> Simulation:
        profile = robot_profile(robot)
        if camera_resolution is not None:
            profile = dataclasses.replace(profile, camera=profile.camera.at_resolution(*camera_resolution))
        sim = Simulation(preset(world), profile, start)
        made.append(sim)
        return sim

    yield make
    for sim in made:
        sim.close()


@pytest.fixture
def bare_world():
    """An empty PyBullet world (DIRECT), with the twin's step settings."""
    c = p.connect(p.DIRECT)
    p.setPhysicsEngineParameter(fixedTimeStep=1.0 / DEFAULT_PHYSICS_HZ, deterministicOverlappingPairs=1,
                                physicsClientId=c)
    p.setGravity(0, 0, -GRAVITY, physicsClientId=c)
    yield c
    p.disconnect(c)


def add_box(c: int, *, visual: bool = False) -> int:
    col = p.createCollisionShape(p.GEOM_BOX, halfExtents=BASELINE_BOX_HALF, physicsClientId=c)
    vis = p.createVisualShape(p.GEOM_BOX, halfExtents=BASELINE_BOX_HALF, rgbaColor=(0.85, 0.85, 0.82, 1),
                              physicsClientId=c) if visual else -1
    return p.createMultiBody(0.0, col, vis, BASELINE_BOX_POS, physicsClientId=c)


def add_resting_sphere(c: int) -> int:
    plane = p.createCollisionShape(p.GEOM_PLANE, physicsClientId=c)
    p.createMultiBody(0.0, plane, -1, physicsClientId=c)
    ball = p.createCollisionShape(p.GEOM_SPHERE, radius=BASELINE_SPHERE_R, physicsClientId=c)
    body = p.createMultiBody(1.0, ball, -1, (0, 0, BASELINE_SPHERE_R), physicsClientId=c)
    for _ in range(50):  # let it settle into its one contact
        p.stepSimulation(physicsClientId=c)
    return body


def check_sphere_resting(c: int, body: int) -> None:
    z = p.getBasePositionAndOrientation(body, physicsClientId=c)[0][2]
    assert abs(z - BASELINE_SPHERE_R) < 0.01, f"baseline sphere is not resting on the plane (z = {z})"
    assert p.getContactPoints(physicsClientId=c), "baseline sphere has no contact"


def capture_scan_track(sim: Simulation, v: float, settle_steps: int = 100) -> dict:
    """Drive, then freeze the lidar at the moment its next scan is cast.

    The lidar's track (the laser pose at each physics step of the scan) and the scan's
    start time are copied as `advance` hands them to `_cast_scan`, then put back on the
    lidar, so `_cast_scan()` + `_finish_scan()` can be repeated on exactly what the
    simulation had built for that scan.
    """
    for _ in range(settle_steps):
        sim.step(v, 0.0)
    lidar = sim.lidar
    seen: dict = {}
    real_cast = lidar._cast_scan

    def spy():
        seen.setdefault("track", list(lidar._track))
        seen.setdefault("scan_start", lidar._scan_start)
        return real_cast()

    lidar._cast_scan = spy
    try:
        for _ in range(1000):
            sim.step(v, 0.0)
            if seen:
                break
    finally:
        del lidar._cast_scan
    assert seen, "no scan was cast while driving"
    lidar._track = seen["track"]
    lidar._scan_start = seen["scan_start"]
    return seen


def check_scan(scan, spec, min_finite: float) -> int:
    r = np.asarray(scan.ranges, dtype=float)
    assert r.shape == (spec.beam_count,), f"scan has {r.shape} ranges, not {spec.beam_count}"
    finite = np.isfinite(r)
    assert finite.mean() >= min_finite, f"only {finite.sum()} of {r.size} beams returned a range"
    assert np.all((r[finite] >= spec.range_min) & (r[finite] <= spec.range_max)), "range outside limits"
    assert np.ptp(r[finite]) > 0.1, "every beam measured the same range"
    return int(finite.sum())


def check_door_image(image, width: int, height: int) -> int:
    """The frame has structure, and the doorplate's black ink straight ahead in it."""
    rgb = image.data
    assert rgb.shape == (height, width, 3) and rgb.dtype == np.uint8
    grey = rgb.mean(axis=2)
    b = 16  # 16 x 16 block means average the pixel noise away
    blocks = grey[:height // b * b, :width // b * b].reshape(height // b, b, width // b, b).mean(axis=(1, 3))
    assert np.ptp(blocks) > 40, "image is (nearly) one colour"
    ink = rgb.max(axis=2) < 40  # the plate's text and border; door, walls and floor are lighter
    assert ink.sum() > 5e-4 * width * height, f"no doorplate text in view ({ink.sum()} ink pixels)"
    cols = np.nonzero(ink)[1]
    assert abs(cols.mean() - width / 2) < 0.1 * width, "the doorplate is not straight ahead"
    return int(ink.sum())


def pedantic_calls(rounds: int, iterations: int, warmup_rounds: int) -> int:
    """How often benchmark.pedantic calls its target: pytest-benchmark makes one extra,
    untimed call for the return value when iterations > 1."""
    return (rounds + warmup_rounds) * iterations + (1 if iterations > 1 else 0)


def check_drove(sim: Simulation, x0: float, y0: float, expected: float) -> float:
    pose = sim.true_pose()
    moved = math.hypot(pose.x - x0, pose.y - y0)
    assert 0.8 * expected < moved < 1.2 * expected, f"robot moved {moved:.2f} m, expected ~{expected:.2f} m"
    z = sim.robot.planar_pose()[3]
    assert abs(z - sim.world_spec.floor_z(sim.floor)) < 0.02, f"robot left the floor (z = {z})"
    return moved


# --- one full lidar scan --------------------------------------------------------------
#
# What is timed: `_cast_scan()` + `_finish_scan()` on a track captured from a real drive.
# That is all the work of one scan: pose interpolation for every beam, the one
# rayTestBatch, unpacking the hits, noise, and building the LaserScan. `advance` does only
# a list append per physics step besides calling these two, so timing `advance` over the
# steps of a scan would add nothing but physics (which must be excluded) or a replay
# harness. Physics is excluded because the track is frozen: no step is taken while timing.

def _bare_ray_baseline(benchmark, record, c, spec, label):
    lidar = SimulatedLidar(c, spec, np.random.default_rng(0))  # only for its beam directions
    length = spec.range_max + RAY_EXTRA
    origins = np.tile((0.0, 0.0, BASELINE_RAY_Z), (spec.beam_count, 1))
    ends = origins + lidar._local_dirs.T * length  # _local_dirs: rows x, y, z
    hits = benchmark(p.rayTestBatch, origins, ends, numThreads=1, physicsClientId=c)
    n_hit = sum(h[0] >= 0 for h in hits)
    assert len(hits) == spec.beam_count and n_hit > 0, "baseline rays hit nothing"
    benchmark.extra_info.update(beams=spec.beam_count, hits=int(n_hit), ray_length_m=length)
    record(label, baseline=True)


@pytest.mark.benchmark(group="scan-rplidar-800")
def test_baseline_ray_batch_800(benchmark, record, bare_world):
    """Baseline: a bare rayTestBatch of the RPLIDAR's 800 rays (same directions, same
    12.05 m length, one thread) against one box in an empty world. It is the engine's floor
    for a batch of that size; the ratio shows what the corridor's mesh and the twin's
    Python (interpolation, unpacking, noise) add on top of it."""
    add_box(bare_world)
    _bare_ray_baseline(benchmark, record, bare_world, robot_profile("kobuki").lidar,
                       "bare rayTestBatch 800 rays vs 1 box")


@pytest.mark.benchmark(group="scan-rplidar-800")
def test_scan_kobuki_rplidar(benchmark, record, sims):
    """One full RPLIDAR scan (800 beams) of the Kobuki driving at 0.5 m/s in
    paper001_corridor: `_cast_scan` + `_finish_scan` on the lidar's real track (physics
    excluded; see the section comment)."""
    sim = sims(CORRIDOR, "kobuki", KOBUKI_START)
    seen = capture_scan_track(sim, KOBUKI_V)
    lidar = sim.lidar
    scan = benchmark(lambda: lidar._finish_scan(lidar._cast_scan()))
    finite = check_scan(scan, lidar.spec, min_finite=0.5)
    benchmark.extra_info.update(beams=lidar.spec.beam_count, finite_beams=finite,
                                track_steps=len(seen["track"]))
    record("scan: Kobuki RPLIDAR 800 beams, corridor", goal="<= 2 ms (issue)",
           check=lambda median, _: median <= SCAN_GOAL_S)


@pytest.mark.benchmark(group="scan-sick-361")
def test_baseline_ray_batch_361(benchmark, record, bare_world):
    """Baseline: a bare rayTestBatch of the SICK's 361 rays (same directions, same 4.05 m
    length, one thread) against one box in an empty world: the engine's floor for a batch
    of that size."""
    add_box(bare_world)
    _bare_ray_baseline(benchmark, record, bare_world, robot_profile("kara").lidar,
                       "bare rayTestBatch 361 rays vs 1 box")


@pytest.mark.benchmark(group="scan-sick-361")
def test_scan_kara_sick(benchmark, record, sims):
    """One full SICK LMS 200 scan (361 beams) of KARA driving at 0.4 m/s in paper000_lab:
    `_cast_scan` + `_finish_scan` on the lidar's real track (physics excluded)."""
    sim = sims(LAB, "kara", KARA_START)
    seen = capture_scan_track(sim, KARA_V)
    lidar = sim.lidar
    scan = benchmark(lambda: lidar._finish_scan(lidar._cast_scan()))
    finite = check_scan(scan, lidar.spec, min_finite=0.2)
    benchmark.extra_info.update(beams=lidar.spec.beam_count, finite_beams=finite,
                                track_steps=len(seen["track"]))
    record("scan: KARA SICK 361 beams, lab", goal="<= 2 ms (issue)",
           check=lambda median, _: median <= SCAN_GOAL_S)


# --- one physics step -----------------------------------------------------------------
#
# Timed: `pybullet.stepSimulation` alone, with the robot driving at cruise speed (the
# wheel motors keep their velocity targets between steps). Rounds are fixed (pedantic)
# so the robot covers a known distance and never reaches a wall; 10 steps per round keep
# the timer's resolution out of a ~70 us measurement.

PHYSICS_ROUNDS, PHYSICS_ITER = 100, 10


@pytest.mark.benchmark(group="physics-step")
def test_baseline_physics_sphere(benchmark, record, bare_world):
    """Baseline: stepSimulation of an empty world holding one sphere resting on a plane,
    with the twin's 10 ms step and deterministic pairs. A free-falling sphere would skip
    the contact solver altogether; resting, the floor includes one contact, so the ratio
    shows what the robot (a multibody with motors and sprung casters) and the building's
    compounds add to the engine's fixed cost per step."""
    ball = add_resting_sphere(bare_world)
    benchmark(p.stepSimulation, physicsClientId=bare_world)
    check_sphere_resting(bare_world, ball)
    record("stepSimulation: 1 sphere on a plane", baseline=True)


def _physics_step(benchmark, record, sim, v, label):
    for _ in range(100):  # up to cruise speed through the twin's own controller
        sim.step(v, 0.0)
    start = sim.true_pose()
    benchmark.pedantic(p.stepSimulation, kwargs={"physicsClientId": sim.client},
                       rounds=PHYSICS_ROUNDS, iterations=PHYSICS_ITER, warmup_rounds=1)
    steps = pedantic_calls(PHYSICS_ROUNDS, PHYSICS_ITER, 1)
    moved = check_drove(sim, start.x, start.y, v * steps * sim.dt)
    benchmark.extra_info.update(steps=steps, moved_m=round(moved, 3), speed_mps=v)
    record(label)


@pytest.mark.benchmark(group="physics-step")
def test_physics_step_kobuki(benchmark, record, sims):
    """One physics step of the Kobuki driving at 0.5 m/s down paper001_corridor."""
    _physics_step(benchmark, record, sims(CORRIDOR, "kobuki", KOBUKI_START), KOBUKI_V,
                  "physics step: Kobuki, corridor")


@pytest.mark.benchmark(group="physics-step")
def test_physics_step_kara(benchmark, record, sims):
    """One physics step of KARA driving at 0.4 m/s across paper000_lab."""
    _physics_step(benchmark, record, sims(LAB, "kara", KARA_START), KARA_V,
                  "physics step: KARA, lab")


# --- one full Simulation.step ---------------------------------------------------------
#
# Timed: `Simulation.step(v, 0)` (controller, physics, gyro, lidar, odometry; camera off,
# as in the demo). One round is one whole sensor cycle (SENSOR_CYCLE), so the per-step
# median is the cost amortised over the steps that cast a scan and those that do not.

SIM_STEP_ROUNDS = {"kobuki": 100, "kara": 30}


@pytest.mark.benchmark(group="sim-step")
def test_baseline_sim_step_sphere(benchmark, record, bare_world):
    """Baseline: the same engine floor as physics-step (one resting sphere, bare
    stepSimulation); the ratio is then what a whole twin step costs in engine-floor units."""
    ball = add_resting_sphere(bare_world)
    benchmark(p.stepSimulation, physicsClientId=bare_world)
    check_sphere_resting(bare_world, ball)
    record("stepSimulation: 1 sphere on a plane", baseline=True)


def _sim_step(benchmark, record, sim, robot, v, label, **goal):
    for _ in range(100):
        sim.step(v, 0.0)
    start = sim.true_pose()
    outs = []

    def one_step():
        outs.append(sim.step(v, 0.0))

    rounds, cycle = SIM_STEP_ROUNDS[robot], SENSOR_CYCLE[robot]
    benchmark.pedantic(one_step, rounds=rounds, iterations=cycle, warmup_rounds=1)
    steps = pedantic_calls(rounds, cycle, 1)
    assert len(outs) == steps
    moved = check_drove(sim, start.x, start.y, v * steps * sim.dt)
    scans = [s for o in outs for s in o.scans]
    odoms = sum(len(o.odometry) for o in outs)
    spec = sim.profile.lidar
    expected_scans = steps * sim.dt * spec.rate_hz
    assert abs(len(scans) - expected_scans) <= 1, f"{len(scans)} scans in {steps} steps, expected ~{expected_scans}"
    assert abs(odoms - steps * sim.dt * sim.profile.odometry.rate_hz) <= 1
    for scan in scans[-3:]:
        check_scan(scan, spec, min_finite=0.2)
    benchmark.extra_info.update(steps=steps, steps_per_round=cycle, scans=len(scans), odometry=odoms,
                                beams=spec.beam_count, moved_m=round(moved, 3))
    record(label, **goal)


@pytest.mark.benchmark(group="sim-step")
def test_sim_step_kobuki(benchmark, record, sims):
    """Simulation.step of the Kobuki at 0.5 m/s in paper001_corridor, sensors amortised
    (a scan every 10th step). The goal shown is derived from the demo's, not the issue's."""
    _sim_step(benchmark, record, sims(CORRIDOR, "kobuki", KOBUKI_START), "kobuki", KOBUKI_V,
              "Simulation.step: Kobuki, corridor", goal="<= 200 us (derived: 50x RT)",
              check=lambda median, _: median <= SIM_STEP_DERIVED_GOAL_S)


@pytest.mark.benchmark(group="sim-step")
def test_sim_step_kara(benchmark, record, sims):
    """Simulation.step of KARA at 0.4 m/s in paper000_lab, sensors amortised
    (15 scans and 8 odometry messages per 40 steps)."""
    _sim_step(benchmark, record, sims(LAB, "kara", KARA_START), "kara", KARA_V, "Simulation.step: KARA, lab")


# --- one camera frame -----------------------------------------------------------------
#
# Timed: `Simulation.capture_image()` (pose lookup, TinyRenderer, pixel noise, message)
# of the Kobuki standing in the corridor, facing the door of room 501.

CAMERA_ROUNDS = {(1280, 960): 5, (640, 480): 10}


def _bare_render_baseline(benchmark, record, c, width, height):
    add_box(c, visual=True)
    spec = robot_profile("kobuki").camera.at_resolution(width, height)
    projection = SimulatedCamera(c, spec, np.random.default_rng(0))._projection  # the same lens
    view = p.computeViewMatrix((0, 0, 0.2), (1, 0, 0.2), (0, 0, 1), physicsClientId=c)

    def render():
        return p.getCameraImage(width, height, viewMatrix=view, projectionMatrix=projection,
                                renderer=p.ER_TINY_RENDERER, flags=p.ER_NO_SEGMENTATION_MASK,
                                physicsClientId=c)

    out = benchmark.pedantic(render, rounds=CAMERA_ROUNDS[(width, height)], iterations=1, warmup_rounds=1)
    rgba = np.asarray(out[2], dtype=np.uint8).reshape(height, width, 4)
    assert np.ptp(rgba[:, :, :3]) > 40, "baseline render is blank"
    benchmark.extra_info.update(width=width, height=height)
    record(f"bare getCameraImage {width}x{height}, 1 box", baseline=True)


def _door_frame(benchmark, record, sims, width, height):
    sim = sims(CORRIDOR, "kobuki", DOOR_VIEW, camera_resolution=(width, height))
    for _ in range(50):  # settle on the floor after the 2 mm drop
        sim.step(0.0, 0.0)
    pose = sim.true_pose()
    assert math.hypot(pose.x - DOOR_VIEW[0], pose.y - DOOR_VIEW[1]) < 0.01
    shot = benchmark.pedantic(sim.capture_image, rounds=CAMERA_ROUNDS[(width, height)], iterations=1,
                              warmup_rounds=1)
    assert shot is not None, "camera produced no frame"
    image, info = shot
    assert (info.width, info.height) == (width, height)
    ink = check_door_image(image, width, height)
    assert (sim.floor, DOOR_TEXT) in sim.world.plate_ids, f"no plate {DOOR_TEXT!r} in the world"
    benchmark.extra_info.update(width=width, height=height, pixels=width * height, ink_pixels=ink)
    record(f"camera frame {width}x{height}: Kobuki at door {DOOR_TEXT}")


@pytest.mark.benchmark(group="camera-1280x960")
def test_baseline_render_1280x960(benchmark, record, bare_world):
    """Baseline: a bare TinyRenderer getCameraImage at 1280x960 (same lens and flags) of
    one box in an empty world: the renderer's per-pixel floor (buffers, rasterising one
    box, copying the image out) without the corridor's meshes, textures or pixel noise."""
    _bare_render_baseline(benchmark, record, bare_world, 1280, 960)


@pytest.mark.benchmark(group="camera-1280x960")
def test_camera_1280x960(benchmark, record, sims):
    """A 1280x960 frame (paper 001's camera) of the Kobuki facing room 501's door."""
    _door_frame(benchmark, record, sims, 1280, 960)


@pytest.mark.benchmark(group="camera-640x480")
def test_baseline_render_640x480(benchmark, record, bare_world):
    """Baseline: a bare TinyRenderer getCameraImage at 640x480 of one box (as above)."""
    _bare_render_baseline(benchmark, record, bare_world, 640, 480)


@pytest.mark.benchmark(group="camera-640x480")
def test_camera_640x480(benchmark, record, sims):
    """A 640x480 frame (same lens, smaller sensor mode) of the Kobuki facing room 501's door."""
    _door_frame(benchmark, record, sims, 640, 480)


# --- twin demo ------------------------------------------------------------------------

@pytest.mark.benchmark(group="demo")
def test_baseline_demo_sphere(benchmark, record, bare_world):
    """Baseline: the engine floor (one resting sphere, bare stepSimulation) stepped for
    the demo's nominal drive time, (52 - 1) m / 0.6 m/s at 100 Hz. The ratio is taken per
    simulated second, so it is the demo's wall time per simulated second in floor units,
    world building included."""
    ball = add_resting_sphere(bare_world)

    def steps():
        for _ in range(DEMO_BASELINE_STEPS):
            p.stepSimulation(physicsClientId=bare_world)

    benchmark.pedantic(steps, rounds=10, iterations=1, warmup_rounds=1)
    check_sphere_resting(bare_world, ball)
    benchmark.extra_info.update(steps=DEMO_BASELINE_STEPS, sim_time_s=DEMO_BASELINE_STEPS / DEFAULT_PHYSICS_HZ)
    record(f"stepSimulation x {DEMO_BASELINE_STEPS}: 1 sphere", baseline=True)


@pytest.mark.benchmark(group="demo")
def test_demo(benchmark, record):
    """`twin demo` (camera off, no picture): one `run_demo(None)` per round, 3 rounds.
    The goal is judged on the normalised real-time factor (the stepping's CPU time over
    reference work timed between its steps, scaled to the nominal machine: docs/timing.md),
    which a neighbour's load does not move; the raw factor (simulated time / the wall time
    of stepping) is printed beside it. Median over the rounds."""
    results = []

    def once():
        result = run_demo(None)
        results.append(result)
        return result

    benchmark.pedantic(once, rounds=3, iterations=1)
    expected_distance = DEMO_GOAL_X - DEMO_START[0]
    for r in results:
        assert r.distance > 0.9 * expected_distance, f"demo drove only {r.distance:.1f} m"
        assert r.sim_time < 2 * expected_distance / DEMO_SPEED, "demo ran into its time limit"
        assert r.scans > 0.9 * r.sim_time * robot_profile("kobuki").lidar.rate_hz, "demo produced too few scans"
        assert r.odometry_messages > 0 and math.isfinite(r.drift_position)
        assert math.isfinite(r.normalised_real_time_factor) and r.normalised_real_time_factor > 0
    rtfs = [r.real_time_factor for r in results]
    normalised = [r.normalised_real_time_factor for r in results]
    benchmark.extra_info.update(real_time_factor_normalised=round(statistics.median(normalised), 2),
                                real_time_factors_normalised=[round(x, 2) for x in normalised],
                                real_time_factor=round(statistics.median(rtfs), 2),
                                real_time_factors=[round(x, 2) for x in rtfs],
                                sim_time_s=results[0].sim_time, scans=results[0].scans,
                                distance_m=round(results[0].distance, 2))
    record("twin demo (camera off), per run",
           goal=f">= 50x RT normalised (issue), got {statistics.median(normalised):.1f}x "
                f"(raw {statistics.median(rtfs):.1f}x)",
           check=lambda _, extra: extra["real_time_factor_normalised"] >= DEMO_RTF_GOAL)
