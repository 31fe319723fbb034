"""Paper 001's Table 1 experiment: plates read from the moving strategy's capture poses.

The default suite checks the experiment's bookkeeping on one seed (on the corridor cut to three
doors and the elevator; the whole corridor with -m slow); the full gate (the
paper's figures, 95.3 % one shot and 98.4 % best two of three for room numbers, over 10
seeds) is marked slow: `python -m pytest -m slow tests/test_recognition.py -s` (-s prints
the figures). It holds. Seeds 0-9: room numbers 300/300 (100 %) one shot, 100/100 best
two of three; the "5F" floor sign 29/30 and 10/10. Held-out seeds 10-19 (not used to
choose the reader's settings): 298/300 (99.3 %) and 100/100; 30/30 and 10/10. The
remaining misses are captures where MSER lost a line's last glyph (the box held "50" of
501 or 504, "5" of 5F, which name no room): no answer, which the vote absorbs.

Before, 2 seeds measured 85 % / 90 %, with 5 misread as 2, 3 or 9: the reader fed the
plate's frame to Tesseract's line mode, and the plates were drawn in a Hershey stroke
font; now edge-touching ink is cleared, Tesseract reads one word, and the plates are
printed in DejaVu Sans Bold (issue 6).
"""

import pytest

from twin.presets import preset
from harness.recognition import PAPER_TABLE1, format_recognition, recognition_sweep

PAPER_ONE_SHOT, PAPER_TWO_OF_THREE = PAPER_TABLE1["door"]  # paper 001, Table 1, room numbers


# paper 001's corridor cut to its first three doors and the elevator (as in test_text_mapping)
SHORT_CORRIDOR = {"corridor": {"length": 17.0, "elevator": {"position": 15.4},
                               "doors": [{"position": x, "depth": 0.15} for x in (3.0, 8.15, 13.3)]}}


def assert_one_seed_reads_every_plate_three_times(world, doors: int):
    result = recognition_sweep(world, seeds=1)
    assert result.visits == {"door": doors, "elevator": 1}
    assert result.captures == {"door": 3 * doors, "elevator": 3}
    wrong = sum(result.confusions.values())
    assert wrong == sum(result.captures.values()) - sum(result.one_shot_correct.values())
    assert result.one_shot("door") > 0.5  # far from guessing: most captures read right
    report = format_recognition(result, 1)  # what `twin recognize` prints
    assert f"({result.one_shot_correct['door']}/{3 * doors})" in report
    assert f"({result.voted_correct['door']}/{doors})" in report
    assert "95.3 % / 98.4 %" in report
    for (true, read), n in result.confusions.items():
        assert f"{true} -> {read}: {n}" in report


def test_one_seed_reads_every_plate_three_times():
    assert_one_seed_reads_every_plate_three_times(preset("paper001_corridor", SHORT_CORRIDOR), 3)


@pytest.mark.slow
def test_one_seed_reads_every_plate_of_paper001s_corridor_three_times():
    assert_one_seed_reads_every_plate_three_times(preset("paper001_corridor"), 10)


def _report(result, seeds: str) -> None:
    for kind in ("door", "elevator"):
        print(f"\nseeds {seeds}, {kind}: one shot {result.one_shot_correct[kind]}/{result.captures[kind]}"
              f" = {result.one_shot(kind):.1%}, best two of three {result.voted_correct[kind]}/"
              f"{result.visits[kind]} = {result.best_two_of_three(kind):.1%}")
    print(f"seeds {seeds}, confusions (true, read): {dict(result.confusions)}")


@pytest.mark.slow
def test_room_number_accuracy_reaches_table1():
    result = recognition_sweep(preset("paper001_corridor"), seeds=10)
    _report(result, "0-9")
    assert result.one_shot("door") >= PAPER_ONE_SHOT, result.confusions
    assert result.best_two_of_three("door") >= PAPER_TWO_OF_THREE, result.confusions


@pytest.mark.slow
def test_room_number_accuracy_holds_on_held_out_seeds():
    """Seeds 10-19: a held-out check, not used to choose the reader's settings (0-9 were)."""
    result = recognition_sweep(preset("paper001_corridor"), seeds=10, first_seed=10)
    _report(result, "10-19")
    assert result.one_shot("door") >= PAPER_ONE_SHOT, result.confusions
    assert result.best_two_of_three("door") >= PAPER_TWO_OF_THREE, result.confusions
