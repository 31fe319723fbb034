"""Output files are safe (issue 11, item 3): traces, report PNGs and map exports are written
as <name>.partial beside the target and renamed into place when complete; an output that is
one of the run's inputs, an unwritable path, or a second writer of the same file is exit 2
naming the path (never a traceback), and nothing already there is lost or overwritten."""

from __future__ import annotations

import errno
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

from harness.cli import main
from harness.trace import TraceWriter, read_trace
from harness.trace.outputs import OutputError, claim_output, lock_path, partial_path

ROOT = Path(__file__).resolve().parents[1]
BAD_INPUT = 2

SHORT = """
name: short_drive
world: {preset: paper001_corridor}
robot: {name: kobuki, calibration: {wheel_radius_error: 0.01}}
stack: STACK
start: {pose: {x: 2.0, y: 0.925, yaw_deg: 0}, initial_pose_known: true}
script:
  - drive: {distance: DISTANCE, speed: 0.5}
expect:
  run:
    - {metric: final_position_error, "<=": 10, unit: m, source: "goal"}
"""


def scenario(tmp_path, name="s.yaml", distance=2.0, stack="{method: dead_reckoning}") -> Path:
    path = tmp_path / name
    path.write_text(SHORT.replace("DISTANCE", str(distance)).replace("STACK", stack))
    return path


def error_of(capsys) -> str:
    captured = capsys.readouterr()
    assert "Traceback" not in captured.err
    return captured.err


def leftovers(directory: Path) -> list[str]:
    return sorted(p.name for p in directory.iterdir() if p.name.endswith((".partial", ".lock")) or ".partial-" in p.name)


@pytest.fixture
def good_trace(tmp_path):
    """An existing good trace at the target a failing run must not clobber."""
    path = tmp_path / "good.mcap"
    assert main(["run", str(scenario(tmp_path, "good.yaml")), "--record", str(path)]) == 0
    return path, path.read_bytes()


# ------------------------------------------------------------------ partial file, rename
def test_a_trace_is_written_as_partial_and_renamed_when_finished(tmp_path):
    path = tmp_path / "t.mcap"
    with TraceWriter(path) as w:
        assert w.partial_path == partial_path(path) == tmp_path / "t.mcap.partial"
        assert lock_path(path).exists() and f"pid {os.getpid()}" in lock_path(path).read_text()
        w.event(0.0, "x")
        w.flush()
        assert w.partial_path.exists() and not path.exists()
    assert path.exists() and leftovers(tmp_path) == []
    assert [m.ros_msg.data for m in read_trace(path, strict=True)] == ["x"]


