"""`twin replay BAG` (AMCL, the Kobuki nav2 file) against MRPT's pf-localization on the same
twin-made bag, side by side in one run (issue 14 part 9).

    PYTHONPATH=. python -m benchmarks.mrpt_side_by_side [--bag DIR] [--reps 5] [--out DIR]
        [--json FILE] [--tune]

Without `--bag` the bag is recorded first: `twin run benchmarks/mrpt_corridor_drive.yaml
--record OUT/bag` (paper 001's corridor, 1502 scans at 10 Hz, 70 m). benchmarks/mrpt_export.py
turns it into what pf-localization reads (CARMEN log -> carmen2rawlog, the bag's map ->
ros-map-yaml2mrpt, the .ini). Then `--reps` rounds, each AMCL then MRPT (interleaved, never
all of one before the other), each in its own process:

* AMCL: `python -m benchmarks.mrpt_side_by_side --worker BAG OUT.json`, which imports the
  harness and calls `harness.replay.replay(BAG)` (reading and decoding the bag, TF, the
  localizer, scoring: what `twin replay BAG` does after its imports) with the recorded run's
  parameters (the Kobuki file plus scan_deskew and likelihood_field_subdivision 5, as the
  scenario ran) and seed 0.
* AMCL, every scan: the same with update_min_d = update_min_a = 0 (not nav2's gate of
  0.25 m / 0.2 rad): every scan updates the filter, as pf-localization steps its filter on
  every scan (and as on the issue's sparse real logs, where every scan passes the gate).
* AMCL, every scan, `--no-timing`: the same as `twin replay --no-timing` runs it, without
  the reference work the harness times beside each update for the update-time ratios
  (harness/timing.py), as a team replaying for accuracy or throughput would.
* AMCL, every scan, `twin replay`: the command itself, `python -m twin replay BAG --method amcl
  --params JSON` with the every-scan parameters (timing on): the worker's work plus the CLI's
  imports and its printed report; process figures only (the same updates as the worker's).
* MRPT: `pf-localization pf.ini` (reading the rawlog, the filter, its per-step log lines).

One untimed round of each comes first (Python's bytecode cache filled, as an installed
package has it: the worker runs with PYTHONPYCACHEPREFIX in the working folder even where
PYTHONDONTWRITEBYTECODE is set; the map's likelihood field in the table cache on disk, as
from a `twin replay`'s second run on a map, stack/amcl/likelihood_field.py; both tools' input
files in the page cache).

Figures per round: the process's wall and CPU seconds (user + system, from wait4), and the
work inside it (AMCL: the replay() call; MRPT: its own "Total execution time", wall); the
ratios AMCL / MRPT per round with their median and range; the load average before and
after. Accuracy: each tool's position error against the bag's /ground_truth at the instant
its estimate refers to (AMCL: the scan stamp, the scan is deskewed; MRPT: the middle of the
sweep, benchmarks/mrpt_export.py), median and p90 over its estimates (AMCL estimates at its
updates, MRPT at every scan).

`--tune` first runs pf-localization over a small grid of its odometry noise floors (the
settings it is most sensitive to here), TUNE_RUNS times each, and keeps the most accurate
(lowest median of the runs' median errors, then p90).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import re
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parent.parent
SCENARIO = REPO / "benchmarks" / "mrpt_corridor_drive.yaml"
TUNE_GRID = ((0.001, 0.05), (0.002, 0.1), (0.005, 0.2), (0.005, 0.5), (0.01, 0.2), (0.01, 0.5), (0.02, 0.5),
             (0.04, 2.0), (0.10, 2.0))  # MRPT's minStdXY [m], minStdPHI [deg]
TUNE_RUNS = 3  # runs per setting: MRPT's accuracy varies run to run by ~1 cm here
_ESTIMATE = re.compile(r"PDF estimation: \(([-\d.e+]+),([-\d.e+]+),([-\d.e+]+)deg\)")
_TOTAL = re.compile(r"Total execution time: ([\d.]+) sec")


def run_timed(cmd: list[str], env=None) -> tuple[float, float, str]:
    """Run `cmd`; its wall seconds, CPU seconds (user + system of the child) and stdout."""
    with tempfile.TemporaryFile("w+") as out:
        t0 = time.perf_counter()
        proc = subprocess.Popen(cmd, stdout=out, stderr=subprocess.STDOUT, env=env, cwd=REPO)
        _, status, usage = os.wait4(proc.pid, 0)
        wall = time.perf_counter() - t0
        proc.returncode = os.waitstatus_to_exitcode(status)
        out.seek(0)
        text = out.read()
    if proc.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)}: exit {proc.returncode}\n{text[-3000:]}")
    return wall, usage.ru_utime + usage.ru_stime, text


def errors(times, xy, truth: np.ndarray) -> np.ndarray:
    """Position error of each estimate against the truth (t, x, y, yaw rows) at its time."""
    times = np.asarray(times, dtype=np.float64)
    xy = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
    gx = np.interp(times, truth[:, 0], truth[:, 1])
    gy = np.interp(times, truth[:, 0], truth[:, 2])
    return np.hypot(xy[:, 0] - gx, xy[:, 1] - gy)


def accuracy(err: np.ndarray) -> dict:
    return {"estimates": int(len(err)), "median_m": float(np.median(err)), "p90_m": float(np.percentile(err, 90)),
            "max_m": float(err.max())}


def mrpt_estimates(text: str) -> np.ndarray:
    return np.array([[float(a), float(b)] for a, b, _ in _ESTIMATE.findall(text)])


def worker(bag: Path, out: Path, every_scan: bool = False, timing: bool = True) -> None:
    """One AMCL replay of `bag` in this process: the replay() call's wall and CPU seconds and
    its estimates, to `out` (JSON). `every_scan`: the recorded run's parameters with
    update_min_d = update_min_a = 0, so every scan updates the filter (as pf-localization
    runs its filter on every scan). `timing` False: `twin replay --no-timing` (no reference
    work timed beside the updates, harness/timing.py)."""
    from harness.replay import ReplayOptions, replay
    from harness.threads import limit_threads

    limit_threads()  # as the CLI does first: one BLAS / OpenCV thread (harness/threads.py)
    params = every_scan_params(bag) if every_scan else None
    t0, c0 = time.perf_counter(), time.process_time()
    result = replay(bag, method="amcl" if every_scan else None, params=params, options=ReplayOptions(timing=timing))
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    out.write_text(json.dumps({
        "wall": wall, "cpu": cpu, "scans": result.scans, "updates": len(result.estimates),
        "times": [e[0] for e in result.estimates], "xy": [e[1][:2] for e in result.estimates],
        "max_position_error_after_first_metre": result.metrics.get("max_position_error_after_first_metre")}))


def amcl_env(pycache: Path) -> dict:
    """The worker's environment: this tree on the path, and its bytecode cached (in
    `pycache`) as an installed package's is, even where PYTHONDONTWRITEBYTECODE is set."""
    env = dict(os.environ, PYTHONPATH=str(REPO), PYTHONPYCACHEPREFIX=str(pycache))
    env.pop("PYTHONDONTWRITEBYTECODE", None)
    return env


