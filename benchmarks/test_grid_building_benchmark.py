"""Issue 14 part 10, measured: paper 000's grid methods on a 40 m x 40 m building at their
own resolution, one process per method (benchmarks/grid_building.py), each caching its
tables in a fresh temporary folder.

Slow (minutes: the tables are built cold), so out of the default suite:

    python -m pytest -m slow -s benchmarks/test_grid_building_benchmark.py

Asserted, for SFML at 20 cm x 4 degrees (paper 000 runs its grids at 10-20 cm cells):
* real time: the filter cycle (prediction + update + estimate, one per scan) costs less
  CPU time on average than KARA's scan period (1 / 37.5 Hz); CPU seconds, not wall time,
  because this machine is shared (the wall figures and the cycle's ratio to the harness's
  interleaved reference work are printed beside it);
* memory: the process's peak resident memory is under 2 GiB (the issue's bound), and the
  method's own estimate, made before anything was built, is under it too;
* the disk cache: a second process loads the table instead of building it;
* the filter works: the estimate stays within 0.3 m of the truth over the second half of
  the drive.
SFML at 10 cm, the basic angle histogram at 20 cm x 4 degrees and full Markov at 20 cm x 4
degrees on the map coarsened to 20 cm (its table then builds by stencil in a second; 12
scans: an update takes seconds) are measured and printed, their memory asserted under 2
GiB; their cycle is reported against the period, not asserted.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
MEMORY_GOAL_MIB = 2048  # issue 14 part 10: memory under 2 GB on a 40 x 40 m building
TRACKING_ERROR_M = 0.3  # the estimate over the drive's second half (a cell and a half at 20 cm)


def measure(cache: Path, method: str, *args: str) -> dict:
    env = {**os.environ, "LOC_TWIN_CACHE_DIR": str(cache), "PYTHONPATH": str(ROOT)}
    out = subprocess.run([sys.executable, "-m", "benchmarks.grid_building", method, *args, "--json"], cwd=ROOT,
                         env=env, capture_output=True, text=True, timeout=3600)
    assert out.returncode == 0, out.stderr[-3000:]
    return json.loads(out.stdout.strip().splitlines()[-1])


def report(label: str, r: dict) -> None:
    c, u, q = r["cycle_ms"], r["cpu_ms"], r["cycle_over_reference"]
    print(f"\n{label}: {r['states'] / 1e6:.1f} M states, {r['scans']} scans; table {r['table_seconds']} s; "
          f"estimate {r['estimate_mib']} MiB, peak RSS {r['peak_rss_mib']} MiB\n"
          f"  cycle wall ms mean {c['mean']} median {c['median']} p95 {c['p95']} max {c['max']}; "
          f"CPU ms mean {u['mean']} median {u['median']} p95 {u['p95']}; period {r['period_ms']} ms\n"
          f"  cycle / reference median {q['median']} (reference min {r['reference_ms']['min']} ms, median "
          f"{r['reference_ms']['median']} ms); real-time factor wall {r['realtime_factor']}, CPU "
          f"{r['cpu_realtime_factor']}; final error {r['final_error_m']} m")
    for note in r["notes"]:
        print(f"  note: {note}")


@pytest.mark.slow
def test_sfml_at_20_cm_runs_in_real_time_under_2_gib_and_caches_its_table(tmp_path):
    cold = measure(tmp_path, "sfml", "--cell", "0.2", "--step", "4")
    warm = measure(tmp_path, "sfml", "--cell", "0.2", "--step", "4")
    report("sfml 20 cm x 4 deg (cold cache)", cold)
    report("sfml 20 cm x 4 deg (warm cache)", warm)
    for r in (cold, warm):
        assert r["cpu_ms"]["mean"] < r["period_ms"], "slower than the scan rate (CPU time per cycle)"
        assert r["peak_rss_mib"] < MEMORY_GOAL_MIB and r["estimate_mib"]["peak"] < MEMORY_GOAL_MIB
        assert r["max_error_last_half_m"] < TRACKING_ERROR_M
    assert "cached in" in cold["notes"][0] and "loaded from" in warm["notes"][0]
    assert warm["table_seconds"] < cold["table_seconds"]


@pytest.mark.slow
@pytest.mark.parametrize("method, args, scans", [
    ("sfml", ("--cell", "0.1", "--step", "4"), None),
    ("angle_histogram", ("--cell", "0.2", "--step", "4"), None),
    ("markov", ("--cell", "0.2", "--step", "4", "--param", "map_resolution=0.2"), 12),
])
def test_the_other_grids_on_the_building_stay_under_2_gib(tmp_path, method, args, scans):
    r = measure(tmp_path, method, *args, *(("--scans", str(scans)) if scans else ()))
    report(f"{method} {' '.join(args)}", r)
    assert r["peak_rss_mib"] < MEMORY_GOAL_MIB
