"""The map is not the world: `changes:` made after mapping, a stack's own `stack.map`,
Text-MCL's plate_confirmation and the wrong_jumps metric (issue 12). No simulator runs
here; scenarios/paper001_stale_plates.yaml runs the whole thing."""

from __future__ import annotations

import textwrap
from pathlib import Path

import numpy as np
import pytest

from harness.scenario import ScenarioError, load_scenario
from harness.scenario.changes import (ChangeError, CloseDoor, MoveClutter, OpenDoor, RemovePlate, SwapPlates,
                                      apply_changes)
from harness.scenario.metrics import Sample, sweep_metrics, wrong_jumps
from stack.maps import OccupancyGrid
from stack.text.plate_confirmation import PlateConfirmation, Sighting
from twin.geometry import floor_geometry
from twin.map_export import rasterise
from twin.presets import preset

ROOT = Path(__file__).resolve().parents[1]

SCENARIO = """\
name: stale
world: {preset: paper001_corridor, floor: 5}
robot: {name: kobuki}
start: {pose: {x: 6.0, y: 0.925, yaw_deg: 0}, initial_pose_known: true}
script:
  - drive: {distance: 1.0, speed: 0.3}
expect:
  run:
    - {metric: wrong_jumps, "==": 0, source: goal}
"""


def scenario_file(tmp_path: Path, extra: str) -> Path:
    path = tmp_path / "stale.yaml"
    path.write_text(SCENARIO + textwrap.dedent(extra))
    return path


# --- changes -----------------------------------------------------------------------------------
def plates(world, floor=5):
    return [world.room_number(floor, i) if d.has_plate else None for i, d in enumerate(world.corridor.doors)]


def test_swap_and_remove_change_the_simulated_world_only():
    mapped = preset("paper001_corridor", {"floors": [5, 6]})
    now = apply_changes(mapped, (SwapPlates(("504", "506")), RemovePlate("508")))
    assert plates(now)[3:8] == ["506", "505", "504", "507", None]
    assert plates(now, 6)[3:8] == ["606", "605", "604", "607", None]  # every floor has the same doors
    assert plates(mapped)[3:8] == ["504", "505", "506", "507", "508"]  # the world as mapped is untouched


def test_changes_the_world_cannot_take_are_refused():
    world = preset("paper001_corridor", {"floors": [5, 6]})
    with pytest.raises(ChangeError, match=r"changes\[0\]\.swap_plates: no door shows plate '599'"):
        apply_changes(world, (SwapPlates(("504", "599")),))
    with pytest.raises(ChangeError, match="different floors"):
        apply_changes(world, (SwapPlates(("504", "606")),))
    with pytest.raises(ChangeError, match=r"changes\[1\]\.remove_plate: no door shows plate '508'"):
        apply_changes(world, (RemovePlate("508"), RemovePlate("508")))


def test_doors_opened_or_closed_and_clutter_moved_change_the_simulated_world_not_the_map():
    mapped = preset("paper001_corridor", {"clutter": [{"kind": "bin", "centre": [20.0, 0.4]}],
                                          "corridor": {"doors": [{"position": 3.0}, {"position": 8.15, "open_deg": 90}]}})
    now = apply_changes(mapped, (OpenDoor("501", 175.0), CloseDoor("502"), MoveClutter(0, (30.0, 0.4), None)))
    assert [d.open_deg for d in now.corridor.doors] == [175.0, 0.0]
    assert now.clutter[0].centre == (30.0, 0.4) and mapped.clutter[0].centre == (20.0, 0.4)
    grid = rasterise(floor_geometry(mapped, 5), 0.05, 0.25)  # the stack's map: the world as mapped
    moved = rasterise(floor_geometry(now, 5), 0.05, 0.25)

    def occupied(g, x, y):
        return bool(g.is_occupied(g.world_to_cell(np.array([[x, y]])))[0])

    assert occupied(grid, 20.0, 0.4) and not occupied(grid, 30.0, 0.4)
    assert occupied(moved, 30.0, 0.4) and not occupied(moved, 20.0, 0.4)


