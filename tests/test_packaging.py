"""The package as pip builds and installs it: the wheel holds the shipped robots' files,
every scenario with the params/, maps/ and robots/ it names, `py.typed` and the metadata;
`python -m twin`, `twin --version`, `twin scenarios` and `twin run --example` work; and (slow)
the wheel installed into a fresh venv outside the checkout runs the README's main job from
another folder."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import zipfile
from email.parser import Parser
from importlib import metadata
from pathlib import Path

import pytest

from harness.scenario.loader import load_scenario
from harness.shipped import SHIPPED_DIR, SKIP
from twin.robots import SHIPPED, URDF_DIR

ROOT = Path(__file__).resolve().parents[1]
# what a source distribution holds (MANIFEST.in): the build sees nothing else of the checkout
SOURCES = ("twin", "stack", "harness", "scenarios", "pyproject.toml", "setup.py", "MANIFEST.in", "LICENSE", "README.md")
README_JOB = ["run", "--example", "paper001_kidnap", "--report", "report.png", "--record", "trace.mcap"]


def _copy_sources(dest: Path) -> Path:
    dest.mkdir()
    for name in SOURCES:
        src = ROOT / name
        if src.is_dir():
            shutil.copytree(src, dest / name, ignore=shutil.ignore_patterns("__pycache__", "*.pyc"))
        else:
            shutil.copy(src, dest / name)
    return dest


@pytest.fixture(scope="module")
def wheel(tmp_path_factory) -> Path:
    """The wheel `pip wheel` builds from a copy of the sources (the checkout stays clean)."""
    tmp = tmp_path_factory.mktemp("wheel")
    src = _copy_sources(tmp / "src")
    proc = subprocess.run([sys.executable, "-m", "pip", "wheel", "-q", "--no-deps", "-w", str(tmp / "dist"), str(src)],
                          capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    (built,) = (tmp / "dist").glob("loc_twin-*.whl")
    return built


def _shipped_scenario_files() -> list[str]:
    """Every file of scenarios/ the wheel must carry (the copy rule of harness.shipped / setup.py)."""
    files = []
    for path in sorted((ROOT / "scenarios").rglob("*")):
        rel = path.relative_to(ROOT / "scenarios")
        if path.is_file() and not any(Path(part).match(pattern) for part in rel.parts for pattern in SKIP):
            files.append(rel.as_posix())
    return files


def test_the_wheel_holds_the_robots_scenarios_and_typing_markers(wheel):
    names = set(zipfile.ZipFile(wheel).namelist())
    robot_files = {f"twin/urdf/{f}" for pair in SHIPPED.values() for f in pair}
    assert robot_files <= names
    assert {f"twin/urdf/{p.name}" for p in URDF_DIR.iterdir() if p.is_file()} <= names
    scenario_files = _shipped_scenario_files()
    assert "paper001_kidnap.yaml" in scenario_files and "params/nav2_amcl_kobuki.yaml" in scenario_files
    assert "robots/turtlebot3_burger.urdf" in scenario_files and "maps/office/map.pgm" in scenario_files
    missing = [f for f in scenario_files if f"harness/{SHIPPED_DIR}/{f}" not in names]
    assert not missing
    assert not [n for n in names if n.startswith(f"harness/{SHIPPED_DIR}/") and n.endswith(".py")], \
        "the scenarios' pytest conftest is not shipped"
    assert {"twin/py.typed", "stack/py.typed", "harness/py.typed", "twin/__main__.py"} <= names
    assert "harness/trace/foxglove_layout.json" in names  # `twin layout foxglove` (harness/trace/foxglove.py)
    assert not [n for n in names if n.startswith(("tests/", "benchmarks/", "tools/"))]


def test_the_wheel_metadata(wheel):
    with zipfile.ZipFile(wheel) as z:
        (meta_name,) = [n for n in z.namelist() if n.endswith(".dist-info/METADATA")]
        meta = Parser().parsestr(z.read(meta_name).decode())
        licenses = [n for n in z.namelist() if ".dist-info/licenses/" in n]
        entry_points = z.read(meta_name.replace("METADATA", "entry_points.txt")).decode()
    assert meta["License-Expression"] == "MIT" and meta["License-File"] == "LICENSE"
    assert [Path(n).name for n in licenses] == ["LICENSE"]
    assert meta["Requires-Python"] == ">=3.10"
    classifiers = meta.get_all("Classifier")
    assert {"Programming Language :: Python :: 3.10", "Programming Language :: Python :: 3.11",
            "Typing :: Typed"} <= set(classifiers)
    requires = [r for r in meta.get_all("Requires-Dist") if "extra ==" not in r]
    assert requires and all("<" in r for r in requires), requires  # every dependency has an upper bound
    assert "twin = harness.cli:main" in entry_points


def _twin(*args, cwd: Path, env: dict | None = None, python: str = sys.executable, timeout: float = 120):
    return subprocess.run([python, "-m", "twin", *map(str, args)], capture_output=True, text=True, cwd=cwd,
                          env=env, timeout=timeout)


def _checkout_env() -> dict:
    return dict(os.environ, PYTHONPATH=os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")]))


def test_python_m_twin_and_version(tmp_path):
    proc = _twin("--version", cwd=tmp_path, env=_checkout_env())
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == f"twin {metadata.version('loc-twin')}"


def test_run_example_refuses_an_unknown_name_and_a_file_with_it(tmp_path):
    proc = _twin("run", "--example", "no_such_scenario", cwd=tmp_path, env=_checkout_env())
    assert proc.returncode == 2
    assert "--example 'no_such_scenario': no such shipped scenario; `twin scenarios list` lists the" in proc.stderr
    proc = _twin("run", "x.yaml", "--example", "paper001_kidnap", cwd=tmp_path, env=_checkout_env())
    assert (proc.returncode, proc.stderr.strip()) == (2, "twin: error: run: give a scenario file or --example NAME, not both")


def test_scenarios_list_is_every_scenario_file_and_copy_is_self_contained(tmp_path):
    proc = _twin("scenarios", "list", cwd=tmp_path, env=_checkout_env())
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.split() == sorted(p.stem for p in (ROOT / "scenarios").glob("*.yaml"))
    proc = _twin("scenarios", "copy", tmp_path / "mine", cwd=tmp_path, env=_checkout_env())
    assert proc.returncode == 0, proc.stderr
    copied = sorted((tmp_path / "mine").glob("*.yaml"))
    assert [p.name for p in copied] == sorted(p.name for p in (ROOT / "scenarios").glob("*.yaml"))
    assert not list((tmp_path / "mine").rglob("*.py"))
    loaded = load_scenario(tmp_path / "mine" / "turtlebot3_amcl_tracking.yaml")  # its robot's files beside it
    assert loaded.robot.urdf == tmp_path / "mine" / "robots" / "turtlebot3_burger.urdf"
    proc = _twin("scenarios", "copy", tmp_path / "mine", cwd=tmp_path, env=_checkout_env())
    assert proc.returncode == 2 and "exists and is not an empty folder" in proc.stderr


@pytest.mark.slow
def test_the_wheel_in_a_fresh_venv_runs_the_readme_job_from_another_folder(wheel, tmp_path):
    """Minutes: a new venv, every dependency from the package index, then the main job."""
    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True, timeout=300)
    python = str(venv / "bin" / "python")
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV")}
    env["PATH"] = os.pathsep.join([str(venv / "bin"), env.get("PATH", "")])
    proc = subprocess.run([python, "-m", "pip", "install", "-q", str(wheel)], capture_output=True, text=True,
                          env=env, timeout=3000)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    work = tmp_path / "elsewhere"
    work.mkdir()
    where = subprocess.run([python, "-c", "import twin, harness, stack; print(twin.__file__)"], capture_output=True,
                           text=True, cwd=work, env=env, timeout=120)
    assert where.stdout.strip().startswith(str(venv)), where.stdout + where.stderr  # not the checkout
    version = subprocess.run([str(venv / "bin" / "twin"), "--version"], capture_output=True, text=True, cwd=work,
                             env=env, timeout=120)
    assert version.stdout.strip() == "twin 0.1.0", version.stderr
    proc = _twin(*README_JOB, cwd=work, env=env, python=python, timeout=3000)
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-4000:]  # exit 0: both stacks' expectations hold
    assert {p.name for p in work.iterdir()} == {"report.png", "trace-amcl.mcap", "trace-text_mcl.mcap"}
    proc = _twin("scenarios", "copy", "mine", cwd=work, env=env, python=python)
    assert proc.returncode == 0, proc.stderr
    check = ("import sys; from pathlib import Path; from harness.scenario.loader import load_scenario; "
             "[load_scenario(p) for p in sorted(Path('mine').glob('*.yaml'))]; print('loaded')")
    proc = subprocess.run([python, "-c", check], capture_output=True, text=True, cwd=work, env=env, timeout=600)
    assert proc.stdout.strip() == "loaded", proc.stderr[-4000:]
