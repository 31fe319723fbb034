"""Run a scenario over every start location x seed in parallel processes.

Each run is its own process-level job (PyBullet clients do not cross processes); a run
that crashes is reported as crashed with its error and does not sink the sweep. The
table has the shape of paper 001's Table 3: one row per stack, so a scenario that
compares stacks (`compare:`) runs all of them over the same starts and seeds, in one
pool, and prints one table.

Before any run, every stack's localizer is built once on its map (`check_stacks`), so a
method or parameter the stack refuses is a ScenarioError naming the file, the stack and
the field. The workers are spawned processes, one job at a time each, so the sweep knows
which runs each one holds: a worker that dies fails those runs only ("worker died while
running ...") and a fresh worker takes the remaining runs. Stacks that see the same twin
(`share_groups`) are one job per start and seed, on one simulation (docs/sweeps.md).
SIGINT or SIGTERM stops the sweep: no further run starts, the workers are stopped, and the
finished runs come back with `interrupted` set (the verdict is FAIL). A worker exits when
the sweep's process is gone, SIGKILLed included (`die_with_parent`).
"""

from __future__ import annotations

import contextlib
import ctypes
import itertools
import math
import multiprocessing
import os
import re
import signal
import sys
import threading
import time
import traceback
from dataclasses import dataclass, field
from types import SimpleNamespace
from multiprocessing.connection import wait
from pathlib import Path

from harness.scenario.gates import SCHEMA, format_rate, rate_counts, wilson
from harness.scenario.json_numbers import finite, numbers
from harness.scenario.metrics import sweep_metrics
from harness.scenario.model import ENGINES, OPERATORS
from harness.scenario.stack_map import stack_grid
from harness.signals import SignalScope
from harness.threads import limit_threads
from harness.scenario.runner import Check, evaluate, may_share, run_scenario, run_shared, scan_height, start_locations
from stack.localizer import StackConfigError
from stack.registry import create_localizer
from twin.random_streams import stream

POLL_SECONDS = 0.1  # how often the sweep looks for a signal while it waits for its workers
PARENT_POLL_SECONDS = 0.5  # a worker's check for its parent where prctl(PR_SET_PDEATHSIG) is unavailable
PR_SET_PDEATHSIG = 1  # linux/prctl.h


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
    interrupted: int = 0  # the signal (SIGINT, SIGTERM) that stopped the sweep; 0: it ran to the end
    interruption: str = ""  # "interrupted after k of N runs (SIGINT)", the whole sweep's, on every row
    run_expectations: tuple = ()  # the row's expect.run (Expectation), for the JSON and the gates' directions
    seeds: int = 0  # the seeds swept

    @property
    def verdict(self) -> bool:
        return not self.interrupted and not self.failures and all(c.ok for c in self.checks)


def _load(path: str, loaded: dict | None):
    """The scenario of `path`; `loaded`: the ones this sweep's worker parsed already (a worker
    runs hundreds of runs of one file, and a Scenario is immutable)."""
    from harness.scenario.loader import load_scenario
    if loaded is None:
        return load_scenario(path)
    if path not in loaded:
        loaded[path] = load_scenario(path)
    return loaded[path]


def _one(path: str, label: str, start: str, seed: int, worlds=None, loaded: dict | None = None,
         tapes=None) -> SweepRun:
    """One run; `worlds` (twin.sim.WorldCache): the worker's built world, reused run to run;
    `loaded`: the worker's parsed scenario files (path -> Scenario), for this sweep; `tapes`
    (twin.tape.DriveTapes): the worker's recorded drives, replayed under other seeds. The
    twin's steps are timed only in a run that asserts a twin_* figure (its reference work
    costs 7-13 % of the stepping, for a figure nothing reads)."""
    try:
        scenario = _load(path, loaded)
        scenario = scenario.variant(label) if label else scenario
        return _sweep_run(start, seed, run_scenario(scenario, seed=seed, start=start, worlds=worlds,
                                                    twin_timing=scenario.asserts_twin_timing(), tapes=tapes))
    except Exception as err:  # a crashed run is data, not the end of the sweep
        return _crashed(start, seed, err)


