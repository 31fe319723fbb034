"""loc-twin's pytest plugin (entry point `pytest11`, docs/pytest.md): scenario files as test
items in any project that installs loc-twin, and fixtures for a team's own tests.

Scenario files are collected from the folders given by `--loc-twin-scenarios=DIR` (repeatable)
or the ini option `loc_twin_scenarios` (paths relative to the rootdir); files sitting directly in
such a folder, not in its subfolders (params/, maps/ hold other YAML). Without either, nothing is
collected: installing loc-twin does not turn a project's YAML into tests.

A scenario with one start and one seed is one run; one with several start locations or
seeds is one sweep item. A scenario that compares stacks (`compare:`) is one item too: all
its stacks run, and it fails when any of them misses its expectations. A failure prints the
metric table the terminal shows for `twin run` / `twin sweep`. Scenarios tagged `long` carry
the `slow` marker (`pytest -m slow` runs them; this repository's default suite deselects them).

`--loc-twin-seeds=N` (ini `loc_twin_seeds`) caps the seeds a sweep item runs: a scenario of
more seeds is one item over its first N seeds (the same starts, stacks and expectations) and
one more, `NAME[all seeds]`, over all of them with the `slow` marker, so a quick suite
checks every scenario and `-m slow` every seed.

`--loc-twin-baseline=DIR_OR_FILE` gates the sweep items as `twin sweep FILE --baseline` does
(docs/sweeps.md): a directory holds one `<scenario file stem>.json` per sweep item (a sweep
item without one fails), a file is the baseline of the one scenario it names.

Fixtures: `run_scenario` (run a scenario file or Scenario, one stack, and get its RunResult),
`loc_twin_simulation` (a factory of twin Simulations of a scenario's world, robot and start,
closed after the test).
"""

from __future__ import annotations

from pathlib import Path

import pytest

from harness.scenario.loader import ScenarioError, load_scenario
from harness.threads import limit_threads


def pytest_addoption(parser):
    from harness.scenario.gates import DEFAULT_ALPHA, DEFAULT_MARGIN, DEFAULT_TIMING_MARGIN

    group = parser.getgroup("loc-twin", "loc-twin scenario files and regression gates (docs/pytest.md)")
    group.addoption("--loc-twin-scenarios", metavar="DIR", action="append", default=[],
                    help="collect the scenario files in DIR as tests (repeatable)")
    parser.addini("loc_twin_scenarios", "folders whose scenario files are collected as tests (relative to the "
                                        "rootdir)", type="paths", default=[])
    group.addoption("--loc-twin-seeds", metavar="N", type=int, default=None,
                    help="sweep items run at most the first N seeds of their scenario; a scenario with more is "
                         "collected once more as NAME[all seeds], marked slow")
    parser.addini("loc_twin_seeds", "as --loc-twin-seeds (empty: every seed)", default="")
    group.addoption("--loc-twin-baseline", metavar="DIR_OR_FILE", default=None,
                    help="compare every sweep item with a saved `twin sweep FILE --json`: DIR/<file stem>.json, "
                         "or the one scenario a FILE names; a regression fails the item")
    group.addoption("--loc-twin-alpha", type=float, default=DEFAULT_ALPHA, help="the gates' significance level")
    group.addoption("--loc-twin-margin", type=float, default=DEFAULT_MARGIN,
                    help="smallest worsening of a rate (absolute) or Cliff's delta of a per-run metric")
    group.addoption("--loc-twin-timing-margin", type=float, default=DEFAULT_TIMING_MARGIN,
                    help="smallest relative worsening of an asserted timing ratio's median")


def scenario_folders(config) -> set[Path]:
    """The folders whose scenario files are collected (option, then ini)."""
    given = [Path(d) for d in config.getoption("loc_twin_scenarios")] + list(config.getini("loc_twin_scenarios"))
    folders = set()
    for folder in given:
        folder = (folder if folder.is_absolute() else Path(config.invocation_params.dir) / folder).resolve()
        if not folder.is_dir():
            raise pytest.UsageError(f"--loc-twin-scenarios / loc_twin_scenarios: {folder} is not a folder")
        folders.add(folder)
    return folders


def seed_cap(config) -> int | None:
    """The seeds a sweep item runs at most (option, then ini), None for every seed."""
    given = config.getoption("loc_twin_seeds")
    if given is None and str(config.getini("loc_twin_seeds")).strip():
        try:
            given = int(config.getini("loc_twin_seeds"))
        except ValueError:
            raise pytest.UsageError(f"loc_twin_seeds: must be a whole number, got "
                                    f"{config.getini('loc_twin_seeds')!r}") from None
    if given is not None and given < 1:
        raise pytest.UsageError(f"--loc-twin-seeds / loc_twin_seeds: must be at least 1, got {given}")
    return given


