"""Regression gates: a sweep against a baseline sweep saved as `twin sweep FILE --json`.

Per compared stack (matched by label), three kinds of figure (docs/sweeps.md, "Regression
gates", gives the reasons):

- rates (success_rate, recovery_rate, wrong_jump_rate, wrong_door_rate): the counts behind
  them in a one-sided Fisher exact test; a regression when p < alpha AND the rate is worse
  by more than `margin` (absolute, a fraction);
- accuracy metrics, one value per run (final_position_error, convergence_distance, ...): a
  one-sided Mann-Whitney U test in the worse direction; a regression when p < alpha AND
  Cliff's delta (the share of (new, old) run pairs where the new run is worse minus the
  share where it is better) exceeds `margin`;
- timing ratios (mean_update_time_ratio, a run's update time over reference work timed in
  the same run; the twin's step time ratio and normalised real-time factor): no test,
  since the runs of one sweep share one machine's load and are not independent; a
  regression when the new median is worse than the old median by more than
  `timing_margin` (relative) AND lies beyond the old runs' spread (Q3 + IQR, about two
  standard deviations above the median for normal noise), and only in a scenario that
  asserts the ratio (an expectation on it): elsewhere the update may be too cheap for its
  ratio to mean more than the machine's load, and the comparison is shown, not gated.

Which direction is worse comes from the metric's expectation in the scenario (its
operator), else from harness.scenario.model.BETTER; a metric with neither is not gated.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from harness.scenario.model import BETTER, RUN_METRICS

SCHEMA = "loc_twin.sweep/1"
DEFAULT_ALPHA = 0.05
DEFAULT_MARGIN = 0.05  # rates: 5 percentage points; ranks: Cliff's delta 0.05
DEFAULT_TIMING_MARGIN = 0.25  # timing ratios: a quarter of the old median (docs/sweeps.md: why)
EXACT_PERMUTATIONS = 20_000  # the rank test enumerates every split up to this many (C(n+m, m))
CI_LEVEL = 0.95  # the Wilson intervals the table and the JSON show
# rate -> the sweep metric that counts its trials (harness.scenario.metrics.sweep_metrics)
RATES = {"success_rate": "runs", "recovery_rate": "runs", "wrong_jump_rate": "runs",
         "wrong_door_rate": "converged_runs"}
TIMING = frozenset({"mean_update_time_ratio", "median_update_time_ratio", "p90_update_time_ratio",
                    "twin_step_time_ratio", "twin_real_time_factor_normalised"})
FLAGS = frozenset({"converged", "success", "wrong_door", "wrong_floor"})  # per-run 0/1: their rates are gated
RANKED = frozenset(RUN_METRICS) - FLAGS - TIMING  # the per-run metrics the rank test compares
_LOWER_OPS, _HIGHER_OPS = ("<=", "<"), (">=", ">")


class BaselineError(ValueError):
    """A baseline that cannot be compared with this sweep: the message names the file and field."""


# --- rates and their intervals ---------------------------------------------------------------------------
def rate_counts(metrics: dict) -> dict[str, tuple[int, int]]:
    """{rate: (count, trials)} of the rates a sweep's metrics hold (rate = count / trials exactly)."""
    out = {}
    for name, trials in RATES.items():
        if name in metrics and trials in metrics:
            n = int(metrics[trials])
            out[name] = (round(metrics[name] * n), n)
    return out


def wilson(k: int, n: int, level: float = CI_LEVEL) -> tuple[float, float] | None:
    if n <= 0:
        return None
    from scipy import stats  # imported when used: the twin's other commands do without it
    ci = stats.binomtest(k, n).proportion_ci(confidence_level=level, method="wilson")
    return float(ci.low), float(ci.high)


def format_rate(k: int, n: int) -> str:
    """'199/200, 97.2-99.9 %' (the 95 % Wilson interval)."""
    ci = wilson(k, n)
    if ci is None:
        return f"{k}/{n}"
    return f"{k}/{n}, {100 * ci[0]:.1f}-{100 * ci[1]:.1f} %"


# --- the baseline file -----------------------------------------------------------------------------------
def load_baseline(path: Path | str) -> dict:
    path = Path(path)
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except OSError as err:
        raise BaselineError(f"{path}: cannot read the baseline: {err.strerror or err}") from None
    except (UnicodeDecodeError, json.JSONDecodeError) as err:
        raise BaselineError(f"{path}: not a JSON sweep (twin sweep FILE --json): {err}") from None
    check_document(doc, str(path))
    return doc


