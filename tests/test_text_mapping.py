"""A text-mapping run (paper 001 sec. 3.3) finds every plate of the corridor, compared with
the world's exported landmarks.yaml."""

import math

import pytest

from stack.text.landmark_map import LandmarkMapError, TextLandmarkMap
from twin.map_export import export_map
from twin.presets import preset
from harness.text_mapping import map_text

# goal: twice paper 001's 0.05 m success criterion, and far inside Text-MCL's seeding
# ellipse (door width along the corridor, a quarter of its width across)
MAX_LANDMARK_ERROR = 0.10
# goal: Text-MCL seeds headings from the plate's facing, and paper 001 succeeds within 0.5 deg
MAX_FACING_ERROR_DEG = 0.5


@pytest.fixture(scope="module")
def mapped(tmp_path_factory):
    world = preset("paper001_corridor")
    out = tmp_path_factory.mktemp("textmap")
    export_map(world, out)
    result = map_text(world, seed=0)
    result.landmarks.save(out / "text_landmarks.yaml", map_floor=5)
    return result, TextLandmarkMap.load(out / "landmarks.yaml"), TextLandmarkMap.load(out / "text_landmarks.yaml")


def test_every_plate_is_found_near_its_true_place(mapped):
    result, truth, found = mapped
    assert result.visits == len(truth) == 11
    assert set(found.landmarks) == set(truth.landmarks)
    for text, lm in truth.landmarks.items():
        got = found.get(text)
        assert math.hypot(got.x - lm.x, got.y - lm.y) <= MAX_LANDMARK_ERROR, text
        facing_error = math.degrees(abs(math.atan2(math.sin(got.yaw - lm.yaw), math.cos(got.yaw - lm.yaw))))
        assert facing_error <= MAX_FACING_ERROR_DEG, (text, facing_error)
        assert (got.floor, got.kind) == (lm.floor, lm.kind)


def test_landmark_file_errors_name_the_field(tmp_path):
    bad = tmp_path / "l.yaml"
    bad.write_text("landmarks:\n  - {text: '501', floor: 5, kind: door}\n")
    with pytest.raises(LandmarkMapError, match=r"l.yaml: field 'landmarks\[0\]'"):
        TextLandmarkMap.load(bad)
    with pytest.raises(LandmarkMapError, match="cannot read"):
        TextLandmarkMap.load(tmp_path / "missing.yaml")