def capped_seeds(config, scenario) -> int | None:
    """The seeds an item of `scenario` runs under the cap: the cap where the scenario has more
    seeds, else None (the scenario's own count)."""
    cap = config.stash[_SEED_CAP] if _SEED_CAP in config.stash else seed_cap(config)
    return cap if cap is not None and scenario.seeds > cap else None


_FOLDERS = pytest.StashKey[set]()
_SHARED_RUNS = pytest.StashKey[dict]()  # run_scenario(path, share=True): {resolved path: RunResult}
_SEED_CAP = pytest.StashKey[object]()


def pytest_configure(config):
    limit_threads()  # one thread per numeric pool, as every harness process (harness/threads.py)
    config.stash[_FOLDERS] = scenario_folders(config)
    config.stash[_SEED_CAP] = seed_cap(config)


def pytest_collection_finish(session):
    """A baseline FILE that no selected sweep item runs gates nothing: a usage error, not a pass."""
    from harness.scenario import gates

    option = session.config.getoption("loc_twin_baseline")
    if option is None or Path(option).is_dir():
        return
    try:
        name = gates.load_baseline(option)["scenario"]
    except gates.BaselineError as err:
        raise pytest.UsageError(f"--loc-twin-baseline: {err}") from None
    if not any(isinstance(i, ScenarioItem) and i.scenario.name == name and i.is_sweep() for i in session.items):
        raise pytest.UsageError(f"--loc-twin-baseline {option}: a baseline of scenario {name!r}, "
                                "which no selected sweep item runs")


def pytest_collect_file(parent, file_path):
    if file_path.suffix in (".yaml", ".yml") and file_path.resolve().parent in parent.config.stash[_FOLDERS]:
        return ScenarioFile.from_parent(parent, path=file_path)
    return None


class ScenarioFile(pytest.File):
    def collect(self):
        try:
            scenario = load_scenario(self.path)
        except ScenarioError as err:
            yield BrokenScenario.from_parent(self, name=self.path.stem, error=str(err))
            return
        item = ScenarioItem.from_parent(self, name=scenario.name, scenario=scenario,
                                        seeds=capped_seeds(self.config, scenario))
        if "long" in scenario.tags:
            item.add_marker(pytest.mark.slow)
        yield item
        if item.seeds is not None and "long" not in scenario.tags:
            every = ScenarioItem.from_parent(self, name=f"{scenario.name}[all seeds]", scenario=scenario)
            every.add_marker(pytest.mark.slow)
            yield every


class ScenarioFailed(Exception):
    pass


def is_sweep(scenario) -> bool:
    """Several start locations or seeds (what --loc-twin-baseline gates)."""
    from harness.scenario.runner import start_locations
    return scenario.seeds > 1 or len(start_locations(scenario, 0)) > 1


def scenario_results(scenario, seeds: int | None = None, shared: dict | None = None) -> tuple[list, str]:
    """What a scenario item runs, and the metric table it prints: every stack checked on its
    map first (a refused method or parameter raises ScenarioError); a sweep (two workers) or
    stacks compared (one run each: in this process, cheaper than starting workers) through
    run_comparison over the first `seeds` seeds (None: the scenario's), so that compare_expect
    is checked; one stack's one run in this process, or the run a test already made of this
    file (`shared`: {resolved file path: RunResult}, the `run_scenario` fixture's share=True)."""
    from harness.scenario.sweep import check_stacks, format_comparison, run_comparison

    if is_sweep(scenario) or scenario.variants:
        results = run_comparison(scenario, seeds=seeds, jobs=2 if is_sweep(scenario) else 1)  # checks the stacks
        return results, format_comparison(results)
    from harness.scenario.report import format_run
    from harness.scenario.runner import run_scenario
    check_stacks(scenario, scenario.expand())
    ran = (shared or {}).pop(Path(scenario.path).resolve(), None)
    results = [ran] if ran is not None else [run_scenario(row, seed=0) for row in scenario.expand()]
    return results, "\n\n".join(format_run(r) for r in results)


