"""pytest collects every scenario file here as a test item.

A scenario with one start and one seed is one run; one with several start locations or
seeds is one sweep item. A scenario that compares stacks (`compare:`) is one item too: all
its stacks run, and it fails when any of them misses its expectations. A failure prints the metric table the terminal shows for
`twin run` / `twin sweep`. Scenarios tagged `long` carry the `slow` marker and stay out of
the default suite (`pytest -m slow scenarios/` runs them).
"""

from __future__ import annotations

from pathlib import Path

import pytest

from harness.scenario.loader import ScenarioError, load_scenario


HERE = Path(__file__).resolve().parent


def pytest_collect_file(parent, file_path):
    # scenario files sit directly in scenarios/; subfolders (params/) hold other YAML
    if file_path.suffix in (".yaml", ".yml") and file_path.name != "conftest.yaml" \
            and file_path.resolve().parent == HERE:
        return ScenarioFile.from_parent(parent, path=file_path)
    return None


class ScenarioFile(pytest.File):
    def collect(self):
        try:
            scenario = load_scenario(self.path)
        except ScenarioError as err:
            yield BrokenScenario.from_parent(self, name=self.path.stem, error=str(err))
            return
        item = ScenarioItem.from_parent(self, name=scenario.name, scenario=scenario)
        if "long" in scenario.tags:
            item.add_marker(pytest.mark.slow)
        yield item


class ScenarioFailed(Exception):
    pass


class ScenarioItem(pytest.Item):
    def __init__(self, *, scenario, **kw):
        super().__init__(**kw)
        self.scenario = scenario

    def is_sweep(self) -> bool:
        from harness.scenario.runner import start_locations
        return self.scenario.seeds > 1 or len(start_locations(self.scenario, 0)) > 1

    def runtest(self):
        if self.is_sweep():
            from harness.scenario.sweep import format_comparison, run_comparison
            results = run_comparison(self.scenario, jobs=2)
            text = format_comparison(results)
        else:
            from harness.scenario.report import format_run
            from harness.scenario.runner import run_scenario
            results = [run_scenario(row, seed=0) for row in self.scenario.expand()]
            text = "\n\n".join(format_run(r) for r in results)
        self.add_report_section("call", "metrics", text)
        if not all(r.verdict for r in results):
            raise ScenarioFailed(text)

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
