"""Paper 000's grid methods on a 40 m x 40 m building (issue 14 part 10), one method per
process so its peak memory is its own:

    python -m benchmarks.grid_building sfml --cell 0.2 --step 4 [--scans 560] [--json]

The map: `synthetic_building(40, 40, 0.05)` (benchmarks/test_sfml_benchmark.py: outer walls,
a corridor cross, rooms with doors, furniture) at 5 cm; the method works at its own cell
size (the map is coarsened on load when needed). The robot is KARA (twin/urdf/kara.profile
.yaml): a SICK of 361 beams over 180 degrees to 4 m at 37.5 Hz with its 5 mm noise, driving
at 0.5 m/s along the east-west corridor, turning left on the spot at 90 deg/s at the
crossing and driving north. Every scan is one filter cycle, prediction (the exact odometry
step since the last scan) + measurement update + estimate, timed in wall and CPU seconds;
after each cycle the harness's reference work (harness/timing.py ReferenceWork: ray casting
on this map) is timed too, so the cycle is also stated as a ratio to work done at the same
moments. The belief starts around the true pose (1 m, 20 degrees: tracking, the regime a
building robot runs in).

Printed (and with --json, one JSON object on the last line): the table's build (or cache
load) seconds, the method's memory estimate (stack/grid/memory.py), the process's peak
resident memory (getrusage), the cycle's mean / median / p95 / max in ms against the scan
period, CPU ms per cycle, the cycle / reference ratio, the final position error.
"""

from __future__ import annotations

import argparse
import json
import math
import resource
import sys
import time

import numpy as np

SPEED = 0.5  # m/s: KARA's max_linear (kara.profile.yaml)
TURN_RATE = math.pi / 2  # rad/s: its max_angular
START = (9.2, 19.2, 0.0)  # base pose: the east-west corridor's centre line, 4 m west of the crossing
LEG_EAST, LEG_NORTH = 4.0, 3.0  # m


def trajectory(rate_hz: float) -> list[tuple[float, float, float]]:
    """Base poses, one per scan: east LEG_EAST m, a quarter turn left, north LEG_NORTH m."""
    dt = 1.0 / rate_hz
    x, y, th = START
    poses = [(x, y, th)]
    for _ in range(int(round(LEG_EAST / (SPEED * dt)))):
        x += SPEED * dt
        poses.append((x, y, th))
    for _ in range(int(round((math.pi / 2) / (TURN_RATE * dt)))):
        th += TURN_RATE * dt
        poses.append((x, y, th))
    th = math.pi / 2
    for _ in range(int(round(LEG_NORTH / (SPEED * dt)))):
        y += SPEED * dt
        poses.append((x, y, th))
    return poses


def _spread(ms: np.ndarray) -> dict:
    return {"mean": round(float(ms.mean()), 2), "median": round(float(np.median(ms)), 2),
            "p95": round(float(np.percentile(ms, 95)), 2), "max": round(float(ms.max()), 2)}


