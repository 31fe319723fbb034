"""Run a scenario over every start location x seed in parallel processes.

Each run is its own process-level job (PyBullet clients do not cross processes); a run
that crashes is reported as crashed with its error and does not sink the sweep. The
table has the shape of paper 001's Table 3: one row per stack, so a scenario that
compares stacks (`compare:`) runs all of them over the same starts and seeds, in one
pool, and prints one table.
"""

from __future__ import annotations

import concurrent.futures as futures
import math
import multiprocessing
import time
import traceback
from dataclasses import dataclass, field
from pathlib import Path

from harness.scenario.metrics import sweep_metrics
from harness.scenario.runner import Check, evaluate, run_scenario, start_locations


@dataclass
class SweepRun:
    start: str
    seed: int
    metrics: dict = field(default_factory=dict)
    verdict: bool = False
    error: str | None = None
    failures: list[str] = field(default_factory=list)  # why the run failed: its checks, a cut script, ...


@dataclass
class SweepResult:
    scenario: str
    method: str
    particles: str
    runs: list[SweepRun]
    metrics: dict
    checks: list[Check]
    label: str = ""  # the compared stack's label, in a comparison
    wall_seconds: float = float("nan")  # the whole sweep's (every row's) wall time
    jobs: int = 1
    failures: list[str] = field(default_factory=list)  # why the sweep fails besides its own checks

    @property
    def verdict(self) -> bool:
        return not self.failures and all(c.ok for c in self.checks)


def _one(path: str, label: str, start: str, seed: int) -> SweepRun:
    from harness.scenario.loader import load_scenario
    try:
        scenario = load_scenario(path)
        result = run_scenario(scenario.variant(label) if label else scenario, seed=seed, start=start)
        failed = [f"{c.metric} {'n/a' if c.measured is None else f'{c.measured:.4g}'} not {c.op} {c.expected:g}"
                  for c in result.checks if not c.ok]
        return SweepRun(start, seed, result.metrics, result.verdict, failures=result.failures + failed)
    except Exception as err:  # a crashed run is data, not the end of the sweep
        last = traceback.extract_tb(err.__traceback__)[-1]
        return SweepRun(start, seed, {"crashed": 1.0}, False,
                        f"{type(err).__name__}: {err} ({Path(last.filename).name}:{last.lineno})")


def plan(scenario, seeds: int) -> list[tuple[str, int]]:
    jobs = []
    for seed in range(seeds):
        for name, _, _ in start_locations(scenario, seed):
            jobs.append((name, seed))
    return jobs


def run_sweep(scenario, *, seeds: int | None = None, jobs: int = 2, on_done=None) -> SweepResult:
    """The sweep of a scenario that runs one stack."""
    if scenario.variants:
        raise ValueError(f"{scenario.path}: compares stacks; use run_comparison")
    return run_comparison(scenario, seeds=seeds, jobs=jobs, on_done=on_done)[0]


def run_comparison(scenario, *, seeds: int | None = None, jobs: int = 2, on_done=None) -> list[SweepResult]:
    """Every compared stack (or the one stack) over every start x seed: one result per row."""
    seeds = seeds or scenario.seeds
    wall0 = time.perf_counter()
    rows = scenario.expand()
    work = [(row.label, start, seed) for row in rows for start, seed in plan(row, seeds)]
    runs: dict[str, list[SweepRun]] = {row.label: [] for row in rows}
    done = 0

    def finished(label: str, run: SweepRun) -> None:
        nonlocal done
        runs[label].append(run)
        done += 1
        if on_done:
            on_done(run, done, len(work))

    if jobs <= 1:
        for label, start, seed in work:
            finished(label, _one(str(scenario.path), label, start, seed))
    else:
        ctx = multiprocessing.get_context("spawn")
        with futures.ProcessPoolExecutor(max_workers=jobs, mp_context=ctx) as pool:
            pending = {pool.submit(_one, str(scenario.path), *job): job for job in work}
            for fut in futures.as_completed(pending):
                label, start, seed = pending[fut]
                try:
                    run = fut.result()
                except Exception as err:  # the worker process itself died
                    run = SweepRun(start, seed, {"crashed": 1.0}, False, f"worker died: {err}")
                finished(label, run)
    wall = time.perf_counter() - wall0
    results = []
    for row in rows:
        row_runs = sorted(runs[row.label], key=lambda r: (r.seed, r.start))
        metrics = sweep_metrics([r.metrics for r in row_runs])
        params = row.stack.params
        particles = str(params.get("max_particles", params.get("particles", "-")))
        results.append(SweepResult(row.name, row.stack.method, particles, row_runs, metrics,
                                   evaluate(row.expect.sweep, metrics), row.label, wall, jobs,
                                   sweep_failures(row.expect, row_runs)))
    return results


