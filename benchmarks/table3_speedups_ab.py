"""Table 3's speed-ups measured A/B, interleaved (a loaded machine moves both halves alike).

Two modes:

    PYTHONPATH=. python benchmarks/table3_speedups_ab.py
        In one process: each run of the smoke sweep's stacks with the first round of speed-ups off
        (full-frame camera, a fresh world, the likelihood field rebuilt) and on (robot.camera_band as
        the file sets it, a reused world, the field cached), alternating which goes first.

    PYTHONPATH=. python benchmarks/table3_speedups_ab.py --against OTHER_TREE [--runs N] [--scenario FILE]
        This tree against another checkout (e.g. a worktree of main): one sweep worker per tree (a
        process each, its own imports, one thread, a reused world: what `twin sweep` runs), fed the
        same runs one after the other, alternating which tree goes first; each worker times its
        own run in CPU seconds (process_time), so set-up and imports are left out on both sides.
        A job is the runs of one group of stacks at a start and seed (this tree's share_groups:
        stacks on one simulation); each tree runs them as its sweep would.

Both print CPU seconds per run and compare each run's non-timing metrics (they must be equal).
"""

import argparse
import json
import os
import subprocess
import sys
import time
from dataclasses import replace
from pathlib import Path

SCENARIO = "scenarios/paper001_table3_global_smoke.yaml"
LABELS = ("AMCL 500", "AMCL 5000", "Text-MCL 100")
RUNS = (("L01", 0), ("L20", 1))


def in_process() -> None:
    import stack.amcl.likelihood_field as likelihood_field
    from harness.scenario.loader import load_scenario
    from harness.scenario.metrics import TIMING_METRICS
    from harness.scenario.runner import run_scenario
    from harness.threads import limit_threads
    from twin.sim import WorldCache

    limit_threads()  # one thread, as a sweep worker
    sc = load_scenario(SCENARIO)
    times: dict[str, list] = {"off": [], "on": []}
    same = 0
    with WorldCache() as worlds:
        run_scenario(sc.variant(LABELS[0]), seed=5, start="L10", worlds=worlds)  # a worker's first run builds it
        for i, (label, (start, seed)) in enumerate((label, run) for label in LABELS for run in RUNS):
            row = sc.variant(label)
            metrics = {}
            for mode in ("off", "on") if i % 2 else ("on", "off"):
                if mode == "off":
                    likelihood_field._FIELDS.clear()
                    scenario, kept = replace(row, robot=replace(row.robot, camera_band=None)), None
                else:
                    scenario, kept = row, worlds
                cpu, wall = time.process_time(), time.perf_counter()
                result = run_scenario(scenario, seed=seed, start=start, worlds=kept)
                times[mode].append((label, time.process_time() - cpu, time.perf_counter() - wall))
                metrics[mode] = {k: v for k, v in result.metrics.items() if k not in TIMING_METRICS}
            same += metrics["on"] == metrics["off"]
            print(f"{label} {start} seed {seed}: {'identical' if metrics['on'] == metrics['off'] else 'DIFFER'}, "
                  f"CPU off {times['off'][-1][1]:.2f} s, on {times['on'][-1][1]:.2f} s", flush=True)
    for label in LABELS:
        off, on = (sum(c for lab, c, _ in times[m] if lab == label) for m in ("off", "on"))
        print(f"{label}: CPU off {off:.2f} s, on {on:.2f} s, on / off {on / off:.3f}")
    off, on = (sum(c for _, c, _ in times[m]) for m in ("off", "on"))
    woff, won = (sum(w for _, _, w in times[m]) for m in ("off", "on"))
    print(f"all: CPU off {off:.2f} s, on {on:.2f} s, on / off {on / off:.3f}; wall off {woff:.1f} s, on {won:.1f} s, "
          f"on / off {won / woff:.3f}; {same} of {len(LABELS) * len(RUNS)} runs identical")


