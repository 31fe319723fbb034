"""`twin map-text` on every floor in one run, on map worlds, and merging per-floor files
into one landmark file (stack/text/landmark_map.py's format)."""

from __future__ import annotations

import math
from pathlib import Path

import pytest
import yaml

from harness.cli import EXIT_BAD_INPUT, EXIT_OK, main
from stack.text.landmark_map import TextLandmark, TextLandmarkMap
from twin.map_export import landmarks

ROOT = Path(__file__).resolve().parents[1]
OFFICE = ROOT / "scenarios" / "maps" / "office"
# goal: as tests/test_text_mapping.py, twice paper 001's 0.05 m success criterion
MAX_LANDMARK_ERROR = 0.10
TWO_FLOORS = """name: short
floors: [2, 3]
corridor:
  length: 12.0
  width: 1.85
  doors: [{position: 4.0}]
"""


def truth(world) -> dict[str, tuple[float, float]]:
    return {lm["text"]: (lm["pose"]["x"], lm["pose"]["y"]) for lm in landmarks(world)}


def test_every_floor_in_one_run_gives_one_file(tmp_path, capsys):
    from twin.world_spec import load_world_spec

    spec = tmp_path / "short.yaml"
    spec.write_text(TWO_FLOORS)
    out = tmp_path / "all.yaml"
    assert main(["map-text", "--spec", str(spec), "--out", str(out)]) == EXIT_OK
    assert "2/2 plates mapped on floor(s) 2, 3" in capsys.readouterr().out
    doc = yaml.safe_load(out.read_text())
    assert doc["map_floor"] is None  # the landmarks span two floors
    found = TextLandmarkMap.load(out)
    expected = truth(load_world_spec(spec))
    assert set(found.landmarks) == set(expected) == {"201", "301"}
    for text, (x, y) in expected.items():
        lm = found.get(text)
        assert lm.floor == int(text[0]) and math.hypot(lm.x - x, lm.y - y) <= MAX_LANDMARK_ERROR


def landmark_file(path: Path, *items: TextLandmark) -> Path:
    TextLandmarkMap(list(items)).save(path, map_floor=items[0].floor)
    return path


def test_merge_per_floor_files(tmp_path, capsys):
    a = landmark_file(tmp_path / "f5.yaml", TextLandmark("501", 5, "door", 3.0, 2.0, -math.pi / 2),
                      TextLandmark("5F", 5, "elevator", 51.6, 2.1, -math.pi / 2))
    b = landmark_file(tmp_path / "f6.yaml", TextLandmark("601", 6, "door", 3.0, 2.0, -math.pi / 2))
    out = tmp_path / "all.yaml"
    assert main(["map-text", "--merge", str(a), str(b), "--out", str(out)]) == EXIT_OK
    merged = TextLandmarkMap.load(out)
    assert set(merged.landmarks) == {"501", "5F", "601"} and merged.get("601").floor == 6
    assert yaml.safe_load(out.read_text())["map_floor"] is None
    capsys.readouterr()
    assert main(["map-text", "--merge", str(a), str(a), "--out", str(tmp_path / "twice.yaml")]) == EXIT_BAD_INPUT
    assert f"{a}: text '501' is also in {a}" in capsys.readouterr().err
    bad = tmp_path / "bad.yaml"
    bad.write_text("landmarks: [{text: '701'}]\n")
    assert main(["map-text", "--merge", str(a), str(bad), "--out", str(out)]) == EXIT_BAD_INPUT
    assert f"{bad}: field 'landmarks[0]'" in capsys.readouterr().err
    assert main(["map-text", "--merge", str(a), "--out", str(a)]) == EXIT_BAD_INPUT  # never overwrite an input


def test_map_world_without_plates_and_world_without_start_are_refused(tmp_path, capsys):
    assert main(["map-text", "--map", str(OFFICE / "map.yaml"), "--out", str(tmp_path)]) == EXIT_BAD_INPUT
    assert "has no plates" in capsys.readouterr().err
    assert main(["map-text", "--spec", str(OFFICE / "building.yaml"), "--out", str(tmp_path)]) == EXIT_BAD_INPUT
    assert "give the start pose" in capsys.readouterr().err
    assert main(["map-text", "paper001_corridor", "--spec", str(OFFICE / "building.yaml"),
                 "--out", str(tmp_path)]) == EXIT_BAD_INPUT
    assert "give one of a preset name" in capsys.readouterr().err


@pytest.mark.slow
def test_map_world_plates_are_mapped(tmp_path, capsys):
    """The office map world (32 s): every plate of map.plates found by the moving strategy."""
    from twin.world_spec import load_world_spec

    out = tmp_path / "office.yaml"
    assert main(["map-text", "--spec", str(OFFICE / "building.yaml"), "--start", "1.0,5.925,0",
                 "--out", str(out)]) == EXIT_OK
    found = TextLandmarkMap.load(out)
    for text, (x, y) in truth(load_world_spec(OFFICE / "building.yaml")).items():
        assert math.hypot(found.get(text).x - x, found.get(text).y - y) <= MAX_LANDMARK_ERROR, text
