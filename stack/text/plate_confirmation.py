"""Whether Text-MCL may re-seed at a plate that contradicts a confident track.

Paper 001 re-seeds at every recognised plate, which is how it recovers from a kidnap at
the next door. It also means a plate that moved after the building was mapped (two plates
swapped, a room renumbered) moves a robot that was tracking at centimetres to the other
door, 10 m away, with full confidence. A plate contradicts the track when the observation
point it implies is more than `contradiction_distance` from the tracked pose, or on
another floor; every contradiction is reported. With `plate_confirmation`:

- `none`: re-seed anyway (paper 001 as written);
- `second_plate`: hold the contradicting plate and keep tracking; re-seed only when the
  next plate contradicts the track too and agrees with the held one: the odometry between
  the two reads matches the map's displacement between the two observation points within
  `confirmation_tolerance`. A plate that agrees with the track drops the held one (a
  plate that moved). The cost: a real kidnap is recovered one door later.

A laser check of the plate's hypothesis is not offered: in paper 001's corridor every door
looks the same to the laser (the premise of the paper), so the scan at a wrongly labelled
door fits the hypothesis as well as the track.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from stack.core.se2 import relative

CONFIRMATIONS = ("none", "second_plate")
DEFAULT_CONFIRMATION = "second_plate"
CONTRADICTION_DISTANCE = 1.0  # m: a door width (paper 001: 0.90 m); the next door is 5.15 m away
CONFIRMATION_TOLERANCE = 1.0  # m: a door width; the wrong pair of doors is off by a door spacing


@dataclass(frozen=True)
class Sighting:
    """A recognised plate: where it says the robot stood, and the odometry at the read."""

    time: float
    text: str
    floor: int
    observed: tuple[float, float, float]  # the robot's pose the plate implies, map frame
    odometry: tuple[float, float, float] | None  # the odometry pose at the read


@dataclass(frozen=True)
class Decision:
    reseed: bool
    note: str | None = None


class PlateConfirmation:
    def __init__(self, mode: str = DEFAULT_CONFIRMATION, contradiction_distance: float = CONTRADICTION_DISTANCE,
                 confirmation_tolerance: float = CONFIRMATION_TOLERANCE):
        self.mode, self.distance, self.tolerance = mode, contradiction_distance, confirmation_tolerance
        self.held: Sighting | None = None

    def judge(self, seen: Sighting, track: tuple[float, float, float] | None, track_floor: int | None) -> Decision:
        """`track`: the confident tracked pose (None: not localized or several hypotheses,
        when any plate is taken)."""
        if track is None:
            self.held = None
            return Decision(True)
        off = math.hypot(seen.observed[0] - track[0], seen.observed[1] - track[1])
        other_floor = track_floor is not None and seen.floor != track_floor
        if off <= self.distance and not other_floor:
            held, self.held = self.held, None
            note = (f"plate {held.text} not confirmed: {seen.text} agrees with the track"
                    if held is not None else None)
            return Decision(True, note)
        where = f"({seen.observed[0]:.2f}, {seen.observed[1]:.2f}) floor {seen.floor}"
        said = (f"plate {seen.text} contradicts the track: it puts the robot at {where}, {off:.2f} m from the "
                f"tracked ({track[0]:.2f}, {track[1]:.2f})" + (f" floor {track_floor}" if other_floor else ""))
        if self.mode == "none":
            return Decision(True, f"{said}; re-seeding (plate_confirmation: none)")
        held, self.held = self.held, None
        if held is not None and self._agree(held, seen):
            return Decision(True, f"{said}; confirmed by plate {held.text} (odometry between the reads agrees "
                                  f"within {self.tolerance:g} m): re-seeding")
        self.held = seen
        return Decision(False, f"{said}; kept the track until a second plate confirms it "
                               "(plate_confirmation: second_plate)")

    def _agree(self, first: Sighting, second: Sighting) -> bool:
        """The two plates place the robot as the odometry moved it between the reads."""
        if first.floor != second.floor or first.odometry is None or second.odometry is None:
            return False
        in_map = relative(first.observed, second.observed)
        by_odometry = relative(first.odometry, second.odometry)
        return math.hypot(in_map[0] - by_odometry[0], in_map[1] - by_odometry[1]) <= self.tolerance
