"""Text-MCL (paper 001, Algorithm 2): coarse localization from doorplates, fine tracking by AMCL.

Until a plate is read the robot does not know where it is (no particles, no estimate
worth the name: `hypotheses` 0, answered at AMCL's own motion gate, update_min_d /
update_min_a, so an iteration means the same for both methods: paper 001 counts Text-MCL's
iterations from start-up, Table 3's 16 to 47). Each door visit of the moving strategy delivers three
captures; their best-two-of-three reading, looked up in the text landmark map, re-seeds
the particle filter in the ellipse at the observation point (stack/text/seeding.py). In
between, AMCL tracks with the laser. A new plate re-seeds again, which is also how a
kidnap, even to another floor, is recovered. A reading that names no room, names a room
that is not in the map, or whose votes disagree is ignored: AMCL carries on. A plate that
contradicts a confident track (it moved after mapping, or the robot was kidnapped) is
reported, and by default re-seeds only once the next plate agrees
(stack/text/plate_confirmation.py, `plate_confirmation`).
"""

from __future__ import annotations

import math
from dataclasses import fields
from pathlib import Path

import numpy as np

from stack.amcl.filter import Amcl
from stack.amcl.resampling import low_variance_indices
from stack.amcl.params import resolve_params
from stack.core.params import PATH, POSITIVE, Param, at_least, one_of, param_error, params_table, resolve
from stack.core.update_policy import Nav2MotionGate
from stack.localizer import LocalizerBase, PoseEstimate, StackConfigError
from stack.maps import OccupancyGrid
from stack.msgs import LaserScan, Odometry, Pose, PoseWithCovariance
from stack.text.doorplate_reader import DoorplateReader, OcrUnavailable, ReaderParams, check_ocr, shared_reader, vote
from stack.text.landmark_map import LandmarkMapError, TextLandmarkMap, front_range, front_wall
from stack.text.room_numbers import decode
from stack.text.plate_confirmation import (CONFIRMATION_TOLERANCE, CONFIRMATIONS, CONTRADICTION_DISTANCE,
                                           DEFAULT_CONFIRMATION, PlateConfirmation, Sighting)
from stack.text.seeding import SeedingParams, observation_point, seed_particles

VISIT_GAP = 2.0  # s: captures further apart than this belong to different door visits
CAPTURES_PER_VISIT = 3
UNKNOWN_VARIANCE = 1e4  # m^2 reported before the first plate
# scans with a range straight ahead kept until the front wall is read (at a plate); past this
# many, the newest of them with a wall is measured and the rest dropped
FRONT_WALL_CANDIDATES = 32


def _fractions(across: str, ends: str):
    """A parser of [start, end]: fractions of the image's `across` (width or height), 0 <= start < end <= 1."""
    def parse(value, name: str, where: str) -> tuple[float, float]:
        ok = len(value) == 2 and all(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
                                     for v in value)
        if not ok or not 0.0 <= value[0] < value[1] <= 1.0:
            raise param_error(name, f"must be [{ends}], fractions of the image {across} with 0 <= "
                                    f"{ends.replace(', ', ' < ')} <= 1, got {value!r}", where)
        return float(value[0]), float(value[1])
    return parse


PARAMS: dict[str, Param] = {
    "landmarks": Param(None, PATH, required=True, doc="the text landmark map (landmarks.yaml from `twin world "
                                                      "export` or `twin map-text`)"),
    "visit_gap": Param(VISIT_GAP, unit="s", doc="captures further apart belong to different door visits",
                       check=POSITIVE),
    "captures_per_visit": Param(CAPTURES_PER_VISIT, doc="captures voted on per door visit",
                                check=at_least(1, "an integer >= 1")),
    "plate_confirmation": Param(DEFAULT_CONFIRMATION, str, doc="a plate contradicting a confident track: 'none' "
                                "re-seeds (paper 001), 'second_plate' waits for the next plate to agree "
                                "(stack/text/plate_confirmation.py)", check=one_of(*CONFIRMATIONS)),
    "contradiction_distance": Param(CONTRADICTION_DISTANCE, unit="m", doc="a plate whose observation point is "
                                    "further than this from a confident track contradicts it", check=POSITIVE),
    "confirmation_tolerance": Param(CONFIRMATION_TOLERANCE, unit="m", doc="second_plate: how well two plates' "
                                    "displacement must match the odometry's", check=POSITIVE),
    "reader_columns": Param((0.0, 1.0), list, doc="the image columns the doorplate reader searches, [left, "
                            "right] fractions of the width (its rows: reader_rows); narrower only where the "
                            "plates are known to land there (the moving strategy stops facing the door)",
                            parse=_fractions("width", "left, right")),
    "reader_rows": Param((ReaderParams.band_top, ReaderParams.band_bottom), list,
                         doc="the image rows the doorplate reader searches, [top, bottom] fractions of the height "
                             "(default: the upper half, where plates land on the shipped robots); narrower only "
                             "where the plates are known to land there", parse=_fractions("height", "top, bottom")),
    "amcl": Param({}, dict, doc="AMCL's own parameters (stack.amcl.params; min_particles and max_particles "
                               "default to `particles`)"),
    **params_table(SeedingParams),
}


