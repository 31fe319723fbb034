"""AMCL through `twin replay` against MRPT's pf-localization on one twin-made bag, side by
side (issue 14 part 9; benchmarks/mrpt_side_by_side.py).

    python -m pytest benchmarks/test_mrpt_side_by_side.py -s

Skipped where MRPT's tools are not installed (Debian: apt-get install mrpt-apps); not part
of the default suite (benchmarks/ is not a test path), as CI may lack MRPT. It records the
corridor bag (~30 s), converts it, and runs 3 interleaved rounds of each (~1 min on 2 cores).

Asserted, as the issue's goal states it: AMCL at least as accurate as MRPT (median position
error over each tool's estimates) and faster, the median over the rounds of the CPU-second
ratio AMCL / MRPT below 1, for the whole process (imports included) and for the work
inside it (the replay() call against MRPT's whole process), with the Kobuki file's gate and
with every scan updating (as pf-localization steps on every scan; `twin replay` as it is,
timing on). All are ratios measured round by round in the same run, never absolute times.
The every-scan arm with `--no-timing` is reported; that it changes no estimate is asserted.
The every-scan arm's margin is small (docs/amcl_speed.md, fourth pass: 0.95, rounds
0.86-1.01, at load 3.6-4.8): a heavily loaded machine can push a round over 1.
"""

from __future__ import annotations

import shutil
import statistics

import pytest

from benchmarks.mrpt_export import TOOLS
from benchmarks.mrpt_side_by_side import report, side_by_side

pytestmark = pytest.mark.skipif(any(shutil.which(t) is None for t in TOOLS),
                                reason="MRPT's pf-localization, carmen2rawlog or ros-map-yaml2mrpt not installed")


def test_amcl_replay_is_faster_than_pf_localization_at_equal_accuracy(tmp_path):
    doc = side_by_side(None, 3, tmp_path, do_tune=False)
    print("\n" + report(doc))
    amcl, mrpt = doc["arms"]["amcl"], doc["mrpt"]
    acc_a = statistics.median(r["median_m"] for r in amcl["accuracy"])
    acc_m = statistics.median(r["median_m"] for r in mrpt["accuracy"])
    assert acc_a <= acc_m, f"AMCL median error {acc_a:.4f} m vs MRPT {acc_m:.4f} m"
    assert amcl["process_cpu_over_mrpt"]["median"] < 1.0
    assert amcl["work_cpu_over_mrpt_process_cpu"]["median"] < 1.0
    every = doc["arms"]["amcl_every_scan"]
    acc_e = statistics.median(r["median_m"] for r in every["accuracy"])
    assert acc_e <= acc_m, f"AMCL every scan: median error {acc_e:.4f} m vs MRPT {acc_m:.4f} m"
    assert every["process_cpu_over_mrpt"]["median"] < 1.0, every["process_cpu_over_mrpt"]
    assert every["work_cpu_over_mrpt_process_cpu"]["median"] < 1.0
    cli = doc["arms"]["amcl_every_scan_cli"]
    assert cli["same_updates_as_worker"]  # `twin replay` ran the every-scan filter
    assert cli["process_cpu_over_mrpt"]["median"] < 1.0, cli["process_cpu_over_mrpt"]  # the command itself
    assert doc["arms"]["amcl_every_scan_no_timing"]["same_estimates_as_timed"]  # --no-timing changes no estimate
