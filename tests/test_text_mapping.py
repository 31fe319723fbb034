"""A text-mapping run (paper 001 sec. 3.3) finds every plate of the corridor, compared with
the world's exported landmarks.yaml: in the default suite on paper 001's corridor cut to three
doors and the elevator, on the whole corridor (eleven plates) with -m slow."""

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


# paper 001's corridor cut to its first three doors and the elevator (1.6 m from the end, as
# in the full corridor): the default suite's mapping run, a third of the full one's drive
SHORT_CORRIDOR = {"corridor": {"length": 17.0, "elevator": {"position": 15.4},
                               "doors": [{"position": x, "depth": 0.15} for x in (3.0, 8.15, 13.3)]}}


def mapping(world, out):
    export_map(world, out)
    result = map_text(world, seed=0)
    result.landmarks.save(out / "text_landmarks.yaml", map_floor=5)
    return result, TextLandmarkMap.load(out / "landmarks.yaml"), TextLandmarkMap.load(out / "text_landmarks.yaml")


@pytest.fixture(scope="module")
def mapped(tmp_path_factory):
    return mapping(preset("paper001_corridor", SHORT_CORRIDOR), tmp_path_factory.mktemp("textmap"))


def assert_every_plate_found_near_its_true_place(mapped, plates: int):
    result, truth, found = mapped
    assert result.visits == len(truth) == plates
    assert set(found.landmarks) == set(truth.landmarks)
    for text, lm in truth.landmarks.items():
        got = found.get(text)
        assert math.hypot(got.x - lm.x, got.y - lm.y) <= MAX_LANDMARK_ERROR, text
        facing_error = math.degrees(abs(math.atan2(math.sin(got.yaw - lm.yaw), math.cos(got.yaw - lm.yaw))))
        assert facing_error <= MAX_FACING_ERROR_DEG, (text, facing_error)
        assert (got.floor, got.kind) == (lm.floor, lm.kind)


def test_every_plate_is_found_near_its_true_place(mapped):
    assert_every_plate_found_near_its_true_place(mapped, 4)  # three doors and the elevator


@pytest.mark.slow
def test_every_plate_of_paper001s_corridor_is_found_near_its_true_place(tmp_path):
    assert_every_plate_found_near_its_true_place(mapping(preset("paper001_corridor"), tmp_path), 11)


def test_landmark_file_errors_name_the_field(tmp_path):
    bad = tmp_path / "l.yaml"
    bad.write_text("landmarks:\n  - {text: '501', floor: 5, kind: door}\n")
    with pytest.raises(LandmarkMapError, match=r"l.yaml: field 'landmarks\[0\]'"):
        TextLandmarkMap.load(bad)
    with pytest.raises(LandmarkMapError, match="cannot read"):
        TextLandmarkMap.load(tmp_path / "missing.yaml")
