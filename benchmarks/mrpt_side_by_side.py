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
* MRPT: `pf-localization pf.ini` (reading the rawlog, the filter, its per-step log lines).

One untimed round of each comes first (Python's bytecode cache filled, as an installed
package has it: the worker runs with PYTHONPYCACHEPREFIX in the working folder even where
PYTHONDONTWRITEBYTECODE is set; both tools' input files in the page cache).

Figures per round: the process's wall and CPU seconds (user + system, from wait4), and the
work inside it (AMCL: the replay() call; MRPT: its own "Total execution time", wall); the
ratios AMCL / MRPT per round with their median and range; the load average before and
after. Accuracy: each tool's position error against the bag's /ground_truth at the instant
its estimate refers to (AMCL: the scan stamp, the scan is deskewed; MRPT: the middle of the
sweep, benchmarks/mrpt_export.py), median and p90 over its estimates (AMCL estimates at its
updates, MRPT at every scan).

`--tune` first runs pf-localization over a small grid of its odometry noise floors (the
settings it is most sensitive to here) and keeps the most accurate (lowest median, then p90).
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
TUNE_GRID = ((0.001, 0.05), (0.002, 0.1), (0.005, 0.2), (0.005, 0.5), (0.01, 0.2), (0.01, 0.5), (0.02, 0.5), (0.04, 2.0), (0.10, 2.0))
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


def worker(bag: Path, out: Path) -> None:
    """One AMCL replay of `bag` in this process: the replay() call's wall and CPU seconds and
    its estimates, to `out` (JSON)."""
    from harness.replay import replay

    t0, c0 = time.perf_counter(), time.process_time()
    result = replay(bag)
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


def run_amcl(bag: Path, out_json: Path, env: dict) -> dict:
    wall, cpu, _ = run_timed([sys.executable, "-m", "benchmarks.mrpt_side_by_side", "--worker", str(bag),
                              str(out_json)], env=env)
    doc = json.loads(out_json.read_text())
    return {"process_wall": wall, "process_cpu": cpu, "work_wall": doc["wall"], "work_cpu": doc["cpu"], "doc": doc}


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
        timing, est = run_mrpt(ini)
        acc = accuracy(errors(exp.scan_times, est, exp.truth))
        rows.append({"min_std_xy": xy, "min_std_phi_deg": phi, **acc, "process_cpu": timing["process_cpu"]})
        print(f"  tune minStdXY {xy} minStdPHI {phi}: median {acc['median_m'] * 100:.2f} cm, "
              f"p90 {acc['p90_m'] * 100:.2f} cm, CPU {timing['process_cpu']:.2f} s", flush=True)
    best = min(rows, key=lambda r: (round(r["median_m"], 3), r["p90_m"]))
    return dataclasses.replace(settings, min_std_xy=best["min_std_xy"], min_std_phi_deg=best["min_std_phi_deg"]), rows


def spread(values) -> dict:
    return {"median": statistics.median(values), "min": min(values), "max": max(values), "all": list(values)}


def side_by_side(bag: Path | None, reps: int, out: Path, do_tune: bool, settings=None) -> dict:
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
    run_mrpt(ini)
    load_before = os.getloadavg()
    rounds = []
    for i in range(reps):
        a = run_amcl(bag, out / f"amcl_{i}.json", env)
        b, est = run_mrpt(ini)
        rounds.append((a, b, est))
        print(f"  round {i + 1}/{reps}: AMCL CPU {a['process_cpu']:.2f} s (replay {a['work_cpu']:.2f} s), "
              f"MRPT CPU {b['process_cpu']:.2f} s (its loop {b['work_wall']:.2f} s wall); "
              f"load {os.getloadavg()[0]:.1f}", flush=True)
    load_after = os.getloadavg()
    amcl_acc = [accuracy(errors(a["doc"]["times"], a["doc"]["xy"], exp.truth)) for a, _, _ in rounds]
    mrpt_acc = [accuracy(errors(exp.scan_times, est, exp.truth)) for _, _, est in rounds]
    figures = {}
    for key in ("process_wall", "process_cpu", "work_wall"):
        figures[key] = {"amcl": spread([a[key] for a, _, _ in rounds]), "mrpt": spread([b[key] for _, b, _ in rounds]),
                        "ratio_amcl_over_mrpt": spread([a[key] / b[key] for a, b, _ in rounds])}
    figures["work_cpu_amcl"] = spread([a["work_cpu"] for a, _, _ in rounds])
    figures["work_cpu_amcl_over_mrpt_process_cpu"] = spread([a["work_cpu"] / b["process_cpu"] for a, b, _ in rounds])
    return {
        "bag": str(bag), "scans": rounds[0][0]["doc"]["scans"], "amcl_updates": rounds[0][0]["doc"]["updates"],
        "reps": reps, "load_before": load_before, "load_after": load_after, "mrpt_settings": dataclasses.asdict(settings),
        "tuning": tuned, "figures": figures,
        "accuracy": {"amcl": amcl_acc, "mrpt": mrpt_acc},
    }


def report(doc: dict) -> str:
    f = doc["figures"]

    def line(name, key):
        a, b, r = f[key]["amcl"], f[key]["mrpt"], f[key]["ratio_amcl_over_mrpt"]
        return (f"{name:<28} AMCL {a['median']:6.2f} s ({a['min']:.2f}-{a['max']:.2f})   MRPT {b['median']:6.2f} s "
                f"({b['min']:.2f}-{b['max']:.2f})   AMCL/MRPT {r['median']:.2f} ({r['min']:.2f}-{r['max']:.2f})")

    acc_a, acc_m = doc["accuracy"]["amcl"], doc["accuracy"]["mrpt"]
    med = lambda rows, k: statistics.median(r[k] for r in rows) * 100  # noqa: E731
    w = f["work_cpu_amcl_over_mrpt_process_cpu"]
    return "\n".join([
        f"bag {doc['bag']}: {doc['scans']} scans ({doc['amcl_updates']} AMCL updates); {doc['reps']} interleaved rounds; "
        f"load average {doc['load_before'][0]:.2f} before, {doc['load_after'][0]:.2f} after",
        line("process wall", "process_wall"), line("process CPU", "process_cpu"),
        line("work wall (replay / loop)", "work_wall"),
        f"{'replay() CPU / MRPT CPU':<28} {w['median']:.2f} ({w['min']:.2f}-{w['max']:.2f})",
        f"accuracy AMCL: median {med(acc_a, 'median_m'):.2f} cm, p90 {med(acc_a, 'p90_m'):.2f} cm, max "
        f"{med(acc_a, 'max_m'):.2f} cm over {acc_a[0]['estimates']} estimates",
        f"accuracy MRPT: median {med(acc_m, 'median_m'):.2f} cm, p90 {med(acc_m, 'p90_m'):.2f} cm, max "
        f"{med(acc_m, 'max_m'):.2f} cm over {acc_m[0]['estimates']} estimates",
        "MRPT settings: " + ", ".join(f"{k} {v}" for k, v in doc["mrpt_settings"].items()),
    ])


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--bag", type=Path, help="a twin-made bag with /initialpose and /ground_truth (default: record one)")
    ap.add_argument("--reps", type=int, default=5)
    ap.add_argument("--out", type=Path, help="working folder (default: a temporary one)")
    ap.add_argument("--json", type=Path, help="write the figures as JSON")
    ap.add_argument("--tune", action="store_true", help="pick MRPT's odometry noise floors on the bag first")
    ap.add_argument("--worker", nargs=2, metavar=("BAG", "OUT_JSON"), help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.worker:
        worker(Path(args.worker[0]), Path(args.worker[1]))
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
