"""compare_expect: a compared stack's sweep metric against another's, as a check of the sweep
(the speed claims of paper 001's Table 3 are ratios to reference work timed in the same runs)."""

import json

import pytest

from harness.scenario.loader import ScenarioError, load_scenario
from harness.scenario.sweep import format_comparison, run_comparison

BASE = """
name: across
world: {preset: paper001_corridor}
robot: {name: kobuki}
start: {pose: {x: 2.0, y: 0.925, yaw_deg: 0}, initial_pose_known: true}
script:
  - drive: {distance: 1.0, speed: 0.5}
duration_limit: 30
seeds: 2
compare:
  - {label: A, stack: {method: dead_reckoning}}
  - {label: B, stack: {method: dead_reckoning}}
expect: {run: [{metric: final_position_error, "<=": 0.5, unit: m, source: "goal"}]}
"""


def _scenario(tmp_path, across: str):
    path = tmp_path / "across.yaml"
    path.write_text(BASE + "compare_expect:\n" + across)
    return load_scenario(path)


def test_a_comparison_holds_or_fails_the_row_of_its_stack(tmp_path):
    # two identical stacks: A's update_time_ratio is within 1000 x B's and never below a millionth of it
    scenario = _scenario(tmp_path, """\
  - {metric: update_time_ratio, of: A, "<": B, times: 1000, source: "goal: same cost"}
  - {metric: update_time_ratio, of: A, "<": B, times: 0.000001, source: "goal: impossible"}
""")
    a, b = run_comparison(scenario, jobs=1)
    held, failed = [c for c in a.checks if c.metric == "update_time_ratio"]
    assert held.ok and not failed.ok and not a.verdict and b.verdict
    assert held.measured == a.metrics["update_time_ratio"] > 0
    assert held.expected == pytest.approx(1000 * b.metrics["update_time_ratio"])
    assert "against 1e-06 x B's" in failed.source
    assert "FAIL" in format_comparison([a, b])


@pytest.mark.parametrize("across, where, what", [
    ('  - {metric: update_time_ratio, of: C, "<": B, source: s}\n', "compare_expect[0].of", "one of"),
    ('  - {metric: update_time_ratio, of: A, "<": A, source: s}\n', "compare_expect[0].<", "with itself"),
    ('  - {metric: final_position_error, of: A, "<": B, source: s}\n', "compare_expect[0].metric",
     "unknown sweep metric"),
    ('  - {metric: update_time_ratio, of: A, "<": B}\n', "compare_expect[0]", "source"),
    ('  - {metric: update_time_ratio, of: A, "==": B, source: s}\n', "compare_expect[0]", "unknown key"),
    ('  - {metric: update_time_ratio, of: A, "<": B, times: 0, source: s}\n', "compare_expect[0].times", "positive"),
])
def test_a_comparison_that_cannot_be_made_is_refused_naming_the_field(tmp_path, across, where, what):
    with pytest.raises(ScenarioError) as err:
        _scenario(tmp_path, across)
    assert where in str(err.value) and what in str(err.value), str(err.value)


def test_compare_expect_needs_compared_stacks(tmp_path):
    text = BASE.replace("compare:\n  - {label: A, stack: {method: dead_reckoning}}\n"
                        "  - {label: B, stack: {method: dead_reckoning}}\n", "stack: {method: dead_reckoning}\n")
    path = tmp_path / "alone.yaml"
    path.write_text(text + 'compare_expect:\n  - {metric: update_time_ratio, of: A, "<": B, source: s}\n')
    with pytest.raises(ScenarioError, match="compares none"):
        load_scenario(path)


def test_a_scenario_item_of_one_run_per_stack_checks_its_compare_expect(tmp_path):
    """The pytest item of a comparison with one start and one seed (paper000_markov_small's
    shape) runs its stacks as a comparison (in this process), so its compare_expect is
    checked; it used to run each stack alone and pass whatever compare_expect said."""
    from harness.pytest_plugin import scenario_results

    path = tmp_path / "across.yaml"
    path.write_text(BASE.replace("seeds: 2\n", "") + "compare_expect:\n"
                    '  - {metric: update_time_ratio, of: A, "<": B, times: 0.000001, source: "goal: impossible"}\n')
    scenario = load_scenario(path)
    assert scenario.seeds == 1
    (a, b), text = scenario_results(scenario)
    assert [len(a.runs), len(b.runs)] == [1, 1] and a.jobs == 1
    (failed,) = [c for c in a.checks if c.metric == "update_time_ratio"]
    assert not failed.ok and not a.verdict and b.verdict and "FAIL" in text
    # a sweep capped to its first seed (the default suite's loc_twin_seeds): still checked
    (a, b), _ = scenario_results(_scenario(tmp_path, '  - {metric: update_time_ratio, of: A, "<": B, times: 0.000001, '
                                                     'source: "goal: impossible"}\n'), seeds=1)
    assert [r.seed for r in a.runs + b.runs] == [0, 0] and not a.verdict


def test_twin_run_of_a_comparison_checks_its_compare_expect(tmp_path, capsys):
    """`twin run` runs each stack once; compare_expect is checked on those runs, so an
    impossible comparison fails the run (exit 1, the comparison in the table) and a
    comparison that holds leaves it passing."""
    from harness.cli import EXIT_FAILED, EXIT_OK, main

    text = BASE.replace("seeds: 2\n", "") + "compare_expect:\n"
    impossible = tmp_path / "impossible.yaml"
    impossible.write_text(text + '  - {metric: update_time_ratio, of: A, "<": B, times: 0.000001, source: "goal: x"}\n')
    assert main(["run", str(impossible), "--json"]) == EXIT_FAILED
    doc = json.loads(capsys.readouterr().out)
    checks = [c for row in doc["rows"] for c in row["expectations"] if c["metric"] == "update_time_ratio"]
    assert len(checks) == 1 and not checks[0]["ok"] and "against 1e-06 x B's" in checks[0]["source"]
    assert doc["verdict"] == "fail" and [row["verdict"] for row in doc["rows"]] == ["fail", "pass"]
    holds = tmp_path / "holds.yaml"
    holds.write_text(text + '  - {metric: update_time_ratio, of: A, "<": B, times: 1000000, source: "goal: x"}\n')
    assert main(["run", str(holds)]) == EXIT_OK
    assert "against 1e+06 x B's" in capsys.readouterr().out
