"""The `twin world` command line: listing presets, exporting maps, and refusing bad input
with exit code 2 and a one-line error (no traceback) that names the file or option."""

from __future__ import annotations

import subprocess
import sys

import pytest
import yaml

from harness.cli import main
from twin.presets import preset
from twin.world_spec import spec_to_dict

BAD_INPUT = 2


def error_line(capsys) -> str:
    err = capsys.readouterr().err
    assert "Traceback" not in err
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    return lines[0]


def test_world_list(capsys):
    assert main(["world", "list"]) == 0
    assert capsys.readouterr().out.split() == ["paper000_corridor", "paper000_lab", "paper001_corridor"]


def test_export_writes_map_and_landmarks(tmp_path, capsys):
    assert main(["world", "export", "paper001_corridor", "--out", str(tmp_path)]) == 0
    assert {p.name for p in tmp_path.iterdir()} >= {"map.yaml", "map.pgm", "landmarks.yaml"}
    assert "paper001_corridor" in capsys.readouterr().out


def test_unknown_preset(tmp_path, capsys):
    assert main(["world", "export", "paper999", "--out", str(tmp_path)]) == BAD_INPUT
    line = error_line(capsys)
    assert "paper999" in line and "paper001_corridor" in line


def test_floor_not_in_world(tmp_path, capsys):
    assert main(["world", "export", "paper001_corridor", "--floor", "9", "--out", str(tmp_path)]) == BAD_INPUT
    assert "--floor" in error_line(capsys)


def test_bad_spec_file(tmp_path, capsys):
    data = spec_to_dict(preset("paper001_corridor"))
    data["corridor"]["width"] = -1.85
    bad = tmp_path / "bad.yaml"
    bad.write_text(yaml.safe_dump(data))
    assert main(["world", "export", "--spec", str(bad), "--out", str(tmp_path / "out")]) == BAD_INPUT
    line = error_line(capsys)
    assert str(bad) in line and "corridor.width" in line


@pytest.mark.parametrize("option, value", [
    ("--resolution", "-1"), ("--resolution", "inf"),
    ("--laser-height", "-1"), ("--laser-height", "5"),  # a slice that misses every wall
])
def test_bad_number(tmp_path, capsys, option, value):
    assert main(["world", "export", "paper001_corridor", option, value,
                 "--out", str(tmp_path)]) == BAD_INPUT
    assert option in error_line(capsys)


def test_real_process_exit_code(tmp_path):
    run = subprocess.run([sys.executable, "-m", "harness.cli", "world", "export", "paper999",
                          "--out", str(tmp_path)], capture_output=True, text=True, timeout=120)
    assert run.returncode == BAD_INPUT
    assert "Traceback" not in run.stderr and "paper999" in run.stderr


@pytest.mark.parametrize("command", ["run", "sweep"])
def test_unknown_compared_stack_is_bad_input(capsys, command):
    from pathlib import Path
    path = Path(__file__).resolve().parents[1] / "scenarios" / "paper001_kidnap.yaml"
    assert main([command, str(path), "--variant", "AMLC"]) == BAD_INPUT
    line = error_line(capsys)
    assert "paper001_kidnap.yaml" in line and "'AMLC'" in line and "AMCL, Text-MCL" in line, line


def test_run_of_one_stack_writes_the_trace_it_was_given(tmp_path, capsys, drive_scenario):
    path = tmp_path / "drive.yaml"  # one stack, a 3 m drive (tests/conftest.py): the trace's name, not the run, is tested
    path.write_text(drive_scenario())
    assert main(["run", str(path), "--record", str(tmp_path / "t.mcap")]) == 0
    assert sorted(p.name for p in tmp_path.iterdir()) == ["drive.yaml", "t.mcap"]  # that name, no per-stack suffix


@pytest.mark.parametrize("argv, fragment", [
    (["recognize", "paper000_lab"], "not a corridor world"),
    (["recognize", "paper001_corridor", "--seeds", "0"], "--seeds: must be at least 1"),
    (["recognize", "paper001_corridor", "--floor", "9"], "--floor 9"),
])
def test_recognize_refuses_bad_input(capsys, argv, fragment):
    assert main(argv) == BAD_INPUT
    assert fragment in error_line(capsys)