def check_document(doc, where: str) -> None:
    """BaselineError naming `where` and the field unless `doc` is a sweep document of SCHEMA
    whose every field the gates read is there and of its type."""
    if not isinstance(doc, dict):
        raise BaselineError(f"{where}: not a sweep document (a JSON object from twin sweep FILE --json)")
    if doc.get("schema") != SCHEMA:
        found = f"{doc['schema']!r}" if "schema" in doc else "none (written before sweeps had a schema)"
        raise BaselineError(f"{where}: field 'schema': {found}; this twin compares {SCHEMA!r} documents: "
                            "write the baseline again with this version's twin sweep FILE --json")
    _typed(doc, "scenario", str, where)
    for i, row in enumerate(_typed(doc, "rows", list, where)):
        at = f"rows[{i}]"
        if not isinstance(row, dict):
            raise BaselineError(f"{where}: field '{at}': must be an object")
        for key, kind in (("label", str), ("method", str), ("metrics", dict), ("rates", dict), ("runs", list),
                          ("expectations", list), ("run_expectations", list)):
            _typed(row, key, kind, where, at)
        for name, rate in row["rates"].items():
            if not (isinstance(rate, dict) and all(isinstance(rate.get(k), int) for k in ("count", "of"))):
                raise BaselineError(f"{where}: field '{at}.rates.{name}': needs integers count and of")
        for j, run in enumerate(row["runs"]):
            if not isinstance(run, dict):
                raise BaselineError(f"{where}: field '{at}.runs[{j}]': must be an object")
            _typed(run, "metrics", dict, where, f"{at}.runs[{j}]")
            for name, value in run["metrics"].items():
                if value is not None and (isinstance(value, bool) or not isinstance(value, int | float)):
                    raise BaselineError(f"{where}: field '{at}.runs[{j}].metrics.{name}': must be a number or null, "
                                        f"got {value!r}")


def _typed(obj: dict, key: str, kind: type, where: str, at: str = ""):
    name = f"{at}.{key}" if at else key
    if key not in obj:
        raise BaselineError(f"{where}: field '{name}': missing")
    if not isinstance(obj[key], kind):
        raise BaselineError(f"{where}: field '{name}': must be a {kind.__name__}, got {type(obj[key]).__name__}")
    return obj[key]


# --- comparing -------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Finding:
    label: str
    metric: str
    test: str  # "Fisher exact", "Mann-Whitney U", "median vs spread"
    old: str
    new: str
    p: float | None  # None: the timing rule has no p-value
    regression: bool
    why: str  # the rule's numbers

    def line(self) -> str:
        p = "" if self.p is None else f", p = {self.p:.3g}"
        return f"REGRESSION: stack {self.label!r}, {self.metric}: {self.old} -> {self.new}{p} ({self.test}; {self.why})"


def compare(old: dict, new: dict, *, alpha: float = DEFAULT_ALPHA, margin: float = DEFAULT_MARGIN,
            timing_margin: float = DEFAULT_TIMING_MARGIN, baseline: str = "the baseline") -> list[Finding]:
    """Every gated figure of every row of `new` against the row of `old` with its label.
    BaselineError when `old` is another scenario's, an interrupted sweep, or lacks a stack."""
    check_document(new, "this sweep")
    match_baseline(old, new["scenario"], [(r["label"], r["method"]) for r in new["rows"]], baseline)
    old_rows = {r["label"]: r for r in old["rows"]}
    findings = []
    for row in new["rows"]:
        findings += compare_rows(old_rows[row["label"]], row, alpha=alpha, margin=margin, timing_margin=timing_margin)
    return findings


def match_baseline(old: dict, scenario: str, stacks: list[tuple[str, str]], baseline: str) -> None:
    """BaselineError unless `old` is a complete sweep document of `scenario` with a row for
    every (label, method) of `stacks` (a sweep checks this before its first run)."""
    check_document(old, baseline)
    if old["scenario"] != scenario:
        raise BaselineError(f"{baseline}: field 'scenario': the baseline is a sweep of {old['scenario']!r}, "
                            f"this sweep runs {scenario!r}")
    if old.get("interrupted"):
        raise BaselineError(f"{baseline}: field 'interrupted': the baseline sweep was stopped "
                            f"({old.get('interruption') or 'interrupted'}); save a complete sweep as the baseline")
    have = [r["label"] for r in old["rows"]]
    for label, method in stacks:
        if label not in have:
            raise BaselineError(f"{baseline}: field 'rows': no stack labelled {label!r} (method {method}); "
                                f"the baseline's stacks: {', '.join(repr(k) for k in have) or 'none'}")


