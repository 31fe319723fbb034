"""The recognition experiment of paper 001's Table 1: every plate of a corridor, read from
the moving strategy's capture poses, with camera noise, over many seeds.

Each trial places the Kobuki where Algorithm 1 stops (in front of the door's centre on
the corridor's centre line, give or take the strategy's centring tolerance) and takes its
three captures at -3, 0 and +3 degrees. One-shot accuracy counts every capture; best two
of three counts each visit's vote. Confusions list what was read instead.
"""

from __future__ import annotations

import math
from collections import Counter
from dataclasses import dataclass, field

from stack.text.doorplate_reader import DoorplateReader, vote
from stack.text.moving_strategy import StrategyParams
from twin.geometry import floor_geometry
from twin.random_streams import stream
from twin.robots import robot_profile
from twin.sim import Simulation
from twin.world_spec import WorldSpec

SETTLE_STEPS = 10
LATERAL_SPREAD = 0.05  # m: where the centring controller leaves the robot across the corridor
ALONG_SPREAD = StrategyParams().centre_tolerance  # m: and along it


@dataclass
class RecognitionResult:
    captures: dict[str, int] = field(default_factory=lambda: {"door": 0, "elevator": 0})
    one_shot_correct: dict[str, int] = field(default_factory=lambda: {"door": 0, "elevator": 0})
    visits: dict[str, int] = field(default_factory=lambda: {"door": 0, "elevator": 0})
    voted_correct: dict[str, int] = field(default_factory=lambda: {"door": 0, "elevator": 0})
    confusions: Counter = field(default_factory=Counter)  # (true, read) -> count

    def one_shot(self, kind: str) -> float:
        return self.one_shot_correct[kind] / max(1, self.captures[kind])

    def best_two_of_three(self, kind: str) -> float:
        return self.voted_correct[kind] / max(1, self.visits[kind])


def recognition_sweep(world: WorldSpec, seeds: int, floor: int | None = None,
                      first_seed: int = 0) -> RecognitionResult:
    """Seeds first_seed .. first_seed + seeds - 1 (a later range is a held-out check)."""
    floor = world.floors[0] if floor is None else floor
    c = world.corridor
    if c is None:
        raise ValueError(f"world {world.name!r}: the recognition experiment needs a corridor world")
    offsets = StrategyParams().capture_offsets_deg
    texts = floor_geometry(world, floor).texts
    result = RecognitionResult()
    reader = DoorplateReader()
    try:
        for seed in range(first_seed, first_seed + seeds):
            rng = stream(seed, "recognition poses")
            with Simulation(world, robot_profile("kobuki"), (texts[0].centre[0], c.width / 2, 0.0), floor=floor,
                            seed=seed) as sim:
                for plate in texts:
                    facing = plate.facing_yaw + math.pi
                    x = plate.centre[0] + rng.uniform(-ALONG_SPREAD, ALONG_SPREAD)
                    y = c.width / 2 + rng.uniform(-LATERAL_SPREAD, LATERAL_SPREAD)
                    readings = []
                    for offset in offsets:
                        sim.kidnap(x, y, facing + math.radians(offset))
                        for _ in range(SETTLE_STEPS):
                            sim.step(0.0, 0.0)
                        text = reader.read(sim.capture_image()[0]).text
                        readings.append(text)
                        result.captures[plate.kind] += 1
                        if text == plate.text:
                            result.one_shot_correct[plate.kind] += 1
                        else:
                            result.confusions[(plate.text, text)] += 1
                    result.visits[plate.kind] += 1
                    result.voted_correct[plate.kind] += int(vote(readings) == plate.text)
    finally:
        reader.close()
    return result


# paper 001, Table 1: one-shot and best-two-of-three accuracy (room numbers, floor signs)
PAPER_TABLE1 = {"door": (0.953, 0.984)}


def format_recognition(result: RecognitionResult, seeds: int) -> str:
    """Table 1's layout with counts, and the confusions (what was read instead)."""
    names = {"door": "room numbers", "elevator": "floor signs"}
    lines = [f"doorplate recognition over {seeds} seed(s), captures from the moving strategy's poses, camera noise on",
             "plates        | one shot            | best two of three   | paper 001 Table 1",
             "--------------|---------------------|---------------------|------------------"]
    for kind in ("door", "elevator"):
        paper = PAPER_TABLE1.get(kind)
        ref = f"{100 * paper[0]:.1f} % / {100 * paper[1]:.1f} %" if paper else "-"
        one = f"{100 * result.one_shot(kind):5.1f} % ({result.one_shot_correct[kind]}/{result.captures[kind]})"
        two = f"{100 * result.best_two_of_three(kind):5.1f} % ({result.voted_correct[kind]}/{result.visits[kind]})"
        lines.append(f"{names[kind]:13s} | {one:19s} | {two:19s} | {ref}")
    if result.confusions:
        lines.append("confusions (true -> read: count; 'None' = no answer):")
        for (true, read), n in sorted(result.confusions.items(), key=lambda kv: -kv[1]):
            lines.append(f"  {true} -> {read}: {n}")
    else:
        lines.append("confusions: none")
    return "\n".join(lines)


def meets_table1(result: RecognitionResult) -> bool:
    one, two = PAPER_TABLE1["door"]
    return result.one_shot("door") >= one and result.best_two_of_three("door") >= two
