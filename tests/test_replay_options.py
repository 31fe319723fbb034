"""Replay options (issue 13 part 4) and replay metrics that hold on real logs (part 9), on
a trace the twin wrote: the start (the bag's /initialpose, the first true pose, global), a
nav2 parameter file, the pace, the progress line, the trace, report and TUM files of a
replay, a replay cut short by a signal, and the distance travelled on sparse ground truth."""

from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from trace_copies import copy_trace

from harness.cli import main
from harness.replay import ReplayOptions, replay
from harness.scorer import Scorer
from harness.stream import EVENT, GROUND_TRUTH, Delivery, Event, TruePose
from harness.trace import read_trace

ROOT = Path(__file__).resolve().parents[1]
NAV2_FILE = ROOT / "scenarios" / "params" / "nav2_amcl_kobuki.yaml"
BAD_INPUT, INTERRUPTED = 2, 130


def truth_where(kept):
    """keep= of copy_trace: every message but the true poses whose index fails `kept`."""
    return lambda topic, i: topic != "/ground_truth" or kept(i)


def json_replay(capsys, *args) -> dict:
    assert main(["replay", *map(str, args), "--json"]) == 0
    return json.loads(capsys.readouterr().out)


# ------------------------------------------------------------------ the start
def test_the_default_start_is_the_bags_initialpose_and_gives_the_live_estimates(recorded_drive):
    path, live = recorded_drive
    r = replay(path)
    assert r.start == "initialpose" and r.skipped_scans == 0
    replayed = np.array([pose for _, pose, _ in r.estimates])
    assert np.abs(replayed - np.array([s.estimate for s in live.record.samples])).max() < 1e-9
    # the trajectory metrics and paper 001's agree where they measure the same thing
    assert r.trajectory["ape_translation_max"] == pytest.approx(live.metrics["max_error_after_convergence"], abs=1e-9)
    assert r.trajectory["trajectory_matched"] == len(live.record.samples)


def test_start_truth_begins_at_the_first_true_pose_and_global_at_none(recorded_drive, tmp_path):
    path, live = recorded_drive
    truth = replay(path, options=ReplayOptions(start="truth"))
    first_true = live.record.truth_path[0]
    # dead reckoning carries the start pose: the first estimate is one odometry step from it
    assert truth.estimates[0][1][:2] == pytest.approx(first_true[1:], abs=0.01)
    assert truth.trajectory["ape_translation_max"] < 0.05
    glob = replay(path, options=ReplayOptions(start="global"))
    assert glob.start == "global"
    assert glob.trajectory["ape_translation_rmse"] > 1.0  # dead reckoning from the map origin
    assert glob.trajectory["within_bounds_fraction"] == 0.0 and math.isinf(glob.trajectory["time_to_converge"])


def test_a_start_the_trace_cannot_give_is_exit_2(recorded_drive, tmp_path, capsys):
    path, _ = recorded_drive
    no_initial = copy_trace(path, tmp_path / "no_initial.mcap", keep=lambda topic, i: topic != "/initialpose")
    assert replay(no_initial).start == "global"
    assert main(["replay", str(no_initial), "--start", "initialpose"]) == BAD_INPUT
    assert "--start initialpose: the trace has no /initialpose" in capsys.readouterr().err
    no_truth = copy_trace(path, tmp_path / "no_truth.mcap", keep=lambda topic, i: topic != "/ground_truth")
    assert main(["replay", str(no_truth), "--start", "truth"]) == BAD_INPUT
    assert "--start truth: the trace has no /ground_truth" in capsys.readouterr().err


def test_start_truth_skips_the_scans_before_the_first_true_pose(recorded_drive, tmp_path):
    path, live = recorded_drive
    late = copy_trace(path, tmp_path / "late.mcap", keep=truth_where(lambda i: i >= 150))
    r = replay(late, options=ReplayOptions(start="truth"))
    in_trace = sum(m.topic == "/scan" for m in read_trace(late))
    assert r.skipped_scans > 0 and r.scans == r.scans_total == in_trace - r.skipped_scans == len(r.estimates)
    first_true = next(m for m in read_trace(late) if m.topic == "/ground_truth").log_time_s
    assert r.estimates[0][0] >= first_true