def compare_rows(old: dict, new: dict, *, alpha: float, margin: float, timing_margin: float) -> list[Finding]:
    label = new["label"] or new["method"]
    better = directions(new)
    out = []
    for name in sorted(set(old["rates"]) & set(new["rates"])):
        if name in better:
            out.append(_rate_finding(label, name, old["rates"][name], new["rates"][name], better[name], alpha, margin))
    old_runs, new_runs = _run_values(old), _run_values(new)
    asserted = {e.get("metric") for e in [*new["expectations"], *new["run_expectations"]] if isinstance(e, dict)}
    for name in sorted(set(old_runs) & set(new_runs)):
        if name not in better:
            continue
        if name in TIMING:
            out.append(_timing_finding(label, name, old_runs[name], new_runs[name], better[name], timing_margin,
                                       gated=name in asserted))
        elif name in RANKED:
            out.append(_rank_finding(label, name, old_runs[name], new_runs[name], better[name], alpha, margin))
    return out


def directions(row: dict) -> dict[str, str]:
    """metric -> "lower" / "higher" (is better): the row's expectations' operators over BETTER."""
    out = dict(BETTER)
    for e in [*row["expectations"], *row["run_expectations"]]:
        op = e.get("op") if isinstance(e, dict) else None
        if op in _LOWER_OPS:
            out[e["metric"]] = "lower"
        elif op in _HIGHER_OPS:
            out[e["metric"]] = "higher"
    return out


def _run_values(row: dict) -> dict[str, np.ndarray]:
    """metric -> its values over the row's finished runs (null + the run's `infinite` flag -> +-inf;
    a null without it, NaN, is left out)."""
    values: dict[str, list[float]] = {}
    for run in row["runs"]:
        m, infinite = run["metrics"], run.get("infinite") or {}
        if m.get("crashed"):
            continue
        for name, v in m.items():
            if v is None:
                sign = infinite.get(name)
                if sign not in (1, -1):
                    continue
                v = sign * math.inf
            values.setdefault(name, []).append(float(v))
    return {k: np.asarray(v) for k, v in values.items()}


def _rate_finding(label, name, old, new, better, alpha, margin) -> Finding:
    (k0, n0), (k1, n1) = (old["count"], old["of"]), (new["count"], new["of"])
    shown_old, shown_new = format_rate(k0, n0), format_rate(k1, n1)
    if n0 == 0 or n1 == 0:
        return Finding(label, name, "Fisher exact", shown_old, shown_new, None, False, "no trials to compare")
    from scipy import stats
    good0, good1 = (k0, k1) if better == "higher" else (n0 - k0, n1 - k1)
    p = float(stats.fisher_exact([[good0, n0 - good0], [good1, n1 - good1]], alternative="greater").pvalue)
    worse = good0 / n0 - good1 / n1
    regression = p < alpha and worse > margin
    why = (f"{'higher' if better == 'lower' else 'lower'} by {100 * worse:.1f} points "
           f"{'>' if worse > margin else '<='} margin {100 * margin:.1f}, p {'<' if p < alpha else '>='} alpha {alpha:g}"
           if worse > 0 else "not worse")
    return Finding(label, name, "Fisher exact, one-sided", shown_old, shown_new, p, regression, why)


