"""How often each shipped timing gate fails, with and without a competing load (issue 14 part 1).

    PYTHONPATH=. python benchmarks/timing_gate_flakes.py [--repeats 10] [--table3-repeats 2]
        [--gates twin,markov,table3,sfml] [--loads ambient,burner] [--json OUT.json]

Each gate runs `--repeats` times under each load, the loads alternating run by run so a
drift of the machine's own load falls on both alike: `ambient` is the machine as it is,
`burner` adds one process burning a core (`python -c "while True: pass"`, started before
the run and killed after it). Printed per gate and load: runs, failures, the gate's figure
(median, min, max) and the 1-minute load average over the runs (min-max).

The gates, each through the harness's own runner (harness.api) or the benchmark's own code:

- twin: scenarios/corridor_twin_speed.yaml, twin_real_time_factor_normalised >= 50; the raw
  twin_real_time_factor is printed beside it.
- markov: scenarios/paper000_markov_small.yaml's compare_expect, SFML's update_time_ratio
  < 0.05 x Markov's (figure: SFML / Markov).
- table3: scenarios/paper001_table3_global_smoke.yaml's compare_expect, Text-MCL 100's
  update_time_ratio < AMCL 5000's (figure: Text-MCL / AMCL), on its cheapest part: the two
  rows the gate compares (AMCL 500 left out), the first `--table3-starts` starts (default 1,
  L01) and seed 0 (the full smoke is 18 runs, ~100-180 s; this is 2 runs), repeated
  `--table3-repeats` times (default 2).
- sfml_speedup / sfml_floor: benchmarks/test_sfml_benchmark.py's goals, measured by its own
  functions: Markov / SFML interleaved, lowest of its rounds >= 325 (paper 000), and the
  300 x 400 SFML update's upper quartile <= 1.5 numpy floors timed next to it; judged on
  CPU time as the benchmark is, the same rounds' wall-time figures and verdicts in `extra`.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
LOADS = ("ambient", "burner")
GATES = ("twin", "markov", "table3", "sfml")


class Burner:
    """One process burning a core for the duration of a `with`, killed by its pid after."""

    def __enter__(self):
        self.proc = subprocess.Popen([sys.executable, "-c", "while True: pass"])
        return self

    def __exit__(self, *exc):
        self.proc.kill()
        self.proc.wait()


def _compare_check(rows, of: str):
    """The compare_expect check the sweep appended to row `of` (its source names the other)."""
    row = next(r for r in rows if r.label == of)
    return next(c for c in row.checks if "(against" in c.source), row


def gate_twin():
    from harness.api import load_scenario, run_scenario
    result = run_scenario(load_scenario(ROOT / "scenarios" / "corridor_twin_speed.yaml"), seed=0)
    m = result.metrics
    return [("twin", result.verdict, m.get("twin_real_time_factor_normalised", math.nan),
             {"raw_rtf": m.get("twin_real_time_factor", math.nan), "ratio": m.get("twin_step_time_ratio", math.nan)})]


def gate_markov():
    from harness.api import load_scenario, run_comparison
    rows = run_comparison(load_scenario(ROOT / "scenarios" / "paper000_markov_small.yaml"), jobs=1)
    check, sfml = _compare_check(rows, "SFML")
    markov = next(r for r in rows if r.label == "Markov")
    fraction = sfml.metrics["update_time_ratio"] / markov.metrics["update_time_ratio"]
    return [("markov", check.ok, fraction, {"markov_over_sfml": 1.0 / fraction})]


def gate_table3(starts: int):
    from harness.api import load_scenario, run_comparison
    full = load_scenario(ROOT / "scenarios" / "paper001_table3_global_smoke.yaml")
    keep = {"AMCL 5000", "Text-MCL 100"}
    scenario = dataclasses.replace(
        full, variants=tuple(v for v in full.variants if v.label in keep),
        across=tuple(c for c in full.across if {c.of, c.other} <= keep),
        start=dataclasses.replace(full.start, poses=full.start.poses[:starts]))
    rows = run_comparison(scenario, seeds=1, jobs=1)
    check, text = _compare_check(rows, "Text-MCL 100")
    amcl = next(r for r in rows if r.label == "AMCL 5000")
    return [("table3", check.ok, text.metrics["update_time_ratio"] / amcl.metrics["update_time_ratio"],
             {"text_mcl": text.metrics["update_time_ratio"], "amcl_5000": amcl.metrics["update_time_ratio"]})]


class SfmlGates:
    """benchmarks/test_sfml_benchmark.py's two goals, its fixtures built once."""

    def __init__(self) -> None:
        from benchmarks import test_sfml_benchmark as b
        from benchmarks.grid_setup import corridor_grid_and_scan, prepared_markov, render_scan
        from twin.robots import robot_profile
        self.b = b
        grid, self.scan, _ = corridor_grid_and_scan()
        self.markov, _ = prepared_markov(grid, self.scan)
        self.sfml, _ = b._prepared_sfml(grid, self.scan)
        paper = b.synthetic_building()
        self.paper_scan = render_scan(paper, b.PAPER_TRUE_LASER_POSE, robot_profile("kara").lidar,
                                      np.random.default_rng(0))
        self.paper_sfml, _ = b._prepared_sfml(paper, self.paper_scan)

    def __call__(self):
        b, sfml, markov, scan = self.b, self.sfml, self.markov, self.scan
        speedups = b.interleaved_ratios(lambda: sfml.update(scan), lambda: sfml.initialize(None),
                                        lambda: markov.update(scan), lambda: markov.initialize(None),
                                        b.INTERLEAVED_ROUNDS, b.INTERLEAVED_SFML)
        table, w, out = b._floor_work(self.paper_sfml)
        paper, paper_scan = self.paper_sfml, self.paper_scan
        floors = b.interleaved_ratios(lambda: np.matmul(table, w, out=out), lambda: None,
                                      lambda: paper.update(paper_scan), lambda: paper.initialize(None),
                                      b.SFML_ROUNDS)
        # judged on CPU time, as the benchmark's goals; the wall-time figures of the same rounds beside
        q3, q3_wall = (float(np.percentile(floors[k], 75)) for k in ("cpu", "wall"))
        low, low_wall = float(speedups["cpu"].min()), float(speedups["wall"].min())
        return [("sfml_speedup", bool(low >= b.SPEEDUP_GOAL), low,
                 {"median": float(np.median(speedups["cpu"])), "wall_min": low_wall,
                  "wall_median": float(np.median(speedups["wall"])), "wall_passed": float(low_wall >= b.SPEEDUP_GOAL)}),
                ("sfml_floor", bool(q3 <= b.FLOOR_RATIO_GOAL), q3,
                 {"median": float(np.median(floors["cpu"])), "wall_q3": q3_wall,
                  "wall_median": float(np.median(floors["wall"])), "wall_passed": float(q3_wall <= b.FLOOR_RATIO_GOAL)})]