class ScenarioItem(pytest.Item):
    def __init__(self, *, scenario, seeds: int | None = None, **kw):
        """`seeds`: run the scenario's first `seeds` seeds (--loc-twin-seeds), None: all of them."""
        super().__init__(**kw)
        self.scenario, self.seeds = scenario, seeds

    def is_sweep(self) -> bool:
        return is_sweep(self.scenario)

    def runtest(self):
        baseline = self.baseline() if self.is_sweep() else None  # refused before any run when it does not fit
        try:  # a method or parameter the stack refuses: the file's error, not a traceback
            results, text = scenario_results(self.scenario, self.seeds, self.config.stash.get(_SHARED_RUNS, None))
        except ScenarioError as err:
            raise ScenarioFailed(f"invalid scenario file: {err}") from None
        if baseline is not None and not results[0].interrupted:
            from harness.scenario import gates
            from harness.scenario.sweep import comparison_json
            where, old = baseline
            gate = {"alpha": self.config.getoption("loc_twin_alpha"),
                    "margin": self.config.getoption("loc_twin_margin"),
                    "timing_margin": self.config.getoption("loc_twin_timing_margin")}
            findings = gates.compare(old, comparison_json(results), baseline=where, **gate)
            text += "\n" + gates.format_findings(findings, where, **gate)
            if any(f.regression for f in findings):
                self.add_report_section("call", "metrics", text)
                raise ScenarioFailed(text)
        self.add_report_section("call", "metrics", text)
        if not all(r.verdict for r in results):
            raise ScenarioFailed(text)

    def baseline(self) -> tuple[str, dict] | None:
        """(file, document) of this sweep item's baseline under --loc-twin-baseline, checked
        against the scenario; None when the option is not given or names another scenario's file."""
        from harness.scenario import gates

        option = self.config.getoption("loc_twin_baseline")
        if option is None:
            return None
        given = Path(option)
        path = given / f"{self.path.stem}.json" if given.is_dir() else given
        if given.is_dir() and not path.is_file():
            raise ScenarioFailed(f"--loc-twin-baseline {given}: no baseline {path.name} for this sweep; "
                                 f"write one with twin sweep {self.path} --json > {path}")
        try:
            old = gates.load_baseline(path)
            if not given.is_dir() and old.get("scenario") != self.scenario.name:
                return None  # a file gates the one scenario it names
            gates.match_baseline(old, self.scenario.name,
                                 [(row.label, row.stack.method) for row in self.scenario.expand()], str(path))
        except gates.BaselineError as err:
            raise ScenarioFailed(f"--loc-twin-baseline: {err}") from None
        return str(path), old

    def repr_failure(self, excinfo, style=None):
        if isinstance(excinfo.value, ScenarioFailed):
            return f"scenario {self.scenario.name} ({self.path.name}) failed:\n{excinfo.value}"
        return super().repr_failure(excinfo, style)

    def reportinfo(self):
        return self.path, 0, f"scenario: {self.scenario.name}"


class BrokenScenario(pytest.Item):
    def __init__(self, *, error, **kw):
        super().__init__(**kw)
        self.error = error

    def runtest(self):
        raise ScenarioFailed(self.error)

    def repr_failure(self, excinfo, style=None):
        return f"invalid scenario file: {excinfo.value}"

    def reportinfo(self):
        return self.path, 0, f"scenario file: {self.path.name}"


@pytest.fixture
def run_scenario(request):
    """`run_scenario(scenario_or_path, seed=0, start=None, record=None, share=False)`: one run of
    a single-stack scenario (a comparison's stacks: run each of `load_scenario(p).expand()`),
    its RunResult (`.verdict`, `.metrics`, `.checks`, `.failures`). `share=True` (a collected
    scenario file's path, seed 0, no start or record: the run its item makes): that item takes
    this run instead of running the file again, when it comes later in the session."""
    from harness import api

    def run(scenario, *, seed: int = 0, start: str | None = None, record=None, share: bool = False):
        if share and (not isinstance(scenario, (str, Path)) or seed != 0 or start is not None or record is not None):
            raise ValueError("run_scenario(share=True) takes a scenario file's path, seed 0, no start or record")
        loaded = api.as_scenario(scenario)
        result = api.run_scenario(loaded, seed=seed, start=start, record=record)
        if share and not loaded.variants:
            request.config.stash.setdefault(_SHARED_RUNS, {})[Path(loaded.path).resolve()] = result
        return result

    return run


@pytest.fixture
def loc_twin_simulation():
    """`loc_twin_simulation(scenario_or_path, seed=0, start=None)`: a twin.sim.Simulation of the
    scenario's world (with its `changes:`), robot and start pose; closed after the test."""
    from harness import api

    made = []

    def make(scenario, *, seed: int = 0, start: str | None = None):
        sim = api.simulation(api.as_scenario(scenario), seed=seed, start=start)
        made.append(sim)
        return sim

    yield make
    for sim in made:
        sim.close()
