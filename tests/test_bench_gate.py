"""The benchmark ratio gate (benchmarks/ratio_gate.py, tox -e bench-gate): the rule on
synthetic ratios, then the pytest plugin in benchmarks/conftest.py on a toy benchmark."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from benchmarks import ratio_gate

ROOT = Path(__file__).resolve().parents[1]


def item(ratio, q1, q3):
    return {"group": "g", "label": "l", "ratio": ratio, "ratio_q1": q1, "ratio_q3": q3,
            "median_s": 1.0, "baseline_median_s": 1.0}


def test_a_ratio_regresses_past_the_margin_and_the_saved_spread():
    old = {"a": item(10.0, 9.5, 10.5)}  # limit: max(10 * 1.25, 10.5 + 1.0) = 12.5
    assert ratio_gate.compare(old, {"a": item(12.4, 12, 13)})[1] == []
    (line,) = ratio_gate.compare(old, {"a": item(12.6, 12, 13)})[1]
    assert line.startswith("REGRESSION: a: ratio 10 -> 12.6 (limit 12.5")
    wide = {"a": item(10.0, 6.0, 14.0)}  # limit 14 + 8 = 22: a noisy baseline needs a larger change
    assert ratio_gate.compare(wide, {"a": item(20.0, 19, 21)})[1] == []
    assert ratio_gate.compare(old, {"a": item(5.0, 4, 6)})[1] == []  # faster
    (lost,) = ratio_gate.compare(old, {})[1]
    assert lost == "REGRESSION: a: in the baseline (ratio 10), not measured now"


def test_a_ratio_file_that_cannot_be_used_is_refused(tmp_path):
    path = tmp_path / "r.json"
    with pytest.raises(ratio_gate.RatioFileError, match="no ratio baseline there; `tox -e bench-baseline`"):
        ratio_gate.load(path)
    path.write_text(json.dumps({"schema": "loc_twin.sweep/1", "items": {}}))
    with pytest.raises(ratio_gate.RatioFileError, match="field 'schema': 'loc_twin.sweep/1'"):
        ratio_gate.load(path)
    path.write_text(json.dumps({"schema": ratio_gate.SCHEMA, "items": {"a": {"ratio": "fast"}}}))
    with pytest.raises(ratio_gate.RatioFileError, match=r"field 'items.a.ratio': must be a positive number, got 'fast'"):
        ratio_gate.load(path)


TOY = '''
import pytest

@pytest.mark.benchmark(group="toy")
def test_floor(benchmark, record):
    benchmark(sum, range(2000))
    record("sum of 2000", baseline=True)

@pytest.mark.benchmark(group="toy")
def test_work(benchmark, record):
    benchmark(sum, range(8000))
    record("sum of 8000")
'''


def _pytest(where: Path, *args) -> subprocess.CompletedProcess:
    # not an xdist worker's variables: pytest-benchmark disables itself when it sees them
    env = {**{k: v for k, v in os.environ.items() if not k.startswith("PYTEST_XDIST")}, "PYTHONPATH": str(ROOT)}
    return subprocess.run([sys.executable, "-m", "pytest", str(where), "-q", "-p", "no:cacheprovider",
                           "--rootdir", str(where), "--benchmark-only", "--benchmark-max-time=0.02",
                           "--benchmark-min-rounds=20", *map(str, args)],
                          capture_output=True, text=True, timeout=300, cwd=where, env=env)


def test_the_plugin_saves_ratios_and_fails_on_a_regression(tmp_path):
    shutil.copy(ROOT / "benchmarks" / "conftest.py", tmp_path / "conftest.py")
    (tmp_path / "test_toy.py").write_text(TOY)
    saved = tmp_path / "ratios.json"
    first = _pytest(tmp_path, f"--ratio-save={saved}")
    assert first.returncode == 0, first.stdout + first.stderr
    items = ratio_gate.load(saved)
    assert list(items) == ["test_toy.py::test_work"] and items["test_toy.py::test_work"]["ratio"] > 1
    assert "saved 1 ratios to" in first.stdout

    doc = json.loads(saved.read_text())
    for entry in doc["items"].values():  # a baseline ten times better
        entry.update(ratio=entry["ratio"] / 10, ratio_q1=entry["ratio_q1"] / 10, ratio_q3=entry["ratio_q3"] / 10)
    (tmp_path / "better.json").write_text(json.dumps(doc))
    gated = _pytest(tmp_path, f"--ratio-compare={tmp_path / 'better.json'}")
    assert gated.returncode == 1, gated.stdout + gated.stderr
    assert "REGRESSION: test_toy.py::test_work: ratio" in gated.stdout and "2 passed" in gated.stdout

    refused = _pytest(tmp_path, f"--ratio-compare={tmp_path / 'missing.json'}")
    assert refused.returncode == 4 and "no ratio baseline there" in refused.stderr  # before any benchmark ran