def run_amcl(bag: Path, out_json: Path, env: dict, every_scan: bool = False, timing: bool = True) -> dict:
    wall, cpu, _ = run_timed([sys.executable, "-m", "benchmarks.mrpt_side_by_side", "--worker", str(bag),
                              str(out_json)] + (["--every-scan"] if every_scan else [])
                             + ([] if timing else ["--no-timing"]), env=env)
    doc = json.loads(out_json.read_text())
    return {"process_wall": wall, "process_cpu": cpu, "work_wall": doc["wall"], "work_cpu": doc["cpu"], "doc": doc}


def every_scan_params(bag: Path) -> dict:
    """The recorded run's parameters with nav2's update gate off (every scan updates)."""
    from harness.trace.source import run_metadata

    return dict(run_metadata(bag)["params"], update_min_d=0.0, update_min_a=0.0)


def run_cli(bag: Path, env: dict, params: dict) -> dict:
    """`twin replay BAG --method amcl --params JSON` as a user runs it (the CLI's imports and
    its printed report included); the updates it reports (trajectory_estimates)."""
    wall, cpu, text = run_timed([sys.executable, "-m", "twin", "replay", str(bag), "--method", "amcl",
                                 "--params", json.dumps(params)], env=env)
    found = re.search(r"^\s*trajectory_estimates\s+(\d+)\s*$", text, re.M)
    if found is None:
        raise RuntimeError(f"twin replay {bag}: no trajectory_estimates line in its report:\n{text[-2000:]}")
    return {"process_wall": wall, "process_cpu": cpu, "updates": int(found.group(1))}


def run_mrpt(ini: Path) -> tuple[dict, np.ndarray]:
    wall, cpu, text = run_timed(["pf-localization", str(ini)])
    total = _TOTAL.search(text)
    if total is None:
        raise RuntimeError(f"pf-localization {ini}: no 'Total execution time' line in its output:\n{text[-2000:]}")
    return {"process_wall": wall, "process_cpu": cpu, "work_wall": float(total.group(1))}, mrpt_estimates(text)


def record_bag(out: Path) -> Path:
    bag = out / "bag"
    if not (bag / "metadata.yaml").is_file():
        env = dict(os.environ, PYTHONPATH=str(REPO))
        run_timed([sys.executable, "-m", "twin", "run", str(SCENARIO), "--record", str(bag)], env=env)
    return bag


