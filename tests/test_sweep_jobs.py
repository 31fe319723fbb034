"""What a sweep's jobs do beyond their runs: a worker is given the starts it ran before
(within the first seed still queued), and the twin is timed only where a run asserts it."""

from harness.scenario.loader import load_scenario
from harness.scenario.sweep import _pick, run_comparison

AMCL, TEXT = ("AMCL 500", "AMCL 5000"), ("Text-MCL 100",)


def test_a_worker_is_given_a_start_it_ran_before_of_the_first_seed_queued():
    queue = [(AMCL, "L03", 1), (TEXT, "L03", 1), (AMCL, "L04", 1), (TEXT, "L04", 1), (AMCL, "L04", 2)]
    assert _pick(queue, {(AMCL, "L04")}) == 2
    assert _pick(queue, {(TEXT, "L04")}) == 3
    assert _pick(queue, set()) == 0  # nothing of its own: the queue's order
    # a start it ran, queued only under a later seed, waits: the seed's runs stay together
    # (what a worker keeps between the runs of a seed, a capture's noise, is then used too)
    assert _pick(queue, {(AMCL, "L05"), (AMCL, "L01")}) == 0
    assert _pick([(AMCL, "L03", 1), (AMCL, "L04", 2)], {(AMCL, "L04")}) == 0


DRIVE = """
name: timed_or_not
world: {preset: paper001_corridor, overrides: {floors: [5]}, floor: 5}
robot: {name: kobuki, lidar: {range_max: 8.0}}
start:
  named: [{name: A, x: 1.0, y: 0.925, yaw_deg: 0}]
  initial_pose_known: true
script:
  - drive: {distance: 20.0, speed: 0.5}
duration_limit: 90
compare:
  - label: plain
    stack: {method: dead_reckoning}
    expect:
      run:
        - {metric: distance_travelled, ">=": 19.5, unit: m, source: "test: the drive ran"}
  - label: timed
    stack: {method: dead_reckoning, params: {}}
    script:  # ~40 simulated s: sure of the 8 reference runs a twin figure needs, under load too
      - drive: {distance: 20.0, speed: 0.5}
      - wait: {duration: 0.1}
    expect:
      run:
        - {metric: twin_real_time_factor_normalised, ">": 0, source: "test: the twin was timed"}
"""


def test_a_sweep_times_the_twin_only_in_runs_that_assert_a_twin_figure(tmp_path):
    path = tmp_path / "s.yaml"
    path.write_text(DRIVE)
    plain, timed = run_comparison(load_scenario(path), seeds=1, jobs=1)
    assert plain.runs[0].verdict and not [k for k in plain.runs[0].metrics if k.startswith("twin_")]
    assert timed.runs[0].verdict, timed.runs[0].failures
    assert timed.runs[0].metrics["twin_real_time_factor_normalised"] > 0


def test_stacks_sharing_a_drive_that_assert_no_twin_figure_time_no_twin(tmp_path):
    """The shared job's rule (`_group`): the twin is timed when any of its stacks asserts a
    twin_* figure (tests/test_tape.py); here none does."""
    path = tmp_path / "s.yaml"
    text = DRIVE.replace('    stack: {method: dead_reckoning, params: {}}\n    script:  # ~40 simulated s: sure of the 8 '
                         'reference runs a twin figure needs, under load too\n      - drive: {distance: 20.0, speed: 0.5}\n'
                         '      - wait: {duration: 0.1}\n', '    stack: {method: dead_reckoning, params: {}}\n')
    path.write_text(text.replace("twin_real_time_factor_normalised, \">\": 0", "distance_travelled, \">=\": 19.5"))
    scenario = load_scenario(path)
    from harness.scenario.sweep import share_groups
    assert share_groups(scenario.expand()) == [("plain", "timed")]  # one job, one simulation
    for result in run_comparison(scenario, seeds=1, jobs=1):
        assert result.runs[0].verdict, result.runs[0].failures
        assert not [k for k in result.runs[0].metrics if k.startswith("twin_")]