def test_loader_reads_changes_and_names_file_line_field(tmp_path):
    sc = load_scenario(scenario_file(tmp_path, "changes:\n  - swap_plates: [504, 506]\n  - remove_plate: '508'\n"))
    assert sc.changes == (SwapPlates(("504", "506")), RemovePlate("508"))
    for text, where, what in [
        ("changes:\n  - swap_plates: [504]\n", ":11: field 'changes[0].swap_plates'", "a pair of room numbers"),
        ("changes:\n  - swap_plates: [504, 599]\n", ":11: field 'changes[0].swap_plates'", "no door shows plate '599'"),
        ("changes:\n  - open_door: {room: 505, open_deg: 200}\n", ":11: field 'changes[0].open_door.open_deg'",
         "at most 180 deg"),
        ("changes:\n  - close_door: 505\n", ":11: field 'changes[0].close_door'", "door 505 is closed already"),
        ("changes:\n  - move_clutter: {index: 0, centre: [1, 1]}\n", ":11: field 'changes[0].move_clutter'",
         "the world has 0 clutter object(s)"),
        ("changes:\n  - move_clutter: {}\n", ":11: field 'changes[0].move_clutter.index'", "required"),
        ("changes:\n  - paint_wall: 1\n", ":11: field 'changes[0].paint_wall'", "allowed: swap_plates, remove_plate"),
    ]:
        with pytest.raises(ScenarioError) as err:
            load_scenario(scenario_file(tmp_path, text))
        assert where in str(err.value) and what in str(err.value), str(err.value)


# --- stack.map --------------------------------------------------------------------------------
def save_map(tmp_path: Path, origin=None, resolution=0.05) -> Path:
    grid = rasterise(floor_geometry(preset("paper001_corridor"), 5), resolution, 0.25)
    if origin is not None:
        grid = OccupancyGrid(grid.data, grid.resolution, origin)
    (tmp_path / "maps").mkdir(exist_ok=True)
    return grid.save(tmp_path / "maps" / "map.yaml")


def test_stack_map_is_relative_to_the_scenario_and_must_cover_the_start(tmp_path):
    save_map(tmp_path)
    sc = load_scenario(scenario_file(tmp_path, "stack: {method: dead_reckoning, map: maps/map.yaml}\n"))
    assert Path(sc.stack.map) == tmp_path / "maps" / "map.yaml"
    save_map(tmp_path, origin=(100.0, 100.0, 0.0))  # another frame: the start is off this map
    with pytest.raises(ScenarioError, match=r"stale\.yaml:10: field 'stack\.map': .* does not cover the world's "
                                            r"start \(start\.pose, x=6 y=0\.925\): it is outside its extent"):
        load_scenario(scenario_file(tmp_path, "stack: {method: dead_reckoning, map: maps/map.yaml}\n"))


def test_the_run_hands_the_stack_its_own_map_logs_the_changes_and_twin_run_will_not_overwrite_the_map(tmp_path, capsys):
    from harness.cli import main
    from harness.scenario.runner import run_scenario

    save_map(tmp_path, resolution=0.1)  # the exported map would be 0.05 m
    path = tmp_path / "maps" / "map.yaml"
    sc = load_scenario(scenario_file(tmp_path, "stack: {method: dead_reckoning, map: maps/map.yaml}\n"
                                               "changes: [{remove_plate: 502}]\n"))
    result = run_scenario(sc, seed=0)
    assert result.grid.resolution == pytest.approx(0.1)
    assert [(e.time, e.detail) for e in result.record.events if e.kind == "world_change"] == [(0.0, "plate 502 removed")]
    before = path.read_bytes()
    assert main(["run", str(sc.path), "--record", str(path)]) == 2
    assert "is the stack.map file" in capsys.readouterr().err and path.read_bytes() == before


def test_a_missing_or_broken_stack_map_names_file_and_field(tmp_path):
    with pytest.raises(ScenarioError, match=r"stale\.yaml:10: field 'stack\.map': cannot use the map .*nothing\.yaml"):
        load_scenario(scenario_file(tmp_path, "stack: {map: nothing.yaml}\n"))
    (tmp_path / "bad.yaml").write_text("image: map.pgm\nresolution: -1\n")
    with pytest.raises(ScenarioError, match=r"field 'stack\.map': cannot use the map .*bad\.yaml.*resolution"):
        load_scenario(scenario_file(tmp_path, "stack: {map: bad.yaml}\n"))


