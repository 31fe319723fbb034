"""docs/worlds.md documents every world-spec field, and its examples are world specs that load."""

from __future__ import annotations

import re
from dataclasses import fields
from pathlib import Path

import pytest
import yaml

from twin import world_spec as ws
from twin.geometry import floor_geometry

ROOT = Path(__file__).resolve().parents[1]
DOC = (ROOT / "docs" / "worlds.md").read_text()
BLOCKS = re.findall(r"^```yaml\n(.*?)^```$", DOC, re.MULTILINE | re.DOTALL)  # "```yaml fragment" excluded
SPEC_CLASSES = (ws.WorldSpec, ws.CorridorSpec, ws.DoorSpec, ws.ElevatorSpec, ws.PlateSpec, ws.WallSpec,
                ws.FurnitureSpec, ws.ClutterSpec, ws.MapWorldSpec, ws.MapPlateSpec)


@pytest.mark.parametrize("cls", SPEC_CLASSES, ids=lambda c: c.__name__)
def test_every_field_is_in_a_table(cls):
    rows = "\n".join(line for line in DOC.splitlines() if line.startswith("| `"))
    missing = [f.name for f in fields(cls) if f"`{f.name}`" not in rows and not re.search(
        rf"`[^`]*\.{f.name}[`,\s]", rows) and f"`{f.name}_deg`" not in rows and f"{f.name}_deg`" not in rows]
    assert not missing, f"docs/worlds.md has no table row for {cls.__name__}.{missing}"


def test_the_examples_load():
    assert len(BLOCKS) == 2
    corridor = ws.world_spec_from_dict(yaml.safe_load(BLOCKS[0]))
    assert {t.text for t in floor_geometry(corridor, 4).texts} == {"401", "451", "403", "4F"}
    office = ROOT / "scenarios" / "maps" / "office" / "building.yaml"
    shown = yaml.safe_load(BLOCKS[1])
    on_disk = yaml.safe_load(office.read_text())
    assert shown["map"]["plates"][0] == on_disk["map"]["plates"][0] and shown["name"] == on_disk["name"]
    assert ws.load_world_spec(office).map.plates[0].text == "301"