def test_a_killed_run_leaves_a_readable_partial_and_the_next_run_takes_over(tmp_path, capsys):
    path, s = tmp_path / "k.mcap", scenario(tmp_path, distance=12.0)
    proc = subprocess.Popen([sys.executable, "-m", "harness.cli", "run", str(s), "--record", str(path)],
                            cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    try:
        deadline = time.monotonic() + 120
        while not (partial_path(path).exists() and partial_path(path).stat().st_size > 50_000):
            assert proc.poll() is None and time.monotonic() < deadline, "the run ended before it was killed"
            time.sleep(0.02)
        proc.kill()
        proc.wait(timeout=60)
    finally:
        proc.kill()
    assert not path.exists()
    it = read_trace(partial_path(path))
    assert sum(1 for _ in it) > 100 and it.truncated  # readable up to its last chunk
    assert lock_path(path).exists()  # a lock file, but no lock: the kernel dropped it with the process
    assert main(["run", str(scenario(tmp_path, "again.yaml")), "--record", str(path)]) == 0
    assert read_trace(path, strict=True) and leftovers(tmp_path) == []


# ------------------------------------------------------------------ two writers
def test_two_runs_recording_the_same_path_cannot_both_succeed(tmp_path, capsys):
    path, s = tmp_path / "same.mcap", scenario(tmp_path, distance=12.0)
    first = subprocess.Popen([sys.executable, "-m", "harness.cli", "run", str(s), "--record", str(path)],
                             cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 120
        while not (lock_path(path).exists() and "pid" in lock_path(path).read_text()):
            assert first.poll() is None and time.monotonic() < deadline, first.communicate()
            time.sleep(0.01)
        assert main(["run", str(scenario(tmp_path, "other.yaml")), "--record", str(path)]) == BAD_INPUT
        err = error_of(capsys)
        assert f"--record {path}: another writer" in err and f"pid {first.pid} (" in err and f"run {s}" in err
        out, err_first = first.communicate(timeout=300)
    finally:
        first.kill()
    assert first.returncode == 0, err_first
    it = read_trace(path, strict=True)
    assert sum(1 for _ in it) > 1000 and it.complete and leftovers(tmp_path) == []


def test_a_second_writer_in_the_same_process_is_refused(tmp_path):
    path = tmp_path / "t.mcap"
    with TraceWriter(path) as w:
        with pytest.raises(OutputError, match=r"t\.mcap: already being written by this process"):
            TraceWriter(path)
        w.event(0.0, "first")
    assert [m.ros_msg.data for m in read_trace(path, strict=True)] == ["first"]


def test_a_claim_held_by_another_process_names_it(tmp_path):
    path = tmp_path / "t.mcap"
    holder = subprocess.Popen([sys.executable, "-c", "import sys, time\n"
                               "from harness.trace.outputs import claim_output\n"
                               "c = claim_output(sys.argv[1]); print('held', flush=True); time.sleep(60)", str(path)],
                              cwd=ROOT, stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout.readline().strip() == "held"
        with pytest.raises(OutputError, match=rf"another writer is writing it: pid {holder.pid} .*t\.mcap\.lock"):
            TraceWriter(path)
        assert not path.exists() and not partial_path(path).exists()
    finally:
        holder.kill()
        holder.wait()
    with claim_output(path):  # the kernel dropped the dead holder's lock
        pass


# ------------------------------------------------------------------ outputs that are inputs
@pytest.mark.parametrize("option", ["--record", "--report"])
def test_an_output_that_is_the_scenario_file_is_refused(tmp_path, capsys, option):
    s = scenario(tmp_path)
    before = s.read_bytes()
    assert main(["run", str(s), option, str(s)]) == BAD_INPUT
    err = error_of(capsys)
    assert f"{option} {s}: is the scenario file" in err and "refusing to overwrite" in err
    assert s.read_bytes() == before and leftovers(tmp_path) == []


def test_an_output_that_is_a_params_or_landmarks_file_the_scenario_names_is_refused(tmp_path, capsys):
    (tmp_path / "amcl.yaml").write_text("alpha1: 0.2\n")
    s = scenario(tmp_path, stack="{method: amcl, params: {params_file: amcl.yaml}}")
    assert main(["run", str(s), "--record", str(tmp_path / "amcl.yaml")]) == BAD_INPUT
    assert "is the params_file file" in error_of(capsys)
    assert (tmp_path / "amcl.yaml").read_text() == "alpha1: 0.2\n"
    (tmp_path / "marks.yaml").write_text("landmarks: []\n")
    s = scenario(tmp_path, "tm.yaml", stack="{method: text_mcl, params: {landmarks: marks.yaml}}")
    assert main(["run", str(s), "--report", str(tmp_path / "marks.yaml")]) == BAD_INPUT
    assert "is the landmarks file" in error_of(capsys)
    assert (tmp_path / "marks.yaml").read_text() == "landmarks: []\n"


def test_record_and_report_on_one_file_is_refused(tmp_path, capsys):
    out = tmp_path / "out.bin"
    assert main(["run", str(scenario(tmp_path)), "--record", str(out), "--report", str(out)]) == BAD_INPUT
    assert f"--report {out}: is also --record {out}" in error_of(capsys)
    assert not out.exists()


def test_export_over_its_own_world_spec_is_refused(tmp_path, capsys):
    import yaml

    from twin.presets import preset
    from twin.world_spec import spec_to_dict

    spec = tmp_path / "landmarks.yaml"
    spec.write_text(yaml.safe_dump(spec_to_dict(preset("paper001_corridor"))))
    before = spec.read_bytes()
    assert main(["world", "export", "--spec", str(spec), "--out", str(tmp_path)]) == BAD_INPUT
    assert f"--out {tmp_path / 'landmarks.yaml'}: is the world spec" in error_of(capsys)
    assert spec.read_bytes() == before


# ------------------------------------------------------------------ unwritable paths
def _unwritable(tmp_path) -> dict[str, tuple[Path, str]]:
    (tmp_path / "file.txt").write_text("not a directory\n")
    (tmp_path / "adir").mkdir(exist_ok=True)
    return {  # root ignores permissions: /proc and /sys refuse new files whoever asks
        "missing directory": (tmp_path / "nodir" / "x.out", "the directory"),
        "file as directory": (tmp_path / "file.txt" / "x.out", "is not a directory"),
        "/proc": (Path("/proc/x.out"), "cannot create files in /proc"),
        "/sys": (Path("/sys/x.out"), "cannot create files in /sys: Permission denied"),
    }


@pytest.mark.parametrize("option", ["--record", "--report"])
@pytest.mark.parametrize("case", ["missing directory", "file as directory", "/proc", "/sys"])
def test_an_unwritable_output_is_exit_2_naming_it_before_the_run(tmp_path, capsys, option, case):
    path, reason = _unwritable(tmp_path)[case]
    assert main(["run", str(scenario(tmp_path)), option, str(path)]) == BAD_INPUT
    captured = capsys.readouterr()
    assert "Traceback" not in captured.err and "verdict" not in captured.out  # refused before running
    assert f"{option} {path}: " in captured.err and reason in captured.err
    assert not path.exists() and leftovers(tmp_path) == []


def test_record_to_a_directory_is_refused(tmp_path, capsys):
    (tmp_path / "adir").mkdir()
    assert main(["run", str(scenario(tmp_path)), "--record", str(tmp_path / "adir")]) == BAD_INPUT
    assert "is a directory; give a file name" in error_of(capsys)
    assert list((tmp_path / "adir").iterdir()) == []


def test_unwritable_outputs_on_the_command_line_give_no_traceback(tmp_path):
    s = scenario(tmp_path)
    (tmp_path / "file.txt").write_text("x\n")
    for args in (["run", str(s), "--record", "/proc/x.mcap"], ["run", str(s), "--report", f"{tmp_path}/file.txt/x.png"],
                 ["world", "export", "paper001_corridor", "--out", "/proc/x"]):
        proc = subprocess.run([sys.executable, "-m", "harness.cli", *args], cwd=ROOT, capture_output=True,
                              text=True, timeout=300)
        assert proc.returncode == BAD_INPUT and "Traceback" not in proc.stderr, (args, proc.stderr)
        assert f"{args[-2]} {args[-1]}: " in proc.stderr


@pytest.mark.parametrize("out", ["/proc/x", "/sys/kernel", "file.txt/x", "file.txt"])
def test_export_to_an_unwritable_directory_is_exit_2(tmp_path, capsys, out, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "file.txt").write_text("x\n")
    assert main(["world", "export", "paper001_corridor", "--out", out]) == BAD_INPUT
    assert f"--out {out}" in error_of(capsys)
    assert (tmp_path / "file.txt").read_text() == "x\n"


# ------------------------------------------------------------------ a full disk
def _full_disk_for(monkeypatch, suffix: str, after_bytes: int = 0):
    """os.write raises ENOSPC on files whose name ends with `suffix` once `after_bytes` were written."""
    real_write, written = os.write, {"n": 0}

    def write(fd, data):
        if os.readlink(f"/proc/self/fd/{fd}").endswith(suffix):
            if written["n"] + len(data) > after_bytes:
                raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
            written["n"] += len(data)
        return real_write(fd, data)

    monkeypatch.setattr(os, "write", write)


def test_a_full_disk_while_recording_keeps_the_good_trace(tmp_path, capsys, monkeypatch, good_trace):
    path, before = good_trace
    capsys.readouterr()
    _full_disk_for(monkeypatch, ".mcap.partial", after_bytes=20_000)
    assert main(["run", str(scenario(tmp_path)), "--record", str(path)]) == BAD_INPUT
    err = error_of(capsys)
    assert f"--record {path}: cannot write the trace: No space left on device" in err
    assert path.read_bytes() == before and leftovers(tmp_path) == []


def test_a_full_disk_while_writing_the_report_loses_no_result(tmp_path, capsys, monkeypatch):
    report, trace = tmp_path / "r.png", tmp_path / "t.mcap"
    report.write_bytes(b"the previous report")
    _full_disk_for(monkeypatch, ".png.partial")
    assert main(["run", str(scenario(tmp_path)), "--record", str(trace), "--report", str(report)]) == BAD_INPUT
    captured = capsys.readouterr()
    assert "Traceback" not in captured.err
    assert "verdict: PASS" in captured.out and f"wrote trace {trace}" in captured.out  # printed first
    assert f"--report {report}: cannot write: No space left on device" in captured.err
    assert report.read_bytes() == b"the previous report" and leftovers(tmp_path) == []
    assert read_trace(trace, strict=True)


def test_a_full_disk_with_json_prints_the_object_first(tmp_path, capsys, monkeypatch):
    import json

    _full_disk_for(monkeypatch, ".png.partial")
    assert main(["run", str(scenario(tmp_path)), "--json", "--report", str(tmp_path / "r.png")]) == BAD_INPUT
    captured = capsys.readouterr()
    assert json.loads(captured.out)["verdict"] == "pass" and "--report" in captured.err
    assert not (tmp_path / "r.png").exists()


def test_a_full_disk_during_a_map_export_leaves_the_old_files(tmp_path, capsys, monkeypatch):
    assert main(["world", "export", "paper001_corridor", "--out", str(tmp_path)]) == 0
    before = {p.name: p.read_bytes() for p in tmp_path.iterdir()}
    capsys.readouterr()
    real = Path.write_text

    def full(self, *args, **kwargs):
        if self.name == "landmarks.yaml":
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        return real(self, *args, **kwargs)

    monkeypatch.setattr(Path, "write_text", full)
    assert main(["world", "export", "paper001_corridor", "--resolution", "0.1", "--out", str(tmp_path)]) == BAD_INPUT
    assert f"--out {tmp_path}: cannot write the map: No space left on device" in error_of(capsys)
    assert {p.name: p.read_bytes() for p in tmp_path.iterdir()} == before  # no partial directory either


# ------------------------------------------------------------------ the report
def test_report_into_a_directory_writes_the_scenario_png(tmp_path, capsys):
    out = tmp_path / "reports"
    out.mkdir()
    assert main(["run", str(scenario(tmp_path)), "--report", str(out)]) == 0
    stdout = capsys.readouterr().out
    assert f"wrote report {out / 'short_drive.png'}" in stdout
    assert stdout.index("verdict") < stdout.index("wrote report")  # the table first
    assert (out / "short_drive.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert not (tmp_path / "reports.png").exists() and leftovers(out) == []
