"""The sweep's Ray engine (issue 14 part 3, harness/scenario/ray_engine.py): on a local Ray
instance with 2 CPUs a sweep's per-run metrics are the local pool's, results stream back one
by one, and a run whose worker is killed is run again and the sweep completes. The tests
that need Ray are skipped without the extra (pip install -e '.[ray]'); the checks made
before any task runs do not need it."""

import json
import os
import signal
import socket
import subprocess
import sys
from pathlib import Path

import pytest

from harness.cli import main
from harness.scenario.loader import ScenarioError, load_scenario
from harness.scenario.ray_engine import _run_task, code_version, project_root, shipped_scenario
from harness.scenario.metrics import TIMING_METRICS as TIMING
from harness.scenario.sweep import comparison_json, run_comparison

ROOT = Path(__file__).resolve().parents[1]
TESTS = ROOT / "tests"

DIES_ONCE = """
name: ray_dies_once
world: {preset: paper001_corridor}
robot: {name: kobuki}
stack: {method: 'sweep_test_stacks:dies_once', params: {marker: 'MARKER', how: kill}}
start: {pose: {x: 2.0, y: 0.925, yaw_deg: 0}, initial_pose_known: true}
script:
  - drive: {distance: 1.0, speed: 0.5}
seeds: 2
expect:
  run:
    - {metric: final_position_error, "<=": 0.5, unit: m, source: "test"}
"""


@pytest.fixture(scope="module")
def engine():
    """A local Ray instance with 2 CPUs, its workers able to import tests/sweep_test_stacks.py."""
    pytest.importorskip("ray")
    from harness.scenario.ray_engine import ray_engine

    before = os.environ.get("PYTHONPATH")
    os.environ["PYTHONPATH"] = os.pathsep.join(p for p in (str(TESTS), before) if p)  # the raylet's workers inherit it
    try:
        with ray_engine(None, jobs=2) as running:
            yield running
    finally:
        if before is None:
            os.environ.pop("PYTHONPATH")
        else:
            os.environ["PYTHONPATH"] = before


def without_timing(result) -> dict:
    """The sweep's JSON row without its wall-clock figures (they differ run to run)."""
    doc = comparison_json([result])["rows"][0]
    doc["runs"] = [{**r, "metrics": {k: v for k, v in r["metrics"].items() if k not in TIMING}} for r in doc["runs"]]
    doc["metrics"] = {k: v for k, v in doc["metrics"].items() if k not in TIMING}
    return doc


def test_ray_tasks_give_the_local_pools_runs(engine):
    scenario = load_scenario(ROOT / "scenarios" / "corridor_dead_reckoning.yaml")
    local = run_comparison(scenario, seeds=3, jobs=2)[0]
    streamed = []
    on_ray = run_comparison(scenario, seeds=3, engine=engine,
                            on_done=lambda run, done, total: streamed.append((run.seed, done, total)))[0]
    assert [(done, total) for _, done, total in streamed] == [(1, 3), (2, 3), (3, 3)]  # one by one, as they finish
    assert sorted(seed for seed, _, _ in streamed) == [0, 1, 2]
    assert on_ray.jobs == 2 and not on_ray.interrupted
    assert all(run.error is None for run in on_ray.runs), [run.error for run in on_ray.runs]
    assert without_timing(on_ray) == without_timing(local)
    assert all({"mean_update_seconds", "median_update_time_ratio"} <= set(run.metrics) for run in on_ray.runs)  # not compared


def test_ray_tasks_share_a_simulation_as_the_local_pool_does(engine, tmp_path):
    """Stacks that see the same twin are one task per start and seed (harness.scenario.sweep
    share_groups); every run's metrics are those of the stacks' separate runs."""
    from test_shared_twin import SHARED, without_timing as rows_without_timing

    path = tmp_path / "shared_twin.yaml"  # outside the project folder: sent as text, it references no files
    path.write_text(SHARED)
    scenario = load_scenario(path)
    apart = run_comparison(scenario, jobs=1, share=False)
    streamed = []
    on_ray = run_comparison(scenario, engine=engine, on_done=lambda run, done, total: streamed.append((done, total)))
    assert streamed == [(i, 6) for i in range(1, 7)]  # 2 tasks, 6 runs
    assert rows_without_timing(on_ray) == rows_without_timing(apart)
    assert all(run.error is None for row in on_ray for run in row.runs)