def create(grid: OccupancyGrid, params: dict, rng: np.random.Generator) -> TextMcl:
    p = resolve("text_mcl", PARAMS, params, note=" (AMCL's own under 'amcl')")
    try:
        landmarks = TextLandmarkMap.load(Path(p["landmarks"]))
    except LandmarkMapError as err:
        raise param_error("landmarks", str(err)) from None
    try:  # fail before the run, not at the first doorplate
        check_ocr()
    except OcrUnavailable as err:
        raise StackConfigError(f"method 'text_mcl' reads doorplates with Tesseract: {err}") from None
    seeding = SeedingParams(**{f.name: p[f.name] for f in fields(SeedingParams)})
    amcl_params = {"min_particles": seeding.particles, "max_particles": seeding.particles, **p["amcl"]}
    resolved = resolve_params(amcl_params, where="stack.params.amcl.")
    confirmation = PlateConfirmation(p["plate_confirmation"], p["contradiction_distance"], p["confirmation_tolerance"])
    left, right = p["reader_columns"]
    top, bottom = p["reader_rows"]
    return TextMcl(grid, landmarks, seeding, resolved, rng, visit_gap=p["visit_gap"],
                   captures_per_visit=p["captures_per_visit"], mount_given="base_to_laser" in amcl_params,
                   confirmation=confirmation,
                   reader=ReaderParams(band_top=top, band_bottom=bottom, band_left=left, band_right=right))


