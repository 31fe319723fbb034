"""The sweep's Ray engine (`twin sweep FILE --engine ray [--address ADDR]`): each run a Ray task.

A run is a pure function of (scenario, start, seed, code version), so a task gets exactly
those (and the labels of the stacks it runs at that start and seed: several when they
share one simulation, harness.scenario.sweep.share_groups), and its SweepRuns are the ones
the local process pool would return:

- the code and the files runs read: the project folder (the checkout holding harness/, with
  its maps, robot files and parameter files) is Ray's job-level `working_dir`, uploaded once
  from this machine when the engine connects; nodes need no shared filesystem. Ray leaves
  out what .gitignore names. Every file the scenario references must lie in that folder
  (`shipped_scenario` refuses one outside it before any run);
- the scenario: its text goes with the tasks; a node loads it from its copy of the project
  folder (so paths relative to the scenario resolve there) after checking that the copy
  holds the same text, or, for a scenario file outside the folder (which may then reference
  no files), from a temporary file;
- the code version (`code_version`): a hash of the harness, stack and twin packages, the
  shipped robot files, the installed versions of the project's dependencies, Python's
  version and the CPU architecture. A node that computes another one refuses the run (a
  crashed run naming the node) rather than mixing its results into the sweep.

A worker process or node that is lost while it holds a run makes Ray run it again, up to
MAX_RETRIES times; a run that fails or raises is a result (the run's failure or crash with
its reason), never retried. Results come back as they finish (ray.wait) to the sweep's own
`finished`, so the table, verdict and JSON are the local pool's code. SIGINT / SIGTERM
cancel the outstanding tasks and the sweep returns its finished runs, as with the pool.
"""

from __future__ import annotations

import contextlib
import functools
import hashlib
import importlib.metadata
import logging
import platform
import re
import socket
import sys
import tempfile
import tomllib
from pathlib import Path

from harness.scenario.loader import ScenarioError
from harness.scenario.sweep import POLL_SECONDS, SweepRun, _group
from harness.threads import limit_threads

CONNECT_SECONDS = 10.0  # how long a cluster's address may take to answer
MAX_RETRIES = 3  # times Ray runs a task again whose worker or node was lost
VERSIONED_DIRS = ("harness", "stack", "twin")  # under the project folder (twin/urdf: the shipped robots)
VERSIONED_SUFFIXES = (".py", ".yaml", ".yml", ".urdf", ".xacro")
SHIPPING_EXCLUDES = [".git"]  # besides what .gitignore names (Ray leaves that out itself)
INSTALL_HINT = "pip install -e '.[ray]'"


class RayEngineError(ValueError):
    """The Ray engine cannot start: Ray missing, no cluster at the address, not a checkout."""


def project_root() -> Path:
    """The checkout that holds the harness package: what the tasks get as working_dir."""
    root = Path(__file__).resolve().parents[2]
    if not (root / "pyproject.toml").is_file():
        raise RayEngineError(f"the ray engine ships the project folder to the cluster, but {root} holds no "
                             "pyproject.toml: run from a source checkout (pip install -e .)")
    return root


@functools.cache
def code_version(root: Path) -> str:
    """What a run's results depend on besides its scenario, start and seed, as one hash."""
    h = hashlib.sha256()
    for top in VERSIONED_DIRS:
        for path in sorted((root / top).rglob("*")):
            if path.suffix in VERSIONED_SUFFIXES and "__pycache__" not in path.parts and path.is_file():
                h.update(path.relative_to(root).as_posix().encode() + b"\0" + path.read_bytes() + b"\0")
    for name in _dependencies(root):
        try:
            version = importlib.metadata.version(name)
        except importlib.metadata.PackageNotFoundError:
            version = "not installed"
        h.update(f"{name}=={version}\0".encode())
    h.update(f"python {platform.python_version()} {platform.machine()}".encode())
    return h.hexdigest()


def _dependencies(root: Path) -> list[str]:
    with open(root / "pyproject.toml", "rb") as f:
        specs = tomllib.load(f)["project"]["dependencies"]
    return sorted(re.match(r"[A-Za-z0-9_.\-]+", spec).group(0) for spec in specs)


