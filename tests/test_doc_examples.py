"""docs/scenarios.md's worked examples are the files in scenarios/examples/, and they hold.

Each ```yaml block of the doc's "Worked examples" section sits under a line naming its file
(`scenarios/examples/NAME.yaml`:) and must be that file's text byte for byte; every file there
must be shown. Each file then runs as loc-twin's pytest plugin runs a scenario file (`scenario_results`:
one run at seed 0, or a sweep / the compared stacks through `run_comparison`, 2 jobs, over
the default suite's `loc_twin_seeds`; every seed under `-m slow`); the verdict must be
PASS, and a failure prints the metric table.
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from harness.pytest_plugin import capped_seeds, scenario_results
from harness.scenario.loader import load_scenario


ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs" / "scenarios.md"
EXAMPLES = ROOT / "scenarios" / "examples"
EXAMPLE_FILES = sorted(EXAMPLES.glob("*.yaml"))

# a line naming the file, then the block: ```yaml ... ``` (not "```yaml fragment")
NAMED_BLOCK = re.compile(r"^`(scenarios/examples/[^`\n]+)`:\n```yaml\n(.*?)^```$", re.MULTILINE | re.DOTALL)


def worked_examples_section() -> str:
    text = DOCS.read_text()
    start = text.index("\n## Worked examples\n")
    end = text.find("\n## ", start + 1)
    return text[start:] if end < 0 else text[start:end]


def doc_blocks() -> dict[str, str]:
    """{file path relative to the repository: the block's text} of the worked examples."""
    blocks: dict[str, str] = {}
    for name, body in NAMED_BLOCK.findall(worked_examples_section()):
        assert name not in blocks, f"docs/scenarios.md shows {name} twice"
        blocks[name] = body
    return blocks


def test_every_example_block_names_its_file():
    section = worked_examples_section()
    complete = re.findall(r"^```yaml$", section, re.MULTILINE)  # "```yaml fragment" excluded
    blocks = doc_blocks()
    assert len(blocks) == len(complete), (
        f"{len(complete)} ```yaml blocks in 'Worked examples' but {len(blocks)} directly under a line "
        "`scenarios/examples/NAME.yaml`:")
    shown = set(blocks)
    on_disk = {str(p.relative_to(ROOT)) for p in EXAMPLE_FILES}
    assert shown - on_disk == set(), f"docs/scenarios.md shows files that do not exist: {sorted(shown - on_disk)}"
    assert on_disk - shown == set(), f"example files docs/scenarios.md does not show: {sorted(on_disk - shown)}"
    assert len(on_disk) >= 4  # tracking, global sweep, kidnap, sensor faults


@pytest.mark.parametrize("path", EXAMPLE_FILES, ids=[p.stem for p in EXAMPLE_FILES])
def test_doc_shows_the_file_verbatim(path):
    name = str(path.relative_to(ROOT))
    blocks = doc_blocks()
    assert name in blocks, f"docs/scenarios.md 'Worked examples' does not show {name}"
    assert blocks[name] == path.read_text(), f"docs/scenarios.md's block for {name} differs from the file"


# every example at the default suite's seeds (the plugin's loc_twin_seeds cap), and an example
# of more seeds once more over all of them (slow)
CASES = [pytest.param(path, False, id=path.stem) for path in EXAMPLE_FILES] + [
    pytest.param(path, True, id=f"{path.stem}-all-seeds", marks=pytest.mark.slow)
    for path in EXAMPLE_FILES if load_scenario(path).seeds > 1]


@pytest.mark.parametrize("path, every_seed", CASES)
def test_example_passes(path, every_seed, request):
    scenario = load_scenario(path)
    assert "long" not in scenario.tags, f"{path.name}: a worked example runs in the default suite"
    results, text = scenario_results(scenario, None if every_seed else capped_seeds(request.config, scenario))
    print(text)
    assert results and all(r.verdict for r in results), f"{path.relative_to(ROOT)} failed:\n{text}"