def run(method: str, cell: float, step: float, scans: int | None, extra: dict | None = None) -> dict:
    from benchmarks.grid_setup import render_scan
    from benchmarks.test_sfml_benchmark import synthetic_building
    from harness.timing import ReferenceWork
    from stack.core.se2 import compose, relative
    from stack.msgs import Pose, PoseWithCovariance
    from stack.registry import create_localizer
    from twin.robots import robot_profile
    from twin.urdf_frames import UrdfModel

    grid = synthetic_building(40.0, 40.0, 0.05)
    profile = robot_profile("kara")
    lidar = profile.lidar
    t = UrdfModel(profile.urdf).fixed_transform(lidar.frame_id).t  # KARA's laser mount (base -> laser_link)
    mount = (float(t[0]), float(t[1]), 0.0)
    params = {"cell_size": cell, "heading_step_deg": step, "laser_x": mount[0], "laser_y": mount[1],
              "laser_yaw_deg": 0.0, **(extra or {})}
    loc = create_localizer(method, grid, params, np.random.default_rng(0))
    poses = trajectory(lidar.rate_hz)[: scans or None]
    cov = np.zeros((6, 6))
    cov[0, 0] = cov[1, 1] = 1.0
    cov[5, 5] = math.radians(20.0) ** 2
    loc.initialize(PoseWithCovariance(Pose.from_xyyaw(*START), cov.ravel()))
    def scan_at(s, base):
        laser = compose(base, mount)
        return render_scan(grid, laser, lidar, np.random.default_rng(s), stamp=s / lidar.rate_hz).counter_clockwise()

    first = scan_at(0, poses[0])
    t0 = time.perf_counter()
    if method == "markov":
        loc.table_for(first)
    else:
        loc.prepare(first)
    table_s = time.perf_counter() - t0
    notes = [n for _, n in loc.take_notes()] if hasattr(loc, "take_notes") else []
    reference = ReferenceWork(grid)
    wall, cpu, ratio, errors = [], [], [], []
    previous = poses[0]
    for s, pose in enumerate(poses):
        scan = scan_at(s, pose)
        delta = relative(previous, pose)
        previous = pose
        w0, c0 = time.perf_counter(), time.process_time()
        if method == "markov":
            loc.predict(delta)
            loc.update(scan)
            est = loc.estimate(scan.header.stamp)
        else:
            loc._predict(delta)
            loc.update(scan)
            est = loc.estimate(scan.header.stamp)
        w1, c1 = time.perf_counter(), time.process_time()
        ref = reference.seconds()
        wall.append(w1 - w0)
        cpu.append(c1 - c0)
        ratio.append((w1 - w0) / ref)
        ex, ey, _ = est.pose.pose.xyyaw()
        errors.append(math.hypot(ex - pose[0], ey - pose[1]))
    wall_ms, cpu_ms = np.array(wall) * 1e3, np.array(cpu) * 1e3
    period_ms = 1e3 / lidar.rate_hz
    memory = getattr(loc, "memory", None)  # (absent before issue 14 part 10: a before/after run)
    return {
        "method": method, "cell_size": cell, "heading_step_deg": step, "params": params,
        "map": f"{grid.width} x {grid.height} cells of {grid.resolution:g} m",
        "states": int(getattr(loc, "sg", None).n_theta * loc.sg.nx * loc.sg.ny) if hasattr(loc, "sg")
        else int(loc.n_headings * loc.lattice.n_cells),
        "scans": len(poses), "lidar_rate_hz": lidar.rate_hz, "period_ms": round(period_ms, 2),
        "table_seconds": round(table_s, 2), "notes": notes,
        "estimate_mib": None if memory is None else {
            "belief": round(memory.belief / 2**20), "tables": round(memory.table / 2**20),
            "build": None if memory.build is None else round(memory.build / 2**20), "peak": round(memory.peak / 2**20)},
        "peak_rss_mib": round(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024),
        "cycle_ms": _spread(wall_ms), "cpu_ms": _spread(cpu_ms),
        "cycle_over_reference": _spread(np.array(ratio)),
        "reference_ms": {"min": round(1e3 * min(np.array(wall) / np.array(ratio)), 3),
                         "median": round(1e3 * float(np.median(np.array(wall) / np.array(ratio))), 3)},
        "realtime_factor": round(len(poses) * period_ms / wall_ms.sum(), 2),
        "cpu_realtime_factor": round(len(poses) * period_ms / cpu_ms.sum(), 2),
        "final_error_m": round(errors[-1], 3), "max_error_last_half_m": round(max(errors[len(errors) // 2:]), 3),
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("method", choices=["sfml", "angle_histogram", "markov"])
    ap.add_argument("--cell", type=float, default=0.2)
    ap.add_argument("--step", type=float, default=4.0)
    ap.add_argument("--scans", type=int, default=None, help="first N scans of the route (default: all)")
    ap.add_argument("--param", action="append", default=[], help="NAME=VALUE (a number) for the method")
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args(argv)
    extra = {k: float(v) for k, v in (p.split("=", 1) for p in a.param)}
    from harness.threads import limit_threads  # one thread per numeric pool, as a sweep worker
    limit_threads()
    out = run(a.method, a.cell, a.step, a.scans, extra)
    for k, v in out.items():
        print(f"{k}: {v}", file=sys.stderr if a.json else sys.stdout)
    if a.json:
        print(json.dumps(out))
    return 0


if __name__ == "__main__":
    sys.exit(main())