def _group(path: str, labels: tuple[str, ...], start: str, seed: int, worlds=None,
           loaded: dict | None = None, tapes=None) -> list[SweepRun]:
    """The runs of the stacks `labels` at one start and seed, one per label: on one simulation
    when there are several (they share it: `share_groups`, runner.run_shared), else `_one`."""
    if len(labels) == 1:
        return [_one(path, labels[0], start, seed, worlds, loaded, tapes)]
    try:
        scenario = _load(path, loaded)
        variants = [scenario.variant(label) for label in labels]
        results = run_shared(variants, seed=seed, start=start, worlds=worlds,
                             twin_timing=any(v.asserts_twin_timing() for v in variants), tapes=tapes)
    except Exception as err:  # before any stack ran (or the twin failed): every run crashed on it
        return [_crashed(start, seed, err) for _ in labels]
    return [_crashed(start, seed, r) if isinstance(r, Exception) else _sweep_run(start, seed, r) for r in results]


def _sweep_run(start: str, seed: int, result) -> SweepRun:
    failed = [f"{c.metric} {'n/a' if c.measured is None else f'{c.measured:.4g}'} not {c.op} {c.expected:g}"
              for c in result.checks if not c.ok]
    return SweepRun(start, seed, result.metrics, result.verdict, failures=result.failures + failed)


def _crashed(start: str, seed: int, err: Exception) -> SweepRun:
    """A crashed run is data, not the end of the sweep: its error and where it was raised."""
    last = traceback.extract_tb(err.__traceback__)[-1]
    return SweepRun(start, seed, {"crashed": 1.0}, False,
                    f"{type(err).__name__}: {err} ({Path(last.filename).name}:{last.lineno})")


def share_groups(rows) -> list[tuple[str, ...]]:
    """The rows' labels in groups whose runs at a start and seed share one simulation (each
    row joins the first group whose first row it `may_share` with), in the rows' order."""
    groups: list[list] = []
    for row in rows:
        group = next((g for g in groups if may_share(g[0], row)), None)
        if group is None:
            groups.append([row])
        else:
            group.append(row)
    return [tuple(row.label for row in g) for g in groups]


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


def run_comparison(scenario, *, seeds: int | None = None, jobs: int = 2, on_done=None,
                   variant: str | None = None, engine=None, share: bool = True) -> list[SweepResult]:
    """Every compared stack (or the one stack, or the compared stack labelled `variant`) over
    every start x seed: one result per row. `engine` runs the runs (see `open_engine`); None:
    this machine's process pool with `jobs` workers, in this process when `jobs` <= 1.
    `share`: stacks whose runs see the same twin (`share_groups`) run on one simulation per
    start and seed (the same per-run metrics as apart, timing aside; docs/sweeps.md); False:
    every run simulates its own."""
    seeds = seeds or scenario.seeds
    wall0 = time.perf_counter()
    rows = [scenario.variant(variant)] if variant is not None else scenario.expand()
    check_stacks(scenario, rows)
    by_label = {row.label: row for row in rows}
    groups = share_groups(rows) if share else [(row.label,) for row in rows]
    # a job: the runs of a group's stacks at one start and seed; the groups' jobs taken in turn,
    # so cheap and dear stacks mix (the progress line's ETA assumes runs of one cost)
    per_group = [[(labels, start, seed) for start, seed in plan(by_label[labels[0]], seeds)] for labels in groups]
    work = [job for turn in itertools.zip_longest(*per_group) for job in turn if job is not None]
    total = sum(len(labels) for labels, _, _ in work)
    runs: dict[str, list[SweepRun]] = {row.label: [] for row in rows}
    done = 0

    def finished(label: str, run: SweepRun) -> None:
        nonlocal done
        runs[label].append(run)
        done += 1
        if on_done:
            on_done(run, done, total)

    engine = engine or LocalPool(jobs)
    jobs = engine.jobs
    with _StopSignals(raise_now=engine.in_process) as stop:
        try:
            engine.run(scenario, work, finished, stop)
        except _Interrupted:  # in-process: the run under way is dropped
            pass
    wall = time.perf_counter() - wall0
    interruption = (f"interrupted after {done} of {total} runs ({signal.Signals(stop.signum).name})"
                    if stop.signum else "")
    results = []
    for row in rows:
        row_runs = sorted(runs[row.label], key=lambda r: (r.seed, r.start))
        metrics = sweep_metrics([r.metrics for r in row_runs])
        params = row.stack.params
        particles = str(params.get("max_particles", params.get("particles", "-")))
        failures = sweep_failures(row.expect, row_runs) if row_runs or not stop.signum else []
        results.append(SweepResult(row.name, row.stack.method, particles, row_runs, metrics,
                                   evaluate(row.expect.sweep, metrics), row.label, wall, jobs,
                                   failures, stop.signum, interruption, tuple(row.expect.run), seeds))
    if variant is None:  # one stack swept alone has nothing to be compared with
        compare_stacks(scenario.across, results)
    return results