def sweep_failures(expect, runs: list[SweepRun]) -> list[str]:
    """The sweep's own verdict rules: a crashed run fails the sweep; every run must pass
    expect.run (and be judgeable: script finished, events fired) unless the scenario
    states the pass rate it allows (expect.min_run_pass_rate, with its source)."""
    out = []
    n = len(runs)
    crashed = [r for r in runs if r.error]
    if crashed:
        out.append(f"{len(crashed)} of {n} runs crashed")
    failed = [r for r in runs if not r.error and not r.verdict]
    allowed = expect.min_run_pass_rate
    passed = n - len(crashed) - len(failed)
    if failed and (allowed is None or passed < allowed.value * n):
        first = failed[0]
        rule = ("every run must pass" if allowed is None
                else f"at least {100 * allowed.value:.1f} % must pass [{allowed.source}]")
        out.append(f"{len(failed)} of {n} runs failed ({rule}); first: start {first.start} seed {first.seed}: "
                   + "; ".join(first.failures or ["verdict fail"]))
    if n == 0:
        out.append("no runs: the sweep has no start locations or seeds")
    return out


def format_sweep(result: SweepResult) -> str:
    return format_comparison([result])


def format_comparison(results: list[SweepResult]) -> str:
    """One table, a row per stack, then each row's crashed runs and expectations."""
    header = ("method", "particles", "iterations min / max / avg", "avg distance moved", "success")
    kidnapped = any("recovery_rate" in r.metrics for r in results)
    if kidnapped:
        header += ("recovered after the kidnap (avg distance)",)
    rows = []
    for r in results:
        m = r.metrics
        n = int(m["runs"])
        succ = round(m["success_rate"] * n)
        its = (f"{m['min_iterations']:.0f} / {m['max_iterations']:.0f} / {m['mean_iterations']:.0f}"
               if "min_iterations" in m else "- / - / -")
        dist = f"{m['mean_convergence_distance']:.2f} m" if "mean_convergence_distance" in m else "-"
        row = (r.label or r.method, r.particles, its, dist, f"{100 * m['success_rate']:.1f} % ({succ}/{n})")
        if kidnapped:
            rate = m.get("recovery_rate", 0.0)
            far = f", {m['mean_recovery_distance']:.2f} m" if "mean_recovery_distance" in m else ""
            row += (f"{100 * rate:.1f} % ({round(rate * n)}/{n}){far}",)
        rows.append(row)
    widths = [max(len(x) for x in col) for col in zip(header, *rows, strict=True)]
    first = results[0].metrics
    lines = [f"sweep {results[0].scenario}: {int(first['runs'])} runs"
             + (" per row" if len(results) > 1 else "") + ", "
             + "; ".join(f"{r.label + ': ' if r.label else ''}{int(r.metrics['crashed_runs'])} crashed, "
                         f"{int(r.metrics['converged_runs'])} converged" for r in results)
             + (f"; {results[0].wall_seconds:.0f} s wall with {results[0].jobs} job(s)"
                if math.isfinite(results[0].wall_seconds) else ""),
             " | ".join(h.ljust(w) for h, w in zip(header, widths, strict=True)),
             "-|-".join("-" * w for w in widths)]
    lines += [" | ".join(x.ljust(w) for x, w in zip(row, widths, strict=True)) for row in rows]
    starts = sorted({run.start for r in results for run in r.runs})
    if len(starts) > 1:  # paper 001 Table 2's shape: successful localizations per start location
        lines.append("successes per start location (of the seeds run):")
        for r in results:
            per = {s: [run for run in r.runs if run.start == s] for s in starts}
            cells = "  ".join(f"{s} {sum(run.metrics.get('success', 0.0) == 1.0 for run in rs)}/{len(rs)}"
                              for s, rs in per.items())
            lines.append(f"  {(r.label or r.method)}: {cells}")
    for r in results:
        who = f"[{r.label}] " if r.label else ""
        for run in r.runs:
            if run.error:
                lines.append(f"{who}crashed: start {run.start} seed {run.seed}: {run.error}")
            elif run.failures:
                lines.append(f"{who}failed: start {run.start} seed {run.seed}: {'; '.join(run.failures)}")
        lines += [f"{who}FAIL: {reason}" for reason in r.failures]
        for c in r.checks:
            measured = "n/a" if c.measured is None else f"{c.measured:.4g}"
            lines.append(f"{who}expect {c.metric} {c.op} {c.expected:g}: measured {measured}  [{c.source}]  "
                         f"{'PASS' if c.ok else 'FAIL'}")
    lines.append(f"verdict: {'PASS' if all(r.verdict for r in results) else 'FAIL'}")
    return "\n".join(lines)


def sweep_json(result: SweepResult) -> dict:
    from harness.scenario.report import _check_json, _json_number
    return {
        "scenario": result.scenario, "label": result.label, "method": result.method, "particles": result.particles,
        "wall_seconds": result.wall_seconds, "jobs": result.jobs,
        "metrics": {k: _json_number(v) for k, v in result.metrics.items()},
        "expectations": [_check_json(c) for c in result.checks],
        "runs": [{"start": r.start, "seed": r.seed, "verdict": "pass" if r.verdict else "fail", "error": r.error,
                  "failures": list(r.failures),
                  "metrics": {k: _json_number(v) for k, v in r.metrics.items()}} for r in result.runs],
        "failures": list(result.failures),
        "verdict": "pass" if result.verdict else "fail",
    }


def comparison_json(results: list[SweepResult]) -> dict:
    return {"scenario": results[0].scenario, "wall_seconds": results[0].wall_seconds, "jobs": results[0].jobs,
            "rows": [sweep_json(r) for r in results],
            "verdict": "pass" if all(r.verdict for r in results) else "fail"}