def _rank_finding(label, name, old, new, better, alpha, margin) -> Finding:
    unit = RUN_METRICS[name].unit
    shown_old, shown_new = _median_text(old, unit), _median_text(new, unit)
    from scipy import stats
    worse_side = "greater" if better == "lower" else "less"
    # new worse than old: larger for a lower-is-better metric
    diff = new[:, None] - old[None, :] if better == "lower" else old[None, :] - new[:, None]
    with np.errstate(invalid="ignore"):  # inf - inf: a tie
        delta = float(((diff > 0).sum() - (diff < 0).sum()) / diff.size)
    if np.array_equal(np.sort(old), np.sort(new)):
        p = 1.0  # the same values (a deterministic sweep of unchanged code)
    else:
        # small samples: the exact permutation distribution (scipy's normal approximation with
        # ties gives 3 tied runs against 3 a p of 0.03, below the exact 1/20); large: that approximation
        small = math.comb(new.size + old.size, old.size) <= EXACT_PERMUTATIONS
        method = stats.PermutationMethod(n_resamples=EXACT_PERMUTATIONS) if small else "auto"
        p = float(stats.mannwhitneyu(new, old, alternative=worse_side, method=method).pvalue)
    if not math.isfinite(p):
        p = 1.0
    regression = p < alpha and delta > margin
    why = (f"Cliff's delta {delta:+.2f} {'>' if delta > margin else '<='} margin {margin:g}, "
           f"p {'<' if p < alpha else '>='} alpha {alpha:g}")
    return Finding(label, name, "Mann-Whitney U, one-sided", shown_old, shown_new, p, regression, why)


def _timing_finding(label, name, old, new, better, timing_margin, *, gated: bool) -> Finding:
    shown_old, shown_new = _median_text(old, ""), _median_text(new, "")
    finite_old, finite_new = old[np.isfinite(old)], new[np.isfinite(new)]
    if not finite_old.size or not finite_new.size:
        return Finding(label, name, "median vs spread", shown_old, shown_new, None, False, "no finite values")
    q1, med, q3 = (float(v) for v in np.percentile(finite_old, [25, 50, 75]))
    now = float(np.median(finite_new))
    limit = spread_limit(q1, med, q3, timing_margin, better)
    regression = now > limit if better == "lower" else now < limit
    why = (f"new median {now:.4g} {'beyond' if regression else 'within'} {limit:.4g} "
           f"(old median {med:.4g} {'+' if better == 'lower' else '-'} {100 * timing_margin:.0f} %, "
           f"old Q1-Q3 {q1:.4g}-{q3:.4g} {'+' if better == 'lower' else '-'} IQR)")
    if not gated:
        why += "; not gated: the scenario asserts no expectation on it"
    return Finding(label, name, "median vs spread", shown_old, shown_new, None, bool(regression and gated), why)


def spread_limit(q1: float, median: float, q3: float, margin: float, better: str = "lower") -> float:
    """The timing rule's limit from the old figure's quartiles: a new median past it is a
    regression. Lower is better: past both median * (1 + margin) and Q3 + IQR (about two
    standard deviations above the median for normal noise); higher: mirrored."""
    iqr = q3 - q1
    if better == "lower":
        return max(median * (1 + margin), q3 + iqr)
    return min(median * (1 - margin), q1 - iqr)


def _median_text(values: np.ndarray, unit: str) -> str:
    med = float(np.median(values)) if values.size else math.nan
    return f"median {med:.4g}{' ' + unit if unit else ''} (n {values.size})"


def format_findings(findings: list[Finding], baseline: str, *, alpha: float, margin: float,
                    timing_margin: float) -> str:
    """Every compared figure, then a line per regression (the lines a CI log greps for)."""
    lines = [f"against baseline {baseline}: alpha {alpha:g}, margin {margin:g} (rates: absolute; accuracy: "
             f"Cliff's delta), timing margin {100 * timing_margin:.0f} %"]
    for f in findings:
        p = "" if f.p is None else f", p = {f.p:.3g}"
        lines.append(f"  [{f.label}] {f.metric}: {f.old} -> {f.new}{p}: {f.why}"
                     f"{'  REGRESSION' if f.regression else ''}")
    regressions = [f for f in findings if f.regression]
    lines += [f.line() for f in regressions]
    lines.append(f"{len(regressions)} regression(s) against {baseline}" if regressions
                 else f"no regression against {baseline} ({len(findings)} figures compared)")
    return "\n".join(lines)


def findings_json(findings: list[Finding], baseline: str, *, alpha: float, margin: float,
                  timing_margin: float) -> dict:
    return {"baseline": baseline, "alpha": alpha, "margin": margin, "timing_margin": timing_margin,
            "regressions": sum(f.regression for f in findings),
            "findings": [{"label": f.label, "metric": f.metric, "test": f.test, "old": f.old, "new": f.new,
                          "p": f.p, "regression": f.regression, "why": f.why} for f in findings]}