def test_start_initialpose_skips_the_scans_before_a_late_initialpose(recorded_drive, tmp_path):
    """An /initialpose given after the bag starts (clicked in RViz): the filter starts there,
    not globally at the first scan, as nav2's AMCL waits for it."""
    path, _ = recorded_drive
    late = copy_trace(path, tmp_path / "late_initial.mcap", delay={"/initialpose": 2.0})
    r = replay(late)
    assert r.start == "initialpose"
    assert r.skipped_scans == sum(m.topic == "/scan" and m.log_time_s < 2.0 for m in read_trace(late)) > 0
    assert r.estimates[0][0] > 2.0 - 0.2  # the first scan logged after the initial pose (stamps lead log times)
    assert len(r.estimates) == r.scans_total


def test_a_trace_without_ground_truth_has_no_trajectory_metrics(recorded_drive, tmp_path, capsys):
    path, _ = recorded_drive
    no_truth = copy_trace(path, tmp_path / "no_truth.mcap", keep=lambda topic, i: topic != "/ground_truth")
    doc = json_replay(capsys, no_truth, "--tum", tmp_path / "tum")
    assert doc["trajectory"] == {} and doc["trajectory_unscored"] == "no /ground_truth in the trace"
    assert (tmp_path / "tum" / "truth.tum").read_text() == ""
    assert len((tmp_path / "tum" / "estimate.tum").read_text().splitlines()) == len(doc["estimates"])


def test_no_estimate_within_the_time_tolerance_is_said(recorded_drive, tmp_path, capsys):
    path, _ = recorded_drive
    # true poses halfway between the scans (10 Hz scans, 100 Hz truth): 0.05 s from every estimate
    between = copy_trace(path, tmp_path / "between.mcap", keep=truth_where(lambda i: i % 10 == 5))
    doc = json_replay(capsys, between, "--max-time-diff", "0.01")
    assert doc["trajectory"] == {}
    assert doc["trajectory_unscored"].startswith("no estimate within 0.01 s (max time diff) of a true pose")
    assert "0.05 s apart" in doc["trajectory_unscored"]
    assert json_replay(capsys, between, "--max-time-diff", "0.06")["trajectory"]["trajectory_matched"] > 0


# ------------------------------------------------------------------ parameters, pace, progress
def test_params_may_be_a_nav2_file(recorded_drive, capsys):
    path, _ = recorded_drive
    by_file = json_replay(capsys, path, "--params", NAV2_FILE)
    assert by_file["method"] == "amcl"
    by_json = json_replay(capsys, path, "--method", "amcl", "--params", json.dumps({"params_file": str(NAV2_FILE)}))
    assert by_file["estimates"] == by_json["estimates"] and by_file["estimates"]
    assert main(["replay", str(path), "--params", "missing.yaml"]) == BAD_INPUT
    assert "--params missing.yaml: no such file" in capsys.readouterr().err


def test_rate_paces_the_replay_to_the_bags_clock(recorded_drive, capsys):
    path, _ = recorded_drive
    fast = json_replay(capsys, path)
    paced = json_replay(capsys, path, "--rate", "5")
    bag_seconds = (fast["scans_total"] - 1) / fast["bag_scans_per_second"]
    assert paced["wall_seconds"] >= bag_seconds / 5 - 0.05
    assert fast["wall_seconds"] < paced["wall_seconds"]
    assert paced["estimates"] == fast["estimates"]
    assert main(["replay", str(path), "--rate", "0"]) == BAD_INPUT


def test_progress_line_on_stderr(recorded_drive, capsys):
    path, _ = recorded_drive
    assert main(["replay", str(path), "--progress"]) == 0
    captured = capsys.readouterr()
    total = replay(path).scans_total
    assert f"{total}/{total} scans" in captured.err and "scans/s" in captured.err
    assert "scans/s" in captured.out  # the replay speed against the bag's rate
    assert main(["replay", str(path)]) == 0  # not a terminal: no line
    assert "scans/s" not in capsys.readouterr().err