class TextMcl(LocalizerBase):
    name = "text_mcl"

    def __init__(self, grid, landmarks: TextLandmarkMap, seeding: SeedingParams, amcl_params, rng,
                 visit_gap: float = VISIT_GAP, captures_per_visit: int = CAPTURES_PER_VISIT,
                 mount_given: bool | None = None, confirmation: PlateConfirmation | None = None,
                 reader: ReaderParams | None = None):
        self.amcl = Amcl(grid, amcl_params, rng, mount_given=mount_given)
        self.confirmation = confirmation or PlateConfirmation()
        self.track: tuple[float, float, float] | None = None  # the last estimate, when it was one hypothesis
        self.gate = Nav2MotionGate(self.amcl.params.update_min_d, self.amcl.params.update_min_a)
        self.landmarks, self.seeding, self.rng = landmarks, seeding, rng
        self.visit_gap, self.captures_per_visit = visit_gap, captures_per_visit
        self.reader_params = reader or ReaderParams()  # the doorplate reader's search band
        self.reader: DoorplateReader | None = None  # taken on the first image (Tesseract start-up, once a process)
        self.localized = False
        self.floor: int | None = None
        self.visit: list[tuple[float, str | None]] = []
        self._front_wall: tuple[float, float] | None = None  # see last_front_wall
        self._gate_pose = None  # odometry pose of the last 'don't know' answer
        self._front_wall_scan: LaserScan | None = None  # see last_scan
        self._ahead: list[LaserScan] = []  # scans since then with a range ahead, not yet measured
        self.reseeds: list[tuple[float, str]] = []  # (time, text) of every re-seeding, for the trace
        self.ignored: list[tuple[float, str]] = []  # readings that could not be used, and why
        self._notes: list[tuple[float, str]] = []  # not yet taken by take_notes()

    def initialize(self, pose: PoseWithCovariance | None) -> None:
        if pose is None:
            self.localized = False  # wait for a plate; paper 001 scatters no particles globally
        else:
            self.amcl.initialize(pose)
            self.localized = True

    def on_static_transform(self, parent: str, child: str, x: float, y: float, yaw: float) -> None:
        self.amcl.on_static_transform(parent, child, x, y, yaw)

    def on_odometry(self, msg: Odometry) -> None:
        self.amcl.on_odometry(msg)

    def on_image(self, image, info) -> None:
        if self.reader is None:
            self.reader = shared_reader(self.reader_params)
        t = image.header.stamp.to_seconds()
        if self.visit and t - self.visit[-1][0] > self.visit_gap:
            self._close_visit()
        self.visit.append((t, self.reader.read(image).text))
        if len(self.visit) >= self.captures_per_visit:
            self._close_visit()

    def on_scan(self, msg: LaserScan) -> PoseEstimate | None:
        ccw = msg.counter_clockwise()  # the laser areas walk beams counter-clockwise; AMCL takes either
        if front_range(ccw) is not None:  # a scan without one has no front wall
            self._ahead.append(ccw)
            if len(self._ahead) > FRONT_WALL_CANDIDATES:
                self._measure_front_wall()
        if not self.localized:
            return self._unlocalized(ccw)
        est = self.amcl.on_scan(msg)
        if est is None:
            return None
        self.track = est.pose.pose.xyyaw() if est.hypotheses == 1 else None
        return PoseEstimate(est.stamp, est.pose, est.hypotheses, est.particles, est.weights, floor=self.floor)

    @property
    def last_front_wall(self) -> tuple[float, float] | None:
        """(distance, foot direction) in the laser frame of the surface ahead in the newest scan
        that had one (landmark_map.front_wall), or None."""
        self._measure_front_wall()
        return self._front_wall

    @property
    def last_scan(self) -> LaserScan | None:
        """The scan (counter-clockwise) that measured last_front_wall."""
        self._measure_front_wall()
        return self._front_wall_scan

    def _measure_front_wall(self) -> None:
        """The front wall of the newest scan since the last measurement that has one: fitted
        only when it is read (at a plate), not at every scan."""
        for scan in reversed(self._ahead):
            wall = front_wall(scan)
            if wall is not None:
                self._front_wall, self._front_wall_scan = wall, scan
                break
        self._ahead.clear()

    def take_notes(self) -> list[tuple[float, str]]:
        """Re-seedings and ignored readings since the last call (stack/localizer.py)."""
        notes, self._notes = self._notes, []
        return notes

    def _ignore(self, t: float, why: str) -> None:
        self.ignored.append((t, why))
        self._notes.append((t, f"ignored a reading: {why}"))

    def _unlocalized(self, msg: LaserScan) -> PoseEstimate | None:
        """The 'don't know' estimate, at the cadence AMCL would update."""
        pose = self.amcl.odometry_at(msg.header.stamp.to_seconds())
        if pose is None:
            return None
        if self._gate_pose is not None and not self.gate.moved(self._gate_pose, pose):
            return None
        self._gate_pose = pose
        cov = np.diag([UNKNOWN_VARIANCE, UNKNOWN_VARIANCE, 1e6, 1e6, 1e6, math.pi ** 2]).ravel()
        return PoseEstimate(msg.header.stamp, PoseWithCovariance(Pose(), cov), hypotheses=0)

    def _close_visit(self) -> None:
        t = self.visit[-1][0]
        readings = [text for _, text in self.visit]
        self.visit = []
        text = vote(readings)
        if text is None:
            self._ignore(t, f"no agreement in {readings}")
            return
        meaning, landmark = decode(text), self.landmarks.get(text)
        if meaning is None or landmark is None:
            self._ignore(t, f"{text!r} is not in the text map")
            return
        if self.last_front_wall is None:
            self._ignore(t, "no laser range to the plate")
            return
        distance, foot = self.last_front_wall
        laser_x, _, laser_yaw = self.amcl.laser.pose
        # the foot of the perpendicular lies straight ahead when the robot faces the wall square on
        turned = -(foot + laser_yaw)
        mx, my, facing = observation_point(landmark, distance + laser_x)
        seen = Sighting(t, text, landmark.floor, (mx, my, facing + turned), self.amcl.odometry_at(t))
        decision = self.confirmation.judge(seen, self.track if self.localized else None, self.floor)
        if decision.note:
            self._notes.append((t, decision.note))
        if not decision.reseed:
            return
        self.amcl.initialize_from_particles(*self._seed(landmark, distance + laser_x, turned))
        self.floor = landmark.floor
        self.localized = True
        self.reseeds.append((t, text))
        self._notes.append((t, f"re-seeded at {text} (floor {landmark.floor})"))

    def _seed(self, landmark, distance: float, turned: float) -> tuple[np.ndarray, np.ndarray]:
        """Algorithm 2's particles at a read plate. As written (laser_candidates 0): the
        particles uniform in the ellipse with Gaussian weights, and AMCL's next update
        weighs them by the laser. But 100 particles spread over x, y and heading leave the
        nearest one centimetres and tenths of a degree from the truth, and the laser pins y
        and heading far harder than x along the corridor, so that update puts nearly all
        the weight on the particle with the best y and heading, wherever its x is (measured:
        5 to 14 cm off along the corridor, kept for metres; 10 of 200 Table 3 runs ended
        5.4 to 7 cm off). So, by default, `laser_candidates` poses are drawn the same way,
        weighed by the Gaussian and by the scan taken at the plate, and the particles are
        resampled from them: still a 100-particle filter, seeded from a denser proposal."""
        s = self.seeding
        if not s.laser_candidates or self.last_scan is None:
            return seed_particles(landmark, distance, s, self.rng, turned_from_wall=turned)
        poses, weights = seed_particles(landmark, distance, s, self.rng, turned_from_wall=turned,
                                        count=s.laser_candidates)
        weights = weights * self.amcl.scan_likelihoods(poses, self.last_scan)
        total = weights.sum()
        if not (total > 0 and math.isfinite(total)):  # the scan fits nowhere in the ellipse: the prior alone
            return poses[: s.particles], np.full(s.particles, 1.0 / s.particles)
        keep = low_variance_indices(weights / total, s.particles, self.rng)
        return poses[keep], np.full(s.particles, 1.0 / s.particles)
