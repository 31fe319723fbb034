"""How converged Bullet's solver leaves a drive, per solver iterations and wheel armature (docs/physics.md).

    PYTHONPATH=. python benchmarks/physics_convergence.py [--robot kobuki] [--iterations 20,50,100,400]
        [--armature profile,0] [--threshold twin] [--json OUT.json]

The robot (a shipped name, or a profile file with its URDF beside it as NAME.urdf) on paper
001's corridor, started at (1.0, 0.925, 0), driven through `Simulation.step`: 20 m straight at
0.5 m/s (or 0.9 x its top speed if lower), 0.5 s stopped, a 90 degree turn at 0.5 rad/s, 2.4 s
stopped. Each setting runs in its own process (a fresh PyBullet), and prints the pose after the
drive and after the turn, their distance from the same armature's run at the most iterations
given (the most converged), and the CPU time per physics step (`pybullet.stepSimulation` alone)
with the solver's iterations used per step (median). `--armature profile` is the robot profile's
drive.wheel_armature, a number replaces it; `--threshold` the solver's residual threshold (twin:
the twin's own, twin.sim.SOLVER_RESIDUAL_THRESHOLD); the reference run of each armature is the one
at the most iterations and the smallest threshold given.
"""

from __future__ import annotations

import argparse
import json
import math
import statistics
import subprocess
import sys
import time
from dataclasses import replace
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _profile(robot: str):
    from twin.robot_files import load_robot
    from twin.robots import robot_profile

    if robot.endswith(".yaml"):
        path = Path(robot)
        return load_robot(path, path.with_name(path.name.replace(".profile.yaml", ".urdf")))
    return robot_profile(robot)


def one(robot: str, iterations: int, armature: str, threshold: str) -> dict:
    from harness.threads import limit_threads
    from twin.bullet import pybullet as p
    from twin.presets import preset
    from twin.sim import SOLVER_RESIDUAL_THRESHOLD, Simulation

    limit_threads()
    profile = _profile(robot)
    if armature != "profile":
        profile = replace(profile, drive=replace(profile.drive, wheel_armature=float(armature)))
    sim = Simulation(preset("paper001_corridor"), profile, (1.0, 0.925, 0.0), with_plates=False)
    residual = SOLVER_RESIDUAL_THRESHOLD if threshold == "twin" else float(threshold)
    p.setPhysicsEngineParameter(numSolverIterations=iterations, solverResidualThreshold=residual,
                                reportSolverAnalytics=1, physicsClientId=sim.client)
    step_physics = p.stepSimulation
    physics = [0.0]
    used: list[int] = []

    def timed(client):  # the physics step alone, inside Simulation.step
        c0 = time.process_time()
        islands = step_physics(client)
        physics[0] += time.process_time() - c0
        used.append(sum(i["numIterationsUsed"] for i in islands or ()))

    p.stepSimulation = timed
    hz = round(1.0 / sim.dt)
    v, w = min(0.5, 0.9 * profile.drive.max_linear), min(0.5, 0.9 * profile.drive.max_angular)

    def run(steps, lin, ang):
        for _ in range(steps):
            sim.step(lin, ang)

    run(round(20.0 / v * hz), v, 0.0)
    drive = sim.true_pose()
    run(hz // 2, 0.0, 0.0)
    run(round(math.pi / 2 / w * hz), 0.0, w)
    run(round(2.4 * hz), 0.0, 0.0)
    turn = sim.true_pose()
    p.stepSimulation = step_physics
    return {"iterations": iterations, "threshold": residual, "iterations_used": statistics.median(used),
            "armature": profile.drive.wheel_armature,
            "drive": [drive.x, drive.y, drive.yaw], "turn": [turn.x, turn.y, turn.yaw],
            "physics_us_per_step": physics[0] / sim.step_count * 1e6}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--robot", default="kobuki")
    ap.add_argument("--iterations", default="20,50,100,400")
    ap.add_argument("--armature", default="profile,0")
    ap.add_argument("--threshold", default="twin")
    ap.add_argument("--json")
    ap.add_argument("--one", nargs=4, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.one:
        print(json.dumps(one(args.one[0], int(args.one[1]), args.one[2], args.one[3])))
        return
    iterations = sorted(int(i) for i in args.iterations.split(","))
    thresholds = args.threshold.split(",")
    rows = []
    for armature in args.armature.split(","):
        runs = []
        for threshold in thresholds:
            for it in iterations:
                out = subprocess.run([sys.executable, __file__, "--one", args.robot, str(it), armature, threshold],
                                     capture_output=True, text=True, cwd=ROOT, check=True)
                runs.append(json.loads(out.stdout.strip().splitlines()[-1]))
        best = min(runs, key=lambda r: (-r["iterations"], r["threshold"]))
        for r in runs:
            for phase in ("drive", "turn"):
                dx, dy = r[phase][0] - best[phase][0], r[phase][1] - best[phase][1]
                r[f"{phase}_off_mm"] = math.hypot(dx, dy) * 1e3
                r[f"{phase}_off_deg"] = abs(math.degrees(math.remainder(r[phase][2] - best[phase][2], math.tau)))
            print(f"{args.robot} armature {r['armature']:g} kg m^2, threshold {r['threshold']:g}, "
                  f"{r['iterations']:>4} iterations (used {r['iterations_used']:g}): "
                  f"drive {r['drive'][0]:.4f} {r['drive'][1]:.4f} {math.degrees(r['drive'][2]):7.3f} deg, "
                  f"turn {r['turn'][0]:.4f} {r['turn'][1]:.4f} {math.degrees(r['turn'][2]):7.3f} deg; "
                  f"off the {best['iterations']}-iteration, {best['threshold']:g} run: "
                  f"{r['drive_off_mm']:6.1f} mm {r['drive_off_deg']:.2f} deg"
                  f" / {r['turn_off_mm']:6.1f} mm {r['turn_off_deg']:.2f} deg; physics {r['physics_us_per_step']:.0f} us"
                  "/step", flush=True)
        rows += runs
    if args.json:
        Path(args.json).write_text(json.dumps({"robot": args.robot, "runs": rows}, indent=1) + "\n")


if __name__ == "__main__":
    main()