@pytest.mark.parametrize("option, value, message", [
    ("--rate", "-1", "--rate: must be a positive number"),
    ("--rate", "nan", "--rate: must be a positive number"),
    ("--max-time-diff", "-0.1", "--max-time-diff: must be a non-negative number"),
    ("--rpe-delta", "0", "--rpe-delta: must be a positive number"),
    ("--rpe-delta-tol", "inf", "--rpe-delta-tol: must be a non-negative number"),
    ("--bounds", "0.2", "--bounds: expected M,DEG like 0.2,5"),
    ("--bounds", "0.2,-5", "--bounds (degrees): must be a positive number"),
])
def test_bad_option_values_are_exit_2(recorded_drive, capsys, option, value, message):
    path, _ = recorded_drive
    assert main(["replay", str(path), option, value]) == BAD_INPUT
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err


# ------------------------------------------------------------------ outputs
def test_record_report_and_tum_files_of_a_replay(recorded_drive, tmp_path, capsys):
    path, _ = recorded_drive
    out = tmp_path / "out"
    assert main(["replay", str(path), "--record", str(tmp_path / "r.mcap"), "--report", str(tmp_path / "r.png"),
                 "--tum", str(out), "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    counts: dict[str, int] = {}
    for m in read_trace(tmp_path / "r.mcap"):
        counts[m.topic] = counts.get(m.topic, 0) + 1
    assert counts["/amcl_pose"] == len(doc["estimates"]) and counts["/scan"] == doc["scans_total"]
    assert counts["/ground_truth"] and counts["/odom"] and counts["/map"] == 1
    again = replay(tmp_path / "r.mcap")  # the replay's trace replays to the same estimates
    assert [(t, p) for t, p, _ in again.estimates] == [(e["t"], (e["x"], e["y"], e["yaw"])) for e in doc["estimates"]]
    assert (tmp_path / "r.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    est = (out / "estimate.tum").read_text().splitlines()
    assert len(est) == len(doc["estimates"]) and len(est[0].split()) == 8
    assert len((out / "truth.tum").read_text().splitlines()) == counts["/ground_truth"]


def test_evo_ape_on_a_replays_tum_files_agrees_with_the_replay(recorded_drive, tmp_path, capsys):
    from test_trajectory_metrics import evo_cli

    path, _ = recorded_drive
    doc = json_replay(capsys, path, "--tum", tmp_path / "tum")
    m = doc["trajectory"]
    files = ["tum", str(tmp_path / "tum" / "truth.tum"), str(tmp_path / "tum" / "estimate.tum")]
    ape = evo_cli("evo_ape", files, tmp_path)
    rpe = evo_cli("evo_rpe", files + ["--delta", "1", "--delta_unit", "m", "--all_pairs", "--pairs_from_reference"],
                  tmp_path)
    for k in ("rmse", "mean", "median", "max"):
        assert m[f"ape_translation_{k}"] == pytest.approx(ape[k], abs=1e-6)
        assert m[f"rpe_translation_{k}"] == pytest.approx(rpe[k], abs=1e-6)


# ------------------------------------------------------------------ cut short
@pytest.mark.parametrize("sig, code", [pytest.param(signal.SIGINT, INTERRUPTED, marks=pytest.mark.slow),
                                       (signal.SIGTERM, 128 + signal.SIGTERM)])
def test_a_replay_cut_short_writes_what_it_has(recorded_drive, tmp_path, sig, code):
    path, _ = recorded_drive
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    proc = subprocess.Popen([sys.executable, "-m", "harness.cli", "replay", str(path), "--rate", "1", "--progress",
                             "--tum", str(tmp_path / "tum"), "--record", str(tmp_path / "cut.mcap"),
                             "--report", str(tmp_path / "cut.png")],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=env, cwd=tmp_path)
    seen, deadline = b"", time.monotonic() + 60
    while b"scans/s" not in seen and time.monotonic() < deadline:  # the first progress line: it is replaying
        seen += os.read(proc.stderr.fileno(), 4096)
    proc.send_signal(sig)
    out, err = proc.communicate(timeout=60)
    out, err = out.decode(), (seen + err).decode()
    assert proc.returncode == code, err
    assert "Traceback" not in err
    total = replay(path).scans_total
    done = int(out.split("CUT SHORT by ")[1].split(": ")[1].split(" of ")[0])
    assert 0 < done < total
    assert f"replay cut short by {signal.Signals(sig).name} after {done} of {total} scans" in err
    assert "ape_translation_rmse" in out
    assert len((tmp_path / "tum" / "estimate.tum").read_text().splitlines()) == done  # dead reckoning answers each
    assert sum(m.topic == "/scan" for m in read_trace(tmp_path / "cut.mcap")) == done
    assert (tmp_path / "cut.png").stat().st_size > 0


# ------------------------------------------------------------------ distance travelled
def test_distance_counts_every_step_of_sparse_truth_and_no_kidnap():
    """Truth once a scan 1.5 m apart (a sparse real log) counts in full; a kidnap's jump does not."""
    scorer = Scorer()
    stream = [Delivery(i, GROUND_TRUTH, TruePose.at(i, 1.5 * i, 0.0, 0.0)) for i in range(10)]  # 13.5 m
    stream.append(Delivery(9.5, EVENT, Event("kidnap", "carried 20 m")))
    stream += [Delivery(10 + i, GROUND_TRUTH, TruePose.at(10 + i, 33.5 + 1.2 * i, 0.0, 0.0)) for i in range(5)]
    for d in stream:
        scorer.on_message(d)
    assert scorer.record.distance_travelled == pytest.approx(13.5 + 4 * 1.2)


def test_a_replay_of_sparse_truth_counts_the_whole_path(recorded_drive, tmp_path):
    path, live = recorded_drive
    every = 150  # a true pose every 1.5 s: 0.75 m apart at 0.5 m/s
    sparse = copy_trace(path, tmp_path / "sparse.mcap", keep=truth_where(lambda i: i % every == 0))
    far = copy_trace(path, tmp_path / "far.mcap", keep=truth_where(lambda i: i % (2 * every) == 0))
    whole = live.metrics["distance_travelled"]
    assert whole == pytest.approx(3.0, abs=0.05)
    for trace in (sparse, far):  # steps under and over 1 m
        travelled = replay(trace).metrics["distance_travelled"]
        assert travelled == pytest.approx(whole, abs=0.4)  # the drive less its last part after the last true pose
        assert travelled > 0.8 * whole


@pytest.mark.parametrize("sig, code", [(signal.SIGINT, INTERRUPTED),
                                       pytest.param(signal.SIGTERM, 128 + signal.SIGTERM, marks=pytest.mark.slow)])
def test_a_run_cut_short_prints_its_results_so_far_and_fails(tmp_path, sig, code):
    trace = tmp_path / "cut.mcap"
    partial = trace.with_name(trace.name + ".partial")
    proc = subprocess.Popen([sys.executable, "-m", "harness.cli", "run",
                             str(ROOT / "scenarios" / "corridor_kidnap_dead_reckoning.yaml"), "--record", str(trace),
                             "--report", str(tmp_path / "cut.png"), "--json"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, env={**os.environ, "PYTHONPATH": str(ROOT)})
    deadline = time.monotonic() + 120
    while not (partial.exists() and partial.stat().st_size > 200_000):  # it is running
        assert proc.poll() is None and time.monotonic() < deadline, "the run ended or stalled before the signal"
        time.sleep(0.05)
    proc.send_signal(sig)
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == code, err.decode()
    assert b"Traceback" not in err
    doc = json.loads(out)
    assert doc["interrupted"] is True and doc["interruption"] == signal.Signals(sig).name and doc["verdict"] == "fail"
    (row,) = doc["rows"]
    assert row["interrupted"] == signal.Signals(sig).name
    assert row["failures"][0].startswith(f"cut short by {signal.Signals(sig).name} at t=")
    assert not any("duration_limit" in f or "never fired" in f for f in row["failures"])
    scans = sum(m.topic == "/scan" for m in read_trace(trace, strict=True))
    assert 0 < row["metrics"]["iterations"] == scans  # the trace and the metrics are of the same run so far
    assert row["metrics"]["distance_travelled"] < 10.0  # the 10 m drive was not finished
    assert (tmp_path / "cut.png").stat().st_size > 0
    assert f"twin: run cut short by {signal.Signals(sig).name}".encode() in err