def worker() -> None:
    """`--worker`: a sweep worker of this tree, reading JSON jobs [scenario, labels, start, seed] from
    stdin and writing {cpu, wall, metrics, errors} lines to stdout (metrics and errors per label).
    A tree whose sweep shares simulations (`_group`) runs the labels as its sweep does; an older
    tree runs them one after the other (`_one`), as its sweep does."""
    import harness.scenario.sweep as sweep
    from harness.scenario.metrics import TIMING_METRICS
    from harness.threads import limit_threads
    from twin.sim import WorldCache

    limit_threads()
    out = os.fdopen(os.dup(1), "w")
    os.dup2(2, 1)  # PyBullet and friends print to fd 1: keep the protocol's stream clean
    import inspect
    loaded: dict = {}
    kept = {"loaded": loaded} if "loaded" in inspect.signature(sweep._one).parameters else {}  # as the tree's worker
    with WorldCache() as worlds:
        for line in sys.stdin:
            path, labels, start, seed = json.loads(line)
            cpu, wall = time.process_time(), time.perf_counter()
            if hasattr(sweep, "_group"):
                runs = sweep._group(path, tuple(labels), start, seed, worlds, **kept)
            else:
                runs = [sweep._one(path, label, start, seed, worlds, **kept) for label in labels]
            cpu, wall = time.process_time() - cpu, time.perf_counter() - wall
            metrics = [{k: v for k, v in run.metrics.items() if k not in TIMING_METRICS} for run in runs]
            out.write(json.dumps({"cpu": cpu, "wall": wall, "metrics": metrics, "errors": [r.error for r in runs]})
                      + "\n")
            out.flush()


def against(other: str, scenario: str, runs: int | None) -> None:
    from harness.scenario.loader import load_scenario
    from harness.scenario.sweep import plan, share_groups

    here = str(Path(__file__).resolve().parent.parent)
    trees = {"this": here, "other": str(Path(other).resolve())}
    sc = load_scenario(scenario)
    groups = share_groups(sc.expand())  # this tree's: the other runs a group's labels as its sweep does
    jobs = [(scenario, labels, start, seed)  # each tree's own file (relative: cwd is the tree)
            for labels in groups for start, seed in plan(sc, sc.seeds)]
    if runs is not None:  # an even spread over the groups
        jobs = [j for g in groups for j in [j for j in jobs if j[1] == g][:runs]]
    procs = {}
    for name, tree in trees.items():
        env = dict(os.environ, PYTHONPATH=tree)
        procs[name] = subprocess.Popen([sys.executable, str(Path(here, "benchmarks", Path(__file__).name)), "--worker"],
                                       cwd=tree, env=env, stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)

    def one(name: str, job) -> dict:
        proc = procs[name]
        proc.stdin.write(json.dumps(job) + "\n")
        proc.stdin.flush()
        return json.loads(proc.stdout.readline())

    for name in trees:  # each worker's first run builds its world and imports: not timed
        one(name, jobs[0])
    cpu = {name: {} for name in trees}
    same = 0
    try:
        for i, job in enumerate(jobs):
            got = {name: one(name, job) for name in (("this", "other") if i % 2 else ("other", "this"))}
            what = " + ".join(job[1])
            for name in trees:
                cpu[name].setdefault(what, []).append(got[name]["cpu"])
            equal = got["this"]["metrics"] == got["other"]["metrics"] and not any(got["this"]["errors"])
            same += equal
            print(f"{what} {job[2]} seed {job[3]}: {'identical' if equal else 'DIFFER'}, CPU other "
                  f"{got['other']['cpu']:.2f} s, this {got['this']['cpu']:.2f} s", flush=True)
            if not equal:
                print(f"  other {got['other']}\n  this  {got['this']}", flush=True)
    finally:
        for proc in procs.values():
            proc.stdin.close()
            proc.wait()
    for label in cpu["this"]:
        a, b = sum(cpu["other"][label]), sum(cpu["this"][label])
        n = len(cpu["this"][label])
        print(f"{label}: {n} jobs (a start x seed each), CPU per job other {a / n:.3f} s, this {b / n:.3f} s, "
              f"this / other {b / a:.3f}")
    a, b = (sum(sum(v) for v in cpu[name].values()) for name in ("other", "this"))
    print(f"all: CPU other {a:.2f} s, this {b:.2f} s, this / other {b / a:.3f}; {same} of {len(jobs)} jobs identical; "
          f"load average {os.getloadavg()[0]:.2f}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--against", metavar="TREE", help="another checkout to compare this tree with")
    ap.add_argument("--scenario", default=SCENARIO)
    ap.add_argument("--runs", type=int, help="runs per stack (default: all of the scenario's)")
    ap.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.worker:
        worker()
    elif args.against:
        against(args.against, args.scenario, args.runs)
    else:
        in_process()


if __name__ == "__main__":
    main()
