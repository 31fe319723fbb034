"""Shared plumbing for the twin's benchmarks: a registry of results and the end-of-run table.

Every benchmark test calls the `record` fixture after it has been measured. A group holds
one baseline (an engine floor measured in the same run) and the items measured against it;
at session end a table prints each item's median, its group baseline's median, the ratio
of the two (the number that survives a noisy shared machine) and the goal, if the issue
set one, with whether it is met. Goals are reported, never asserted.

A ratio is normally median / baseline median. When both sides state how much simulated
time they covered (`extra_info["sim_time_s"]`), it is taken per simulated second instead,
so a demo run and a baseline that simulated a slightly different duration still compare
like for like.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any
from collections.abc import Callable

import pytest


@dataclass
class Result:
    group: str
    label: str
    baseline: bool
    median: float | None  # s; None when benchmarks were disabled (no stats)
    extra: dict[str, Any] = field(default_factory=dict)
    goal: str = ""
    met: bool | None = None


_RESULTS: list[Result] = []


def _per_sim_second(r: Result) -> float | None:
    t = r.extra.get("sim_time_s")
    return t if isinstance(t, (int, float)) and t > 0 else None


def ratio(item: Result, base: Result | None) -> float | None:
    if base is None or item.median is None or base.median is None or base.median <= 0:
        return None
    ti, tb = _per_sim_second(item), _per_sim_second(base)
    if ti is not None and tb is not None:
        return (item.median / ti) / (base.median / tb)
    return item.median / base.median


def _baseline_of(group: str) -> Result | None:
    for r in _RESULTS:
        if r.group == group and r.baseline:
            return r
    return None


@pytest.fixture
def record(benchmark):
    """record(label, baseline=False, goal="", check=None) after the benchmark has run.

    `check(median_s, extra_info) -> bool` decides whether `goal` is met; the answer is
    only reported. The group is the benchmark's own group, so the pytest-benchmark table
    and this one agree.
    """

    def _record(label: str, *, baseline: bool = False, goal: str = "",
                check: Callable[[float, dict], bool] | None = None) -> Result:
        stats = getattr(benchmark, "stats", None)
        median = stats.stats.median if stats is not None else None
        group = benchmark.group or "(no group)"
        met = check(median, benchmark.extra_info) if (check is not None and median is not None) else None
        result = Result(group, label, baseline, median, benchmark.extra_info, goal, met)
        if not baseline:
            r = ratio(result, _baseline_of(group))
            if r is not None:  # also lands in --benchmark-json output
                benchmark.extra_info["ratio_to_baseline"] = round(r, 3)
        _RESULTS.append(result)
        return result

    return _record


def _fmt_time(t: float | None) -> str:
    if t is None or not math.isfinite(t):
        return "-"
    if t >= 1.0:
        return f"{t:.2f} s"
    if t >= 1e-3:
        return f"{t * 1e3:.2f} ms"
    return f"{t * 1e6:.1f} us"


@pytest.hookimpl(trylast=True)
def pytest_terminal_summary(terminalreporter, exitstatus, config):
    if not _RESULTS:
        return
    rows = []
    for r in _RESULTS:
        if r.baseline:
            continue
        base = _baseline_of(r.group)
        q = ratio(r, base)
        met = "-" if r.met is None else ("yes" if r.met else "NO")
        rows.append((r.label, _fmt_time(r.median), _fmt_time(base.median if base else None),
                     "-" if q is None else f"{q:.1f}x", r.goal or "-", met))
    head = ("item", "median", "baseline median", "ratio", "goal", "met")
    widths = [max(len(str(row[i])) for row in rows + [head]) for i in range(len(head))]
    tw = terminalreporter
    tw.write_sep("-", "twin benchmarks: medians against baselines measured in this run")
    line = "  ".join(h.ljust(w) for h, w in zip(head, widths, strict=True))
    tw.write_line(line)
    tw.write_line("-" * len(line))
    for row in rows:
        tw.write_line("  ".join(str(c).ljust(w) for c, w in zip(row, widths, strict=True)))
    tw.write_line("")
    tw.write_line("baselines (per group):")
    for r in _RESULTS:
        if r.baseline:
            tw.write_line(f"  {r.group}: {r.label} = {_fmt_time(r.median)}")
    tw.write_line("ratios of whole runs are per simulated second; goals are reported, not asserted.")