# --- plate confirmation --------------------------------------------------------------------------
def seen(text, x, odom_x, floor=5, t=0.0):
    return Sighting(t, text, floor, (x, 0.93, 1.5708), (odom_x, 0.0, 1.5708))


def test_none_reseeds_at_a_contradicting_plate_but_says_so():
    c = PlateConfirmation("none")
    d = c.judge(seen("506", 28.75, 12.45), track=(18.45, 0.93, 1.57), track_floor=5)
    assert d.reseed and "506 contradicts the track" in d.note and "10.30 m" in d.note


def test_second_plate_drops_a_moved_plate_and_confirms_a_kidnap():
    c = PlateConfirmation("second_plate")
    d = c.judge(seen("506", 28.75, 12.45), track=(18.45, 0.93, 1.57), track_floor=5)  # swapped plate
    assert not d.reseed and "until a second plate" in d.note
    d = c.judge(seen("505", 23.60, 17.60), track=(23.62, 0.93, 1.57), track_floor=5)  # agrees with the track
    assert d.reseed and "506 not confirmed" in d.note and c.held is None
    # kidnapped 15.45 m: the track is three doors behind; 505 then 506 agree with the odometry
    assert not c.judge(seen("505", 23.60, 7.10), track=(8.15, 0.93, 1.57), track_floor=5).reseed
    d = c.judge(seen("506", 28.75, 12.25), track=(13.30, 0.93, 1.57), track_floor=5)
    assert d.reseed and "confirmed by plate 505" in d.note
    # another floor contradicts even at the same x; two plates that disagree with the odometry confirm nothing
    assert not c.judge(seen("605", 23.60, 0.0, floor=6), track=(23.60, 0.93, 1.57), track_floor=5).reseed
    assert not c.judge(seen("609", 44.20, 5.15, floor=6), track=(28.75, 0.93, 1.57), track_floor=5).reseed


def test_without_a_confident_track_every_plate_seeds():
    c = PlateConfirmation("second_plate")
    assert c.judge(seen("506", 28.75, 0.0), track=None, track_floor=None) == c.judge(seen("501", 3.0, 0.0), None, None)
    assert c.judge(seen("501", 3.0, 0.0), None, None).reseed


def test_text_mcl_refuses_an_unknown_setting():
    from stack.localizer import StackConfigError
    from stack.registry import create_localizer
    import numpy as np

    grid = rasterise(floor_geometry(preset("paper001_corridor"), 5), 0.05, 0.25)
    params = {"landmarks": str(ROOT / "scenarios/maps/paper001_text_landmarks.yaml"), "plate_confirmation": "laser"}
    with pytest.raises(StackConfigError, match="plate_confirmation.*one of none, second_plate"):
        create_localizer("text_mcl", grid, params, np.random.default_rng(0))


# --- wrong_jumps ---------------------------------------------------------------------------------
def sample(t, truth_x, est_x, hyp=1):
    return Sample(time=t, travelled=t, true_pose=(truth_x, 0.9, 0.0), true_floor=5, estimate=(est_x, 0.9, 0.0),
                  position_std=0.01, hypotheses=hyp, update_seconds=0.0)


def test_wrong_jumps_counts_a_tracking_estimate_jumping_away_not_a_kidnap_or_a_recovery():
    stale = [sample(0, 18.0, 18.02), sample(1, 18.1, 28.4), sample(2, 18.2, 28.5), sample(3, 18.3, 18.31)]
    assert wrong_jumps(stale) == 1
    kidnap = [sample(0, 5.6, 5.62), sample(1, 21.1, 5.7), sample(2, 23.6, 23.61)]  # truth jumps, then recovery
    assert wrong_jumps(kidnap) == 0
    first_plate = [sample(0, 3.0, 0.0, hyp=0), sample(1, 3.0, 3.01)]  # "don't know" before the first plate
    assert wrong_jumps(first_plate) == 0
    m = sweep_metrics([{"wrong_jumps": 2.0}, {"wrong_jumps": 0.0}, {"crashed": 1}])
    assert m["total_wrong_jumps"] == 2 and m["wrong_jump_rate"] == pytest.approx(2 / 3)