def compare_stacks(comparisons, results: list[SweepResult]) -> None:
    """compare_expect: each comparison is a check of the row of its stack `of`, measured on that
    row and expected from the row of `other` (times the factor)."""
    rows = {r.label: r for r in results}
    for c in comparisons:
        of, other = rows[c.of], rows[c.other]
        expected = c.times * other.metrics.get(c.metric, math.nan)
        measured = of.metrics.get(c.metric)
        ok = measured is not None and math.isfinite(measured) and math.isfinite(expected) \
            and OPERATORS[c.op](measured, expected)
        what = f"{c.times:g} x {c.other}'s" if c.times != 1 else f"{c.other}'s"
        of.checks.append(Check(c.metric, c.op, expected, measured, "", f"{c.source} (against {what})", bool(ok)))


def compare_runs(comparisons, results) -> None:
    """compare_expect on one run per stack (`twin run` of a `compare:` file): each stack's
    sweep metrics are those of its one run, and each comparison's check is appended to the
    checks of its stack's RunResult, so a comparison that fails fails the run's verdict."""
    compare_stacks(comparisons, [SimpleNamespace(label=r.label, metrics=sweep_metrics([r.metrics]), checks=r.checks)
                                 for r in results])


# --- engines: what runs the runs -------------------------------------------------------------------


class LocalPool:
    """The default engine: this machine's spawned worker processes, `jobs` of them (in this
    process when `jobs` <= 1). An engine has `jobs`, `in_process` and
    run(scenario, work, finished, stop): `work` is jobs (labels, start, seed), each the runs of
    those stacks at that start and seed (`_group`); it hands each finished (label, SweepRun)
    to `finished` as it comes and returns when all are done or `stop` has a signal."""

    def __init__(self, jobs: int = 2) -> None:
        self.jobs = jobs
        self.in_process = jobs <= 1

    def run(self, scenario, work: list, finished, stop: _StopSignals) -> None:
        if self.in_process:
            from twin.sim import WorldCache
            from twin.tape import DriveTapes
            with WorldCache() as worlds:
                loaded: dict = {}
                tapes = DriveTapes()
                for labels, start, seed in work:
                    for label, run in zip(labels, _group(str(scenario.path), labels, start, seed, worlds, loaded,
                                                         tapes), strict=True):
                        finished(label, run)
        else:
            _run_in_workers(str(scenario.path), work, self.jobs, finished, stop)


def open_engine(name: str, *, jobs: int = 2, address: str | None = None):
    """A context manager holding the engine called `name` (one of ENGINES): 'local', the
    process pool; 'ray', Ray tasks on the cluster at `address` (None: a local Ray instance
    with `jobs` CPUs; harness/scenario/ray_engine.py, the optional extra `ray`)."""
    if name == "local":
        if address is not None:
            raise ValueError(f"address {address!r}: only the ray engine connects to a cluster")
        return contextlib.nullcontext(LocalPool(jobs))
    if name == "ray":
        from harness.scenario.ray_engine import ray_engine
        return ray_engine(address, jobs=jobs)
    raise ValueError(f"engine {name!r}: must be one of {', '.join(ENGINES)}")