def tune(exp, settings, out: Path) -> tuple[object, list[dict]]:
    from benchmarks.mrpt_export import ini_text

    rows = []
    for xy, phi in TUNE_GRID:
        s = dataclasses.replace(settings, min_std_xy=xy, min_std_phi_deg=phi)
        ini = out / f"tune_{xy}_{phi}.ini"
        ini.write_text(ini_text(s, exp.gridmap, exp.rawlog, out / "tune_out", exp.box))
        runs = [run_mrpt(ini) for _ in range(TUNE_RUNS)]  # pf-localization seeds itself from the clock
        accs = [accuracy(errors(exp.scan_times, est, exp.truth)) for _, est in runs]
        acc = {k: statistics.median(a[k] for a in accs) for k in ("median_m", "p90_m", "max_m")}
        rows.append({"min_std_xy": xy, "min_std_phi_deg": phi, **acc,
                     "process_cpu": statistics.median(t["process_cpu"] for t, _ in runs)})
        print(f"  tune minStdXY {xy} minStdPHI {phi}: median {acc['median_m'] * 100:.2f} cm, "
              f"p90 {acc['p90_m'] * 100:.2f} cm (medians of {TUNE_RUNS} runs), CPU {rows[-1]['process_cpu']:.2f} s", flush=True)
    best = min(rows, key=lambda r: (round(r["median_m"], 3), r["p90_m"]))
    return dataclasses.replace(settings, min_std_xy=best["min_std_xy"], min_std_phi_deg=best["min_std_phi_deg"]), rows


def spread(values) -> dict:
    return {"median": statistics.median(values), "min": min(values), "max": max(values), "all": list(values)}


def side_by_side(bag: Path | None, reps: int, out: Path, do_tune: bool, settings=None,
                 every_scan: bool = True) -> dict:
    from benchmarks.mrpt_export import MrptSettings, export, ini_text, require_tools

    require_tools()
    out.mkdir(parents=True, exist_ok=True)
    bag = bag or record_bag(out)
    exp = export(bag, out / "mrpt")
    settings = settings or MrptSettings()
    tuned = []
    if do_tune:
        settings, tuned = tune(exp, settings, out / "mrpt")
    ini = out / "mrpt" / "pf.ini"
    ini.write_text(ini_text(settings, exp.gridmap, exp.rawlog, out / "mrpt" / "out", exp.box))
    env = amcl_env(out / "pycache")
    run_amcl(bag, out / "amcl_warmup.json", env)  # untimed: bytecode cached, the files in the page cache
    dense_params = every_scan_params(bag)
    if every_scan:
        run_cli(bag, env, dense_params)
    run_mrpt(ini)
    load_before = os.getloadavg()
    rounds = []
    for i in range(reps):
        a = run_amcl(bag, out / f"amcl_{i}.json", env)
        e = run_amcl(bag, out / f"amcl_every_{i}.json", env, every_scan=True) if every_scan else None
        u = run_amcl(bag, out / f"amcl_every_untimed_{i}.json", env, every_scan=True, timing=False) if every_scan else None
        c = run_cli(bag, env, dense_params) if every_scan else None
        b, est = run_mrpt(ini)
        rounds.append((a, e, b, est, u, c))
        dense = (f", every scan {e['process_cpu']:.2f} s (replay {e['work_cpu']:.2f} s), every scan --no-timing "
                 f"{u['process_cpu']:.2f} s (replay {u['work_cpu']:.2f} s), every scan `twin replay` "
                 f"{c['process_cpu']:.2f} s" if e else "")
        print(f"  round {i + 1}/{reps}: AMCL CPU {a['process_cpu']:.2f} s (replay {a['work_cpu']:.2f} s){dense}, "
              f"MRPT CPU {b['process_cpu']:.2f} s (its loop {b['work_wall']:.2f} s wall); "
              f"load {os.getloadavg()[0]:.1f}", flush=True)
    load_after = os.getloadavg()
    arms = {"amcl": 0, "amcl_every_scan": 1, "amcl_every_scan_no_timing": 4} if every_scan else {"amcl": 0}
    doc = {"bag": str(bag), "scans": rounds[0][0]["doc"]["scans"], "reps": reps, "load_before": load_before,
           "load_after": load_after, "mrpt_settings": dataclasses.asdict(settings), "tuning": tuned, "arms": {},
           "mrpt": {"accuracy": [accuracy(errors(exp.scan_times, r[3], exp.truth)) for r in rounds],
                    **{k: spread([r[2][k] for r in rounds]) for k in ("process_wall", "process_cpu", "work_wall")}}}
    for name, k in arms.items():
        arm = {"updates": rounds[0][k]["doc"]["updates"],
               "accuracy": [accuracy(errors(r[k]["doc"]["times"], r[k]["doc"]["xy"], exp.truth)) for r in rounds]}
        for key in ("process_wall", "process_cpu", "work_wall", "work_cpu"):
            arm[key] = spread([r[k][key] for r in rounds])
        for key in ("process_wall", "process_cpu", "work_wall"):
            arm[f"{key}_over_mrpt"] = spread([r[k][key] / r[2][key] for r in rounds])
        arm["work_cpu_over_mrpt_process_cpu"] = spread([r[k]["work_cpu"] / r[2]["process_cpu"] for r in rounds])
        doc["arms"][name] = arm
    if every_scan:  # the command itself: the CLI's imports and report on top of the worker's work
        doc["arms"]["amcl_every_scan_cli"] = {
            "updates": rounds[0][5]["updates"], "same_updates_as_worker": all(
                r[5]["updates"] == r[1]["doc"]["updates"] for r in rounds),
            **{key: spread([r[5][key] for r in rounds]) for key in ("process_wall", "process_cpu")},
            **{f"{key}_over_mrpt": spread([r[5][key] / r[2][key] for r in rounds]) for key in ("process_wall", "process_cpu")}}
    if every_scan:  # timing off changes no estimate (harness/timing.py only times work beside the updates)
        doc["arms"]["amcl_every_scan_no_timing"]["same_estimates_as_timed"] = all(
            r[4]["doc"]["times"] == r[1]["doc"]["times"] and r[4]["doc"]["xy"] == r[1]["doc"]["xy"] for r in rounds)
    return doc