GOALS = {"twin": "twin_real_time_factor_normalised >= 50",
         "markov": "SFML / Markov update_time_ratio < 0.05",
         "table3": "Text-MCL 100 / AMCL 5000 update_time_ratio < 1",
         "sfml_speedup": "Markov / SFML, lowest round >= 325",
         "sfml_floor": "SFML 300 x 400 update, q3 <= 1.5 floors"}


def summarise(records: list[dict]) -> list[dict]:
    out = []
    for gate in GOALS:
        for load in LOADS:
            rs = [r for r in records if r["gate"] == gate and r["load"] == load]
            if not rs:
                continue
            fig = np.array([r["figure"] for r in rs], float)
            loads = [r["load_average"] for r in rs]
            row = {"gate": gate, "goal": GOALS[gate], "load": load, "runs": len(rs),
                   "failures": sum(not r["passed"] for r in rs), "median": float(np.nanmedian(fig)),
                   "min": float(np.nanmin(fig)), "max": float(np.nanmax(fig)),
                   "load_average": (min(loads), max(loads))}
            if gate == "twin":
                raw = np.array([r["extra"]["raw_rtf"] for r in rs], float)
                row["raw_rtf"] = (float(np.nanmin(raw)), float(np.nanmedian(raw)), float(np.nanmax(raw)))
            if gate.startswith("sfml"):
                row["wall_failures"] = sum(not r["extra"]["wall_passed"] for r in rs)
            out.append(row)
    return out