# --- what a run needs -----------------------------------------------------------------------------
def referenced_files(value) -> set[Path]:
    """Every existing file a loaded scenario names (maps, robot files, parameter and landmark
    files, world spec files): the loader has joined them to the scenario's folder."""
    out: set[Path] = set()
    if isinstance(value, (str, Path)):
        with contextlib.suppress(OSError, ValueError):
            if Path(value).is_file():
                out.add(Path(value).resolve())
    elif isinstance(value, dict):
        for item in value.values():
            out |= referenced_files(item)
    elif isinstance(value, (list, tuple)):
        for item in value:
            out |= referenced_files(item)
    elif hasattr(value, "__dataclass_fields__"):
        for name in value.__dataclass_fields__:
            if name not in ("path", "lines", "source", "loaded"):  # (RobotRef.loaded: what its own fields name, read)
                out |= referenced_files(getattr(value, name))
    return out


def shipped_scenario(scenario, root: Path) -> tuple[str | None, str]:
    """(the scenario file's path relative to `root`, or None outside it; its text). Raises a
    ScenarioError for a referenced file outside `root` (the nodes would not have it) and for
    a scenario outside `root` that references files (their relative paths would not resolve)."""
    path = Path(scenario.path).resolve()
    text = path.read_text(encoding="utf-8")
    inside = path.is_relative_to(root)
    for f in sorted(referenced_files(scenario)):
        if not f.is_relative_to(root):
            raise ScenarioError(f"{scenario.path}: the ray engine ships the project folder {root} to the nodes, "
                                f"and the scenario references {f}, which is outside it: move it under {root}",
                                path=str(scenario.path))
        if not inside:
            raise ScenarioError(f"{scenario.path}: the ray engine ships the project folder {root} to the nodes; a "
                                f"scenario outside it can reference no files, and this one references {f}: move "
                                f"the scenario under {root}", path=str(scenario.path))
    return (path.relative_to(root).as_posix() if inside else None), text


def _run_task(rel: str | None, text: str, labels: tuple[str, ...], start: str, seed: int,
              version: str) -> list[SweepRun]:
    """A Ray task: the runs of the stacks `labels` at one start and seed (one simulation when
    they share it, harness.scenario.sweep._group) on whichever node Ray chose, its cwd that
    node's copy of the project folder; one SweepRun per label."""
    root = project_root()
    here = code_version(root)
    if here != version:
        return _refused(labels, start, seed, f"its code version is {here[:12]}, the sweep's {version[:12]} (other "
                                             "code, dependency versions, Python or CPU architecture than the sweep's "
                                             "machine)")
    limit_threads()  # one task per CPU, one thread each
    if rel is None:
        with tempfile.TemporaryDirectory(prefix="twin-sweep-") as tmp:
            path = Path(tmp, "scenario.yaml")
            path.write_text(text, encoding="utf-8")
            return _group(str(path), labels, start, seed)
    path = root / rel
    if not path.is_file() or path.read_text(encoding="utf-8") != text:
        return _refused(labels, start, seed, f"its copy of {rel} differs from the sweep's or is missing (edited after "
                                             "the sweep started, or a file .gitignore names, which Ray does not ship)")
    return _group(str(path), labels, start, seed)


def _refused(labels, start: str, seed: int, why: str) -> list[SweepRun]:
    return [SweepRun(start, seed, {"crashed": 1.0}, False, f"refused by node {socket.gethostname()}: {why}")
            for _ in labels]


