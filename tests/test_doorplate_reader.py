"""Doorplate reading (paper 001, sec. 3.2 and 3.4): decoding, voting, and reading the twin's
rendered plates at every door of the corridor."""

import math

import numpy as np
import pytest

from stack.msgs import Header, Image
from stack.text.doorplate_reader import DoorplateReader, _clear_edge_ink, _drop_nested, _group_lines, vote
from stack.text.room_numbers import decode
from twin.presets import preset
from twin.robots import robot_profile
from twin.sim import Simulation


@pytest.mark.parametrize("text, floor, room, kind", [
    ("507", 5, 7, "door"), ("1012", 10, 12, "door"), ("5F", 5, None, "elevator"), ("11F", 11, None, "elevator")])
def test_decode(text, floor, room, kind):
    meaning = decode(text)
    assert (meaning.floor, meaning.room, meaning.kind) == (floor, room, kind)


@pytest.mark.parametrize("text", ["", None, "50", "0512", "12345", "F5", "5FF", "000", "5O7"])
def test_decode_refuses_what_names_no_room(text):
    assert decode(text) is None


def test_best_two_of_three():
    assert vote(["507", "507", "501"]) == "507"
    assert vote(["507", None, "507"]) == "507"
    assert vote(["507", "501", "502"]) is None  # the votes disagree: no answer
    assert vote(["507", None, None]) is None
    assert vote([None, None, None]) is None


@pytest.fixture(scope="module")
def reader():
    r = DoorplateReader()
    yield r
    r.close()


@pytest.fixture(scope="module")
def captures():
    """The Kobuki at the corridor centre facing each door and the elevator."""
    world = preset("paper001_corridor")
    shots = []
    openings = list(world.corridor.doors) + [world.corridor.elevator]
    for k, opening in enumerate(openings):
        with Simulation(world, robot_profile("kobuki"), (opening.position, 0.925, math.pi / 2), seed=k) as sim:
            for _ in range(20):
                sim.step(0.0, 0.0)
            shots.append(sim.capture_image()[0])
    expected = [world.room_number(5, i) for i in range(len(world.corridor.doors))] + ["5F"]
    return shots, expected


def test_reads_every_plate_of_the_corridor(reader, captures):
    images, expected = captures
    read = [reader.read(image).text for image in images]
    assert read == expected


def test_plate_lies_in_the_upper_band(reader, captures):
    images, _ = captures
    box = reader.read(images[0]).box
    assert box.y + box.h < images[0].height / 2


def _image(data: np.ndarray, encoding="rgb8") -> Image:
    h, w = data.shape[:2]
    return Image(Header(), h, w, encoding, 0, w * (3 if data.ndim == 3 else 1), data)


def test_unreadable_inputs_give_no_answer(reader, captures):
    images, _ = captures
    blank = _image(np.full((960, 1280, 3), 128, np.uint8))
    assert reader.read(blank).text is None
    covered = images[0].data.copy()
    box = reader.read(images[0]).box
    covered[box.y - 20:box.y + box.h + 20, box.x - 30:box.x + box.w + 30] = 120  # tape over the plate
    assert reader.read(_image(covered)).text is None
    assert reader.read(_image(np.zeros((0, 0, 3), np.uint8))).text is None
    assert reader.read(_image(np.zeros((10, 10), np.float32), encoding="32FC1")).text is None  # unsupported


def test_floor_sign_gets_a_real_confidence(reader, captures):
    """Per-character confidences: Tesseract's word confidence scores a clean "5F" near 0."""
    images, expected = captures
    reading = reader.read(images[expected.index("5F")])
    assert reading.text == "5F" and reading.confidence > 50, reading


def test_counters_and_a_lost_glyph_do_not_split_the_line():
    """MSER reports the hole of an 8 as a blob of its own and may lose a glyph that touches its
    neighbour; neither may break "5?8" into two text boxes."""
    five, eight, hole = (100, 50, 18, 25), (150, 50, 18, 25), (154, 54, 10, 8)
    chars = _drop_nested([five, eight, hole])
    assert chars == [five, eight]
    lines = _group_lines(chars, height_ratio=1.6, gap_ratio=1.6)  # the 0 between them is missing
    assert len(lines) == 1 and (lines[0].x, lines[0].w, lines[0].chars) == (100, 68, 2)


def test_ink_touching_the_crop_edge_is_cleared():
    """The plate's frame and the wall reach the edge of a line's crop; its characters do not."""
    bw = np.full((60, 120), 255, np.uint8)
    bw[0:4, :] = 0  # the frame along the top
    bw[20:40, 30:40] = 0  # a character
    out = _clear_edge_ink(bw)
    assert out[0:4].min() == 255 and out[20:40, 30:40].max() == 0
