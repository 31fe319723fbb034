"""loc-twin's pytest plugin (harness/pytest_plugin.py) found by its `pytest11` entry point in a
project of its own outside this repository: its scenario folder collected and run, its own
tests using the fixtures; and the one `--json` schema of `twin run` (docs/json.md)."""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
from pathlib import Path
from types import SimpleNamespace

import pytest

from harness.scenario.report import RUN_SCHEMA, run_document
from harness.scenario.runner import Check, RunResult

ROOT = Path(__file__).resolve().parents[1]

OWN_TEST = """
def test_the_team_drives(run_scenario, loc_twin_simulation):
    result = run_scenario("scenarios/drive.yaml", seed=3)
    assert result.verdict and result.metrics["distance_travelled"] > 0.4
    sim = loc_twin_simulation("scenarios/drive.yaml")
    assert abs(sim.true_pose().x - 2.0) < 0.01
    for _ in range(100):
        sim.step(0.3, 0.0)
    assert sim.true_pose().x > 2.05  # a test of its own drives the twin
"""


def _entry_points_site(tmp_path: Path) -> Path:
    """A distribution whose metadata declares exactly the pytest11 entry points of this
    repository's pyproject.toml, as `pip install` writes them."""
    tomllib = pytest.importorskip("tomllib")
    points = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["entry-points"]["pytest11"]
    info = tmp_path / "site" / "loc_twin_entry_points-0.dist-info"
    info.mkdir(parents=True)
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: loc-twin-entry-points\nVersion: 0\n")
    (info / "entry_points.txt").write_text("[pytest11]\n" + "".join(f"{k} = {v}\n" for k, v in points.items()))
    return info.parent


def _pytest(project: Path, site: Path, *args) -> subprocess.CompletedProcess:
    env = dict(os.environ)
    env.pop("PYTEST_DISABLE_PLUGIN_AUTOLOAD", None)
    env["PYTHONPATH"] = os.pathsep.join([str(site), str(ROOT), env.get("PYTHONPATH", "")])
    return subprocess.run([sys.executable, "-m", "pytest", "-p", "no:cacheprovider", "--rootdir", str(project),
                           *args], capture_output=True, text=True, timeout=600, cwd=project, env=env)


def test_a_project_of_its_own_gets_its_scenarios_collected_and_the_fixtures(tmp_path, drive_scenario):
    scenario = drive_scenario("team_short_drive", distance=0.5, wheel_radius_error=0, tolerance=0.05,
                              source="goal: exact odometry over 0.5 m")
    site = _entry_points_site(tmp_path)
    project = tmp_path / "team"
    (project / "scenarios" / "params").mkdir(parents=True)
    (project / "scenarios" / "drive.yaml").write_text(scenario)
    (project / "scenarios" / "params" / "not_a_scenario.yaml").write_text("amcl: {}\n")  # subfolders: not collected
    (project / "test_own.py").write_text(OWN_TEST)
    listed = _pytest(project, site, "--collect-only", "-q")
    assert "test_own.py::test_the_team_drives" in listed.stdout, listed.stdout + listed.stderr
    assert "drive.yaml" not in listed.stdout  # no folder named: no scenario collected
    proc = _pytest(project, site, "--loc-twin-scenarios=scenarios", "-v")
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "scenarios/drive.yaml::team_short_drive PASSED" in proc.stdout, proc.stdout
    assert "test_own.py::test_the_team_drives PASSED" in proc.stdout and "2 passed" in proc.stdout, proc.stdout
    (project / "scenarios" / "broken.yaml").write_text(scenario.replace("dead_reckoning", "no_such_method"))
    broken = _pytest(project, site, "--loc-twin-scenarios=scenarios", "scenarios/broken.yaml", "-q")
    assert broken.returncode == 1 and "invalid scenario file" in broken.stdout and "no_such_method" in broken.stdout, \
        broken.stdout
    (project / "sweeps").mkdir()  # --loc-twin-seeds: the first seeds by default, every seed marked slow
    (project / "sweeps" / "drives.yaml").write_text(scenario.replace("team_short_drive", "team_drives") + "seeds: 3\n")
    capped = _pytest(project, site, "--loc-twin-scenarios=sweeps", "--loc-twin-seeds=2", "--collect-only", "-q",
                     "-m", "slow", "sweeps")  # two items, the one over every seed marked slow
    assert "sweeps/drives.yaml::team_drives[all seeds]\n" in capped.stdout and "1/2 tests collected" in capped.stdout, \
        capped.stdout + capped.stderr
    zero = _pytest(project, site, "--loc-twin-scenarios=sweeps", "--loc-twin-seeds=0", "--collect-only", "-q")
    assert zero.returncode == 4 and "must be at least 1, got 0" in zero.stderr, zero.stdout + zero.stderr
    missing = _pytest(project, site, "--loc-twin-scenarios=nowhere", "--collect-only", "-q")
    assert missing.returncode == 4 and "nowhere is not a folder" in missing.stderr, missing.stdout + missing.stderr


def _result(label: str, metrics: dict, ok: bool = True) -> RunResult:
    checks = [Check("recovered_after_kidnap_distance", "<=", 5.0, metrics["recovered_after_kidnap_distance"], "m",
                    "goal", ok)]
    return RunResult("s", 0, "a", metrics, checks, SimpleNamespace(events=[]), label=label)


def test_twin_run_json_has_one_versioned_shape_and_no_inf_strings():
    single = run_document("s", [_result("", {"recovered_after_kidnap_distance": math.inf, "success": 1.0}, ok=False)])
    assert single["schema"] == RUN_SCHEMA == "loc_twin.run/1" and single["verdict"] == "fail"
    (row,) = single["rows"]
    assert row["metrics"] == {"recovered_after_kidnap_distance": None, "success": 1.0}
    assert row["infinite"] == {"recovered_after_kidnap_distance": 1}
    assert row["expectations"][0]["measured"] is None
    json.dumps(single, allow_nan=False)  # strict JSON: no inf, no NaN
    compared = run_document("s", [_result("A", {"recovered_after_kidnap_distance": 1.0}),
                                  _result("B", {"recovered_after_kidnap_distance": -math.inf})])
    assert set(compared) == set(single) and [r["label"] for r in compared["rows"]] == ["A", "B"]
    assert compared["rows"][1]["infinite"] == {"recovered_after_kidnap_distance": -1}
    assert compared["verdict"] == "pass"


def test_a_run_a_test_shares_is_the_one_its_scenario_item_takes(tmp_path, drive_scenario):
    from harness.pytest_plugin import scenario_results
    from harness.scenario.loader import load_scenario

    path = tmp_path / "drive.yaml"
    path.write_text(drive_scenario())
    ran = _result("", {"recovered_after_kidnap_distance": 1.0})  # stands for the test's run: nothing runs again
    shared = {path.resolve(): ran}
    results, text = scenario_results(load_scenario(path), shared=shared)
    assert results == [ran] and shared == {} and "recovered_after_kidnap_distance" in text