def test_sigint_cancels_the_outstanding_tasks_and_keeps_the_finished_runs(engine, tmp_path):
    path = tmp_path / "drive.yaml"
    path.write_text(DIES_ONCE.replace("'sweep_test_stacks:dies_once', params: {marker: 'MARKER', how: kill}",
                                      "dead_reckoning").replace("seeds: 2", "seeds: 4"))
    result = run_comparison(load_scenario(path), engine=engine,
                            on_done=lambda run, done, total: done == 1 and os.kill(os.getpid(), signal.SIGINT))[0]
    assert result.interrupted == signal.SIGINT
    assert result.interruption == "interrupted after 1 of 4 runs (SIGINT)"
    assert len(result.runs) == 1 and result.runs[0].error is None and not result.verdict


def test_a_run_whose_worker_is_killed_is_run_again(tmp_path):
    """`twin sweep --engine ray --json` on its own local Ray instance: the Ray worker that takes
    the first run SIGKILLs itself at its first scan; Ray runs it again, the sweep passes, and
    stdout holds the JSON only (Ray's "(raylet) A worker died" notice goes to stderr)."""
    pytest.importorskip("ray")
    marker = tmp_path / "killed"
    path = tmp_path / "dies_once.yaml"  # outside the project folder: sent as text, it references no files
    path.write_text(DIES_ONCE.replace("MARKER", str(marker)))
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(p for p in (str(TESTS), str(ROOT), os.environ.get("PYTHONPATH")) if p))
    done = subprocess.run([sys.executable, "-m", "harness.cli", "sweep", str(path), "--engine", "ray", "--json"],
                          capture_output=True, text=True, env=env, cwd=ROOT, timeout=300)
    assert done.returncode == 0, done.stdout + done.stderr
    doc = json.loads(done.stdout)
    killed = int(marker.read_text())  # the pid of the worker that killed itself
    assert not Path(f"/proc/{killed}").exists()
    assert [(r["seed"], r["error"], r["verdict"]) for r in doc["rows"][0]["runs"]] == [(0, None, "pass"), (1, None, "pass")]
    assert doc["verdict"] == "pass"


# --- before any task: no Ray needed ------------------------------------------------------------------
def test_a_scenario_is_shipped_as_its_text_and_place_in_the_project_folder():
    path = ROOT / "scenarios" / "amcl_corridor_tracking.yaml"  # references scenarios/params/nav2_amcl_kobuki.yaml
    rel, text = shipped_scenario(load_scenario(path), project_root())
    assert (rel, text) == ("scenarios/amcl_corridor_tracking.yaml", path.read_text())


def test_a_referenced_file_the_nodes_would_not_have_is_refused_before_any_run(tmp_path):
    scenario = load_scenario(ROOT / "scenarios" / "amcl_corridor_tracking.yaml")
    with pytest.raises(ScenarioError, match=r"references .*nav2_amcl_kobuki\.yaml, which is outside it"):
        shipped_scenario(scenario, tmp_path)  # as if the project folder were tmp_path


def test_a_node_with_other_code_refuses_the_run():
    root = project_root()
    rel, text = "scenarios/corridor_dead_reckoning.yaml", (root / "scenarios" / "corridor_dead_reckoning.yaml").read_text()
    other = "0" * 64
    assert code_version(root) != other
    (run,) = _run_task(rel, text, ("",), "start", 0, other)
    assert run.error.startswith("refused by node ") and f"the sweep's {other[:12]}" in run.error, run.error
    assert run.metrics == {"crashed": 1.0} and not run.verdict


def test_a_scenario_that_changed_since_it_was_shipped_is_refused():
    root = project_root()
    (run,) = _run_task("scenarios/corridor_dead_reckoning.yaml", "name: other\n", ("",), "start", 0, code_version(root))
    assert "differs from the sweep's" in run.error, run.error


def test_address_needs_the_ray_engine(capsys):
    code = main(["sweep", str(ROOT / "scenarios" / "corridor_dead_reckoning.yaml"), "--address", "auto"])
    assert code == 2
    assert "--address auto: names a Ray cluster; it needs --engine ray" in capsys.readouterr().err



def test_the_ray_engine_without_ray_says_how_to_install_it(monkeypatch, capsys):
    monkeypatch.setitem(sys.modules, "ray", None)  # `import ray` raises ImportError, as without the extra
    code = main(["sweep", str(ROOT / "scenarios" / "corridor_dead_reckoning.yaml"), "--engine", "ray"])
    assert code == 2
    assert "the ray engine needs Ray, an optional extra: pip install -e '.[ray]'" in capsys.readouterr().err


def test_an_address_where_no_cluster_answers_exits_2_at_once(capsys):
    pytest.importorskip("ray")
    with socket.socket() as s:  # a port nothing listens on
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    code = main(["sweep", str(ROOT / "scenarios" / "corridor_dead_reckoning.yaml"), "--engine", "ray",
                 "--address", f"127.0.0.1:{port}"])
    assert code == 2
    assert f"address '127.0.0.1:{port}': no Ray cluster answers there" in capsys.readouterr().err