# --- every stack checked before any run ------------------------------------------------------------
def check_stacks(scenario, rows) -> None:
    """Build each row's localizer once, on its map, before any run: a method or parameter the
    stack refuses (StackConfigError) becomes a ScenarioError naming the file, the line, the
    stack and the field (`compare[i].stack.params.NAME`), instead of crashing every run of
    that stack after the other stacks have run. `scenario` is the file's (for `compare[i]`)."""
    field_paths = {v.label: v.field_path for v in scenario.variants}
    for row in rows:
        try:
            create_localizer(row.stack.method, _stack_map(row), row.stack.params, stream(0, "stack"))
        except StackConfigError as err:
            raise _located(row, field_paths.get(row.label, ""), str(err)) from None


def _stack_map(row):
    """The map a run of `row` hands its stack (as harness.scenario.runner.run_scenario makes it),
    on the floor of its first start that exists, else the scenario's floor."""
    world = row.world.build()
    profile, _ = row.robot.build()
    wanted = [f for _, _, f in start_locations(row, 0)] + [row.world.floor]
    floor = next((f for f in wanted if f in world.floors), world.floors[0])
    laser_height = scan_height(profile, row.stack.scan_topic)
    return stack_grid(row, world, floor, laser_height)


def _located(row, field_path: str, message: str):
    """'stack.params.NAME: problem' from the stack -> the scenario's error at compare[i].stack.params.NAME."""
    m = re.match(r"(stack(?:\.\w+)+):?\s+(.*)", message, re.DOTALL)
    name, problem = (m.group(1), m.group(2)) if m else ("stack", message)
    where = f"{field_path}.{name}" if field_path else name
    who = f"stack {row.label!r} (method {row.stack.method}): " if row.label else ""
    return row.error(where, f"{who}{problem}")


# --- signals -----------------------------------------------------------------------------------------
class _Interrupted(BaseException):
    """Raised by the signal handler when the runs are in this process (--jobs 1)."""


class _StopSignals(SignalScope):
    """For the duration of a sweep, SIGINT and SIGTERM stop it: the first one is recorded in
    `signum` (and raised as _Interrupted when `raise_now`, to stop an in-process run); later
    ones are ignored while the sweep stops. Outside the main thread nothing is installed."""

    def __init__(self, raise_now: bool) -> None:
        super().__init__()
        self.raise_now = raise_now
        self.signum = 0

    def _handler(self, signum, frame) -> None:
        if self.signum:
            return
        self.signum = signum
        if self.raise_now:
            raise _Interrupted(signum)