def print_table(rows: list[dict]) -> None:
    print(f"{'gate':13} {'goal':45} {'load':8} {'runs':>4} {'fail':>4} {'median':>9} {'min':>9} {'max':>9}  load avg")
    for r in rows:
        extra = (f"   raw RTF {r['raw_rtf'][1]:.1f} ({r['raw_rtf'][0]:.1f}-{r['raw_rtf'][2]:.1f})"
                 if "raw_rtf" in r else f"   wall time: {r['wall_failures']} failures" if "wall_failures" in r else "")
        print(f"{r['gate']:13} {r['goal']:45} {r['load']:8} {r['runs']:4d} {r['failures']:4d} {r['median']:9.4g} "
              f"{r['min']:9.4g} {r['max']:9.4g}  {r['load_average'][0]:.1f}-{r['load_average'][1]:.1f}{extra}")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeats", type=int, default=10, help="runs of each gate under each load (default 10)")
    ap.add_argument("--table3-repeats", type=int, default=2, help="runs of the table3 gate under each load (default 2)")
    ap.add_argument("--table3-starts", type=int, default=1, help="starts of the Table 3 smoke swept (default 1: L01)")
    ap.add_argument("--gates", default=",".join(GATES), help=f"comma-separated, of {', '.join(GATES)}")
    ap.add_argument("--loads", default=",".join(LOADS), help=f"comma-separated, of {', '.join(LOADS)}")
    ap.add_argument("--json", type=Path, help="write every run's record and the summary here")
    args = ap.parse_args(argv)
    gates, loads = args.gates.split(","), args.loads.split(",")
    for name, chosen, allowed in (("--gates", gates, GATES), ("--loads", loads, LOADS)):
        bad = [g for g in chosen if g not in allowed]
        if bad:
            ap.error(f"{name}: unknown {', '.join(bad)}; allowed: {', '.join(allowed)}")
    from harness.threads import limit_threads
    limit_threads()
    from twin.quiet import quiet_stdout  # PyBullet's banner would interleave the lines

    runners = {"twin": gate_twin, "markov": gate_markov, "table3": lambda: gate_table3(args.table3_starts)}
    if "sfml" in gates:
        runners["sfml"] = SfmlGates()
    records = []
    for gate in gates:
        repeats = args.table3_repeats if gate == "table3" else args.repeats
        for i in range(repeats):
            for load in loads:
                with Burner() if load == "burner" else _Nothing():
                    with quiet_stdout():
                        results = runners[gate]()
                    load_average = os.getloadavg()[0]
                for name, passed, figure, extra in results:
                    records.append({"gate": name, "load": load, "repeat": i, "passed": bool(passed),
                                    "figure": figure, "extra": extra, "load_average": load_average})
                    print(f"{name} {load} #{i + 1}: {'pass' if passed else 'FAIL'} {figure:.4g} "
                          f"{json.dumps({k: round(v, 4) for k, v in extra.items()})} load {load_average:.1f}",
                          flush=True)
    rows = summarise(records)
    print()
    print_table(rows)
    if args.json:
        args.json.write_text(json.dumps({"records": records, "summary": rows}, indent=1))
    return 0


class _Nothing:
    def __enter__(self):
        return self

    def __exit__(self, *exc):
        return None


if __name__ == "__main__":
    sys.exit(main())