# --- the engine -----------------------------------------------------------------------------------
class RayEngine:
    """Runs a sweep's runs as Ray tasks on the cluster `ray` is connected to (see ray_engine)."""

    in_process = False

    def __init__(self, ray, root: Path) -> None:
        self._ray = ray
        self.root = root
        self.jobs = int(ray.cluster_resources().get("CPU", 0))
        self._task = ray.remote(num_cpus=1, max_retries=MAX_RETRIES, retry_exceptions=False)(_run_task)

    def run(self, scenario, work: list, finished, stop) -> None:
        ray = self._ray
        rel, text = shipped_scenario(scenario, self.root)
        version = code_version(self.root)
        text_ref = ray.put(text)
        pending = {self._task.remote(rel, text_ref, labels, start, seed, version): (labels, start, seed)
                   for labels, start, seed in work}
        try:
            while pending and not stop.signum:
                ready, _ = ray.wait(list(pending), num_returns=len(pending), timeout=POLL_SECONDS)
                for ref in ready:
                    if stop.signum:
                        break
                    labels, start, seed = pending.pop(ref)
                    for label, run in zip(labels, self._result(ref, labels, start, seed), strict=True):
                        finished(label, run)
        finally:
            for ref in pending:  # a stopped sweep: what has not finished is dropped
                with contextlib.suppress(Exception):
                    ray.cancel(ref, force=True)

    def _result(self, ref, labels, start: str, seed: int) -> list[SweepRun]:
        exceptions = self._ray.exceptions
        try:
            return self._ray.get(ref)
        except (exceptions.WorkerCrashedError, exceptions.NodeDiedError, exceptions.ObjectLostError,
                exceptions.OwnerDiedError) as err:
            why = str(err).strip().splitlines()[0] if str(err).strip() else type(err).__name__
            return [SweepRun(start, seed, {"crashed": 1.0}, False,
                             f"worker died while running start {start} seed {seed} (on each of Ray's "
                             f"{MAX_RETRIES + 1} attempts; {type(err).__name__}: {why})") for _ in labels]
        except exceptions.RayError as err:  # the task itself failed outside the run (_group catches the run's)
            return [SweepRun(start, seed, {"crashed": 1.0}, False,
                             f"Ray task failed: {type(err).__name__}: {str(err).strip().splitlines()[-1]}")
                    for _ in labels]


def _check_answers(address: str) -> None:
    """Refuse an address where nothing listens, within CONNECT_SECONDS (ray.init would retry
    for minutes). 'auto' is the cluster this machine last started or joined (RAY_ADDRESS, else
    the address `ray start` recorded); ray:// (Ray Client) addresses are left to Ray."""
    if address.startswith("ray://"):
        return
    target = address
    if address == "auto":
        try:  # Ray's own lookup; a Ray version without it leaves the check to ray.init
            from ray._private.services import get_ray_address_from_environment
            target = get_ray_address_from_environment("auto", None)
        except Exception:
            return
        if target is None:
            raise RayEngineError("address 'auto': no Ray cluster started or joined on this machine (`ray start`, docs/ray.md)")
    m = re.fullmatch(r"\[?([^\]]+?)\]?:(\d+)", target)
    if m is None:
        raise RayEngineError(f"address {address!r}: give HOST:PORT (the head's `ray start --head --port`) or auto")
    try:
        socket.create_connection((m.group(1), int(m.group(2))), timeout=CONNECT_SECONDS).close()
    except OSError as err:
        at = f" (auto: {target})" if address == "auto" else ""
        raise RayEngineError(f"address {address!r}{at}: no Ray cluster answers there ({err}); start one with "
                             "`ray start --head` (docs/ray.md)") from None


@contextlib.contextmanager
def ray_engine(address: str | None = None, *, jobs: int = 2):
    """Connect to the Ray cluster at `address` ('auto': the one this machine joined with
    `ray start`; None: a new local instance with `jobs` CPUs, even where a cluster runs) with
    the project folder as the job's working_dir; yield the RayEngine; disconnect at the end
    (a local instance stops)."""
    try:
        import ray
    except ImportError:
        raise RayEngineError(f"the ray engine needs Ray, an optional extra: {INSTALL_HINT}") from None
    root = project_root()
    if address:
        _check_answers(address)
    if ray.is_initialized():
        raise RayEngineError("Ray is already connected in this process; the ray engine makes its own connection")
    # Ray prints what it hears from the cluster ("(raylet) A worker died ...") on stdout, which
    # belongs to the sweep (`twin sweep --json`: one JSON object and nothing else)
    with contextlib.redirect_stdout(sys.stderr):
        try:
            ray.init(address=address or "local", num_cpus=jobs if address is None else None,  # "local": a new instance
                     runtime_env={"working_dir": str(root), "excludes": SHIPPING_EXCLUDES},
                     include_dashboard=False, log_to_driver=False, logging_level=logging.WARNING)
        except (ConnectionError, ValueError, RuntimeError) as err:
            where = f"address {address!r}" if address else "a local Ray instance"
            raise RayEngineError(f"the ray engine could not connect to {where}: {err}") from None
        try:
            yield RayEngine(ray, root)
        finally:
            ray.shutdown()