@contextlib.contextmanager
def _sigint_ignored_by_children():
    """Start a worker with SIGINT ignored (an ignored disposition survives exec, a handler
    does not): a terminal's Ctrl-C goes to the whole process group, and the sweep, not each
    worker, decides what it stops. SIGINT is blocked meanwhile, so one arriving now reaches
    the sweep's handler afterwards instead of being lost (Linux keeps a blocked signal pending)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    mask = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
    handler = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, handler)
        signal.pthread_sigmask(signal.SIG_SETMASK, mask)


# --- workers -----------------------------------------------------------------------------------------
def die_with_parent(parent_pid: int, *, prctl: bool = True) -> None:
    """Make this process exit as soon as `parent_pid` (the sweep) is gone, SIGKILLed included.
    On Linux the kernel sends SIGKILL (prctl PR_SET_PDEATHSIG; "parent" is the thread that
    started us, the sweep's); elsewhere, or when that fails, a thread compares os.getppid()
    with `parent_pid` every PARENT_POLL_SECONDS."""
    if not (prctl and sys.platform.startswith("linux") and _set_pdeathsig()):
        threading.Thread(target=_watch_parent, args=(parent_pid,), daemon=True, name="watch-parent").start()
    if os.getppid() != parent_pid:  # it died before we asked
        os._exit(1)


def _set_pdeathsig() -> bool:
    try:
        return ctypes.CDLL(None, use_errno=True).prctl(PR_SET_PDEATHSIG, int(signal.SIGKILL), 0, 0, 0) == 0
    except (OSError, AttributeError):
        return False


def _watch_parent(parent_pid: int) -> None:
    while os.getppid() == parent_pid:
        time.sleep(PARENT_POLL_SECONDS)
    os._exit(1)


def _worker(conn, parent_pid: int) -> None:
    """A sweep worker: runs each job it is sent, one at a time, until the sweep closes the pipe."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    die_with_parent(parent_pid)
    limit_threads()  # one worker per core, one thread each
    from twin.sim import WorldCache
    from twin.tape import DriveTapes
    loaded: dict = {}  # the scenario file is parsed once, not every run
    tapes = DriveTapes()  # a scripted drive is simulated once, its other seeds replay it
    with WorldCache() as worlds:  # the world is built once, not every run
        while True:
            try:
                job = conn.recv()
            except EOFError:
                return
            conn.send(_group(*job, worlds, loaded, tapes))


@dataclass
class _Worker:
    proc: multiprocessing.process.BaseProcess
    conn: multiprocessing.connection.Connection
    job: tuple[tuple[str, ...], str, int] | None = None  # (labels, start, seed) it is running
    ran: set = field(default_factory=set)  # the (labels, start) of the jobs it was given


def _start_worker(ctx) -> _Worker:
    here, there = ctx.Pipe()
    proc = ctx.Process(target=_worker, args=(there, os.getpid()), daemon=True, name="twin-sweep-worker")
    with _sigint_ignored_by_children():
        proc.start()
    there.close()  # the worker holds the only other end: its death is EOF here
    return _Worker(proc, here)


def _death(proc) -> str:
    proc.join(1.0)
    code = proc.exitcode
    if code is not None and code < 0:
        return f"killed by {signal.Signals(-code).name}"
    return f"exit code {code}"


def _run_in_workers(path: str, work: list, jobs: int, finished, stop: _StopSignals) -> None:
    """Hand the jobs to at most `jobs` spawned workers, one at a time each, until all are done
    or `stop` has a signal. A worker that dies fails only the runs it held; a fresh one
    replaces it while jobs remain. Jobs go in the queue's order (seed by seed), but of the
    first seed still queued a worker is given a job at a start it has run those stacks from
    before, if there is one: what it keeps between the runs of a start (a recorded drive,
    twin/tape.py) is then used, not made again, and what it keeps between the runs of a seed
    (a capture's noise, twin/camera.py) still is."""
    ctx = multiprocessing.get_context("spawn")
    queue = list(work)
    workers: list[_Worker] = []

    def give(w: _Worker) -> None:
        w.job = queue.pop(_pick(queue, w.ran))
        w.ran.add(w.job[:2])
        try:
            w.conn.send((path, *w.job))
        except OSError:  # it died idle: the job goes back, the death shows up as EOF below
            queue.insert(0, w.job)
            w.job = None

    try:
        while (queue or any(w.job for w in workers)) and not stop.signum:
            for w in workers:
                if w.job is None and queue:
                    give(w)
            while queue and len(workers) < jobs:
                workers.append(_start_worker(ctx))
                give(workers[-1])
            ready = wait([w.conn for w in workers], timeout=POLL_SECONDS)
            for w in [w for w in workers if w.conn in ready]:
                if stop.signum:
                    break
                try:
                    got = w.conn.recv()
                except (EOFError, OSError):  # the worker process died
                    workers.remove(w)
                    w.conn.close()
                    if w.job is None:
                        continue
                    labels, start, seed = w.job
                    why = f"worker died while running start {start} seed {seed} ({_death(w.proc)})"
                    got = [SweepRun(start, seed, {"crashed": 1.0}, False, why) for _ in labels]
                job, w.job = w.job, None
                for label, run in zip(job[0], got, strict=True):
                    finished(label, run)
    finally:
        _stop_workers(workers)


def _pick(queue: list, ran: set) -> int:
    """The index of the first job of the queue's first seed at a (labels, start) in `ran`, else 0."""
    for i, (labels, start, seed) in enumerate(queue):
        if seed != queue[0][2]:
            break
        if (labels, start) in ran:
            return i
    return 0


def _stop_workers(workers: list[_Worker]) -> None:
    """Idle workers leave when their pipe closes; busy ones (a stopped sweep) get SIGTERM,
    then SIGKILL if they are still there after 2 s."""
    for w in workers:
        w.conn.close()
        if w.job is not None:
            w.proc.terminate()
    for w in workers:
        w.proc.join(2.0)
        if w.proc.is_alive():
            w.proc.kill()
            w.proc.join()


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
    header = ("method", "particles", "iterations min / max / avg", "avg distance moved", "success (95 % Wilson)")
    kidnapped = any("recovery_rate" in r.metrics for r in results)
    if kidnapped:
        header += ("recovered after the kidnap (avg distance)",)
    jumped = any(r.metrics.get("total_wrong_jumps", 0) > 0 for r in results)
    if jumped:
        header += ("runs with wrong jumps (jumps)",)
    rows = []
    for r in results:
        m = r.metrics
        n = int(m["runs"])
        succ = round(m["success_rate"] * n)
        its = (f"{m['min_iterations']:.0f} / {m['max_iterations']:.0f} / {m['mean_iterations']:.0f}"
               if "min_iterations" in m else "- / - / -")
        dist = f"{m['mean_convergence_distance']:.2f} m" if "mean_convergence_distance" in m else "-"
        row = (r.label or r.method, r.particles, its, dist, format_rate(succ, n))
        if kidnapped:
            rate = m.get("recovery_rate", 0.0)
            far = f" ({m['mean_recovery_distance']:.2f} m)" if "mean_recovery_distance" in m else ""
            row += (f"{format_rate(round(rate * n), n)}{far}",)
        if jumped:
            rate = m.get("wrong_jump_rate", 0.0)
            row += (f"{format_rate(round(rate * n), n)} ({m.get('total_wrong_jumps', 0):.0f})",)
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
    if results[0].interruption:
        lines.append(results[0].interruption + ": the table holds the finished runs only")
    lines.append(f"verdict: {'PASS' if all(r.verdict for r in results) else 'FAIL'}")
    return "\n".join(lines)


def comparison_json(results: list[SweepResult]) -> dict:
    """The sweep as one JSON document of schema gates.SCHEMA (docs/json.md lists every field):
    numbers are JSON numbers; a value that is not finite is null, and an infinite one is named
    in the `infinite` object beside it with its sign (harness.scenario.json_numbers)."""
    first = results[0]
    return {"schema": SCHEMA, "scenario": first.scenario, "seeds": first.seeds,
            "wall_seconds": finite(first.wall_seconds), "jobs": first.jobs,
            "rows": [_row_json(r) for r in results],
            "interrupted": bool(first.interrupted), "interruption": first.interruption,
            "verdict": "pass" if all(r.verdict for r in results) else "fail"}


def _row_json(result: SweepResult) -> dict:
    from harness.scenario.report import METRIC_UNITS
    metrics, infinite = numbers(result.metrics)
    return {
        "label": result.label, "method": result.method,
        "particles": int(result.particles) if result.particles.isdigit() else None,
        "metrics": metrics, "infinite": infinite,
        "rates": {name: {"count": k, "of": n, "rate": k / n if n else None,
                         "ci95": list(wilson(k, n)) if n else None}
                  for name, (k, n) in rate_counts(result.metrics).items()},
        "expectations": [{"metric": c.metric, "op": c.op, "expected": finite(c.expected), "measured": finite(c.measured),
                          "unit": c.unit or METRIC_UNITS.get(c.metric, ""), "source": c.source, "ok": c.ok}
                         for c in result.checks],
        "run_expectations": [{"metric": e.metric, "op": e.op, "expected": e.value, "source": e.source}
                             for e in result.run_expectations],
        "runs": [_run_json(r) for r in result.runs],
        "failures": list(result.failures),
        "verdict": "pass" if result.verdict else "fail",
    }


def _run_json(run: SweepRun) -> dict:
    metrics, infinite = numbers(run.metrics)
    return {"start": run.start, "seed": run.seed, "verdict": "pass" if run.verdict else "fail", "error": run.error,
            "failures": list(run.failures), "metrics": metrics, "infinite": infinite}