def report(doc: dict) -> str:
    m = doc["mrpt"]
    med = lambda rows, k: statistics.median(r[k] for r in rows) * 100  # noqa: E731

    def fig(x):
        return f"{x['median']:.2f} ({x['min']:.2f}-{x['max']:.2f})"

    lines = [f"bag {doc['bag']}: {doc['scans']} scans; {doc['reps']} interleaved rounds; load average "
             f"{doc['load_before'][0]:.2f} before, {doc['load_after'][0]:.2f} after",
             f"MRPT pf-localization ({doc['scans']} filter steps): process CPU {fig(m['process_cpu'])} s, wall "
             f"{fig(m['process_wall'])} s, its loop {fig(m['work_wall'])} s wall; median error "
             f"{med(m['accuracy'], 'median_m'):.2f} cm, p90 {med(m['accuracy'], 'p90_m'):.2f} cm"]
    for name, a in doc["arms"].items():
        if "work_cpu" not in a:  # the CLI arm: process figures only (its estimates are the worker's)
            lines += [f"{name} ({a['updates']} updates): process CPU {fig(a['process_cpu'])} s, wall "
                      f"{fig(a['process_wall'])} s", f"  / MRPT: process CPU {fig(a['process_cpu_over_mrpt'])}, "
                      f"process wall {fig(a['process_wall_over_mrpt'])}"]
            continue
        lines += [f"{name} ({a['updates']} updates): process CPU {fig(a['process_cpu'])} s, wall {fig(a['process_wall'])} s,"
                  f" replay() CPU {fig(a['work_cpu'])} s; median error {med(a['accuracy'], 'median_m'):.2f} cm, p90 "
                  f"{med(a['accuracy'], 'p90_m'):.2f} cm",
                  f"  / MRPT: process CPU {fig(a['process_cpu_over_mrpt'])}, process wall "
                  f"{fig(a['process_wall_over_mrpt'])}, replay() CPU / MRPT process CPU "
                  f"{fig(a['work_cpu_over_mrpt_process_cpu'])}"]
    lines.append("MRPT settings: " + ", ".join(f"{k} {v}" for k, v in doc["mrpt_settings"].items()))
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--bag", type=Path, help="a twin-made bag with /initialpose and /ground_truth (default: record one)")
    ap.add_argument("--reps", type=int, default=5)
    ap.add_argument("--out", type=Path, help="working folder (default: a temporary one)")
    ap.add_argument("--json", type=Path, help="write the figures as JSON")
    ap.add_argument("--tune", action="store_true", help="pick MRPT's odometry noise floors on the bag first")
    ap.add_argument("--worker", nargs=2, metavar=("BAG", "OUT_JSON"), help=argparse.SUPPRESS)
    ap.add_argument("--every-scan", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--no-timing", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.worker:
        worker(Path(args.worker[0]), Path(args.worker[1]), args.every_scan, timing=not args.no_timing)
        return 0
    if args.reps < 1:
        ap.error("--reps must be at least 1")
    from benchmarks.mrpt_export import MrptMissing

    with tempfile.TemporaryDirectory() as tmp:
        try:
            doc = side_by_side(args.bag, args.reps, args.out or Path(tmp), args.tune)
        except MrptMissing as err:
            print(f"mrpt_side_by_side: {err}", file=sys.stderr)
            return 2
    print(report(doc))
    if args.json:
        args.json.write_text(json.dumps(doc, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
