"""A twin trace replays where the files its parameters name are not: the recording keeps
their text (run metadata `param_files`, harness/trace/param_files.py), replay reads a missing
or changed file from that copy and says so, and a trace without a copy whose file is gone is
a clear error (docs/replay.md, "Parameter files")."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest
from trace_copies import copy_trace

from harness.cli import main
from harness.replay import replay
from harness.scenario.loader import load_scenario
from harness.scenario.runner import run_scenario
from harness.trace import TraceError
from harness.trace.param_files import PARAM_FILES, local_params
from harness.trace.recorder import RUN_METADATA
from harness.trace.source import run_metadata

BAD_INPUT = 2
NAV2 = """amcl:
  ros__parameters:
    min_particles: 100
    max_particles: 300
    alpha1: 0.1
"""


@pytest.fixture(scope="module")
def recorded(tmp_path_factory, drive_scenario):
    """An AMCL drive (1 m) whose parameters are a nav2 file beside the scenario, recorded, replayed
    once with the file there (its estimates), then the file removed."""
    out = tmp_path_factory.mktemp("param_files")
    text = drive_scenario(distance=1.0).replace("stack: {method: dead_reckoning}",
                                                 "stack: {method: amcl, params: {params_file: nav2.yaml}}")
    (out / "s.yaml").write_text(text)
    (out / "nav2.yaml").write_text(NAV2)
    result = run_scenario(load_scenario(out / "s.yaml"), seed=3, record=out / "run.mcap")
    before = replay(out / "run.mcap")
    assert before.method == "amcl" and before.file_copies == ()
    assert [p for _, p, _ in before.estimates] == [s.estimate for s in result.record.samples]
    (out / "nav2.yaml").unlink()
    return out / "run.mcap", out / "nav2.yaml", before.estimates


def test_the_trace_stores_the_files_text(recorded):
    trace, nav2, _ = recorded
    meta = run_metadata(trace)
    assert meta["params"]["params_file"] == str(nav2)  # the existing key, as before
    assert meta[PARAM_FILES] == {str(nav2): NAV2}


def test_a_missing_file_is_read_from_the_trace(recorded, tmp_path):
    trace, nav2, estimates = recorded
    again = replay(trace, options=_record(tmp_path / "replay.mcap"))
    assert again.estimates == estimates
    assert again.file_copies == (f"params_file: from the trace's copy ({nav2} cannot be read on this machine)",)
    # the replay's own trace is self-contained too, and names the recorded path, not the temporary copy
    meta = run_metadata(tmp_path / "replay.mcap")
    assert meta["params"]["params_file"] == str(nav2) and meta[PARAM_FILES] == {str(nav2): NAV2}
    assert replay(tmp_path / "replay.mcap").estimates == estimates


def test_a_changed_file_is_read_from_the_trace(recorded):
    trace, nav2, estimates = recorded
    nav2.write_text(NAV2.replace("alpha1: 0.1", "alpha1: 0.9"))
    try:
        again = replay(trace)
    finally:
        nav2.unlink()
    assert again.estimates == estimates
    assert again.file_copies == (f"params_file: from the trace's copy ({nav2} on this machine has another text)",)


def test_explicit_params_win_over_the_trace(recorded, tmp_path, capsys):
    trace, _, estimates = recorded
    (tmp_path / "other.yaml").write_text(NAV2)
    assert main(["replay", str(trace), "--params", str(tmp_path / "other.yaml"), "--seed", "3", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["file_copies"] == [] and "params" not in doc["from_metadata"]
    assert [(e["t"], (e["x"], e["y"], e["yaw"]), e["hypotheses"]) for e in doc["estimates"]] == estimates
    # --method alone: the method's defaults, not the recorded parameters (nor their files)
    assert main(["replay", str(trace), "--method", "amcl", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["file_copies"] == [] and doc["from_metadata"] == ["seed", "scan_topic", "camera_topic"]


def test_an_older_trace_without_the_copy_is_a_clear_error(recorded, tmp_path, capsys):
    trace, nav2, _ = recorded
    old = copy_trace(trace, tmp_path / "old.mcap", metadata=_without_copies)
    assert main(["replay", str(old)]) == BAD_INPUT
    err = capsys.readouterr().err
    assert err.startswith(f"twin: error: {old}: ") and "Traceback" not in err
    assert f"parameter params_file names {nav2}, which cannot be read on this machine" in err
    assert "--params FILE.yaml" in err and "--params JSON" in err


@pytest.mark.parametrize("copies, field, got", [
    (["x"], "'param_files'", "a JSON array"),
    ("text", "'param_files'", "a JSON string"),
    ({"/elsewhere/nav2.yaml": 5}, "'param_files['/elsewhere/nav2.yaml']'", "a JSON number"),
])
def test_a_corrupt_copy_entry_is_a_clear_error(recorded, tmp_path, capsys, copies, field, got):
    trace, _, _ = recorded
    bad = copy_trace(trace, tmp_path / "bad.mcap", metadata=lambda name, record: {
        **record, PARAM_FILES: json.dumps(copies)} if name == RUN_METADATA else record)
    with pytest.raises(TraceError, match=re.escape(f"{bad}: run metadata {RUN_METADATA} field {field}") + f".*got {got}"):
        replay(bad)
    assert main(["replay", str(bad)]) == BAD_INPUT
    assert f"field {field}" in capsys.readouterr().err


def test_nested_file_parameters_are_restored(tmp_path):
    """text_mcl's landmarks and amcl.params_file, one missing, one on this machine as recorded."""
    here = tmp_path / "landmarks.yaml"
    here.write_text("landmarks: []\n")
    gone = str(tmp_path / "gone" / "nav2.yaml")
    params = {"landmarks": str(here), "particles": 50, "amcl": {"params_file": gone}}
    meta = {PARAM_FILES: {str(here): "landmarks: []\n", gone: NAV2}}
    loaded, notes, texts = local_params(params, meta, "t.mcap", tmp_path / "copies")
    assert loaded["landmarks"] == str(here) and loaded["particles"] == 50
    copy = Path(loaded["amcl"]["params_file"])
    assert copy.name == "nav2.yaml" and copy.read_text() == NAV2 and copy.parent.parent == tmp_path / "copies"
    assert notes == [f"amcl.params_file: from the trace's copy ({gone} cannot be read on this machine)"]
    assert texts == meta[PARAM_FILES]
    with pytest.raises(TraceError, match=r"t.mcap: the recorded run's parameter amcl.params_file names .*gone"):
        local_params(params, {PARAM_FILES: {str(here): "landmarks: []\n"}}, "t.mcap", tmp_path / "none")


def _record(path: Path):
    from harness.replay import ReplayOptions

    return ReplayOptions(record=path)


def _without_copies(name: str, record: dict[str, str]) -> dict[str, str]:
    return {k: v for k, v in record.items() if k != PARAM_FILES} if name == RUN_METADATA else record
