"""The text landmark map of paper 001, sec. 3.3: text -> 2-D pose, next to the occupancy map.

During a mapping run with known poses (from SLAM, or the twin's truth), each door visit of
the moving strategy gives three captures; their vote is the plate's text, and the plate's
position is the robot's position pushed along its facing direction by the laser range
straight ahead (to the door leaf): the point where the laser plane meets the vertical
line through the door's exterior surface (eq. 15). The file format is the one
`twin world export` writes (`landmarks.yaml`), so maps made either way compare directly.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml

from stack.core.yaml_input import YamlInputError, load_yaml

from stack.core.se2 import transform_point, wrap_angle
from stack.msgs import LaserScan
from stack.text import beams
from stack.text.doorplate_reader import vote
from stack.text.room_numbers import decode

FRONT_WINDOW = math.radians(2.0)  # beams this close to straight ahead measure the door leaf
WALL_FIT_WINDOW = math.radians(15.0)  # beams fitted to the door leaf ahead (0.9 m wide at ~1 m: +-24 deg)
WALL_FIT_BAND = 0.05  # m: beams this close to the front range lie on the leaf, not on a jamb
WALL_FIT_MIN_BEAMS = 8


PARSED_KEPT = 8  # landmark files kept parsed in a process (TextLandmarkMap.load)
_PARSED: dict[tuple[str, str], list[TextLandmark]] = {}


class LandmarkMapError(ValueError):
    """A landmark file that cannot be used; the message names the file and field."""


@dataclass(frozen=True)
class TextLandmark:
    text: str
    floor: int
    kind: str  # door | elevator
    x: float
    y: float
    yaw: float  # the direction the plate faces (into the corridor) [rad]


class TextLandmarkMap:
    def __init__(self, landmarks: list[TextLandmark] | None = None):
        self.landmarks: dict[str, TextLandmark] = {}
        for lm in landmarks or []:
            self.landmarks[lm.text] = lm

    def __len__(self) -> int:
        return len(self.landmarks)

    def get(self, text: str) -> TextLandmark | None:
        return self.landmarks.get(text)

    def add_visit(self, readings: list[str | None], robot_pose: tuple[float, float, float], front_range: float | None,
                  laser_offset: tuple[float, float] = (0.0, 0.0), facing_yaw: float | None = None) -> TextLandmark | None:
        """One door visit: the captures' readings, the robot's known pose when facing the
        plate, and the laser range straight ahead. Returns the landmark, or None when the
        votes disagree, the text names no room, or the range is unknown. `facing_yaw`: the
        direction the plate's face points, when the laser measured the wall (front_wall);
        else the reverse of the robot's heading, which is only as square as the robot stood."""
        text = vote(readings)
        meaning = decode(text)
        if meaning is None or front_range is None or not math.isfinite(front_range):
            return None
        x, y, yaw = robot_pose
        lx, ly = transform_point(robot_pose, *laser_offset)
        if facing_yaw is None:
            facing_yaw = yaw + math.pi
        lm = TextLandmark(text, meaning.floor, meaning.kind, lx + front_range * math.cos(yaw),
                          ly + front_range * math.sin(yaw), wrap_angle(facing_yaw))
        self.landmarks[text] = lm
        return lm

    def save(self, path: Path, map_floor: int | None = None) -> None:
        doc = {"frame_id": "map", "map_floor": map_floor,
               "note": "pose: centre of the plate projected to the floor, yaw_deg: the direction its face points",
               "landmarks": [{"text": lm.text, "floor": lm.floor, "kind": lm.kind,
                              "pose": {"x": round(lm.x, 4), "y": round(lm.y, 4),
                                       "yaw_deg": round(math.degrees(lm.yaw), 3)}}
                             for lm in sorted(self.landmarks.values(), key=lambda m: m.text)]}
        Path(path).write_text(yaml.safe_dump(doc, sort_keys=False))

    @staticmethod
    def load(path: Path) -> TextLandmarkMap:
        """The map of a landmark file; a text read before in this process is not parsed again
        (a sweep worker builds a Text-MCL every run), each call gets a map of its own."""
        path = Path(path)
        try:
            text = path.read_text()
        except OSError as err:
            raise LandmarkMapError(f"{path}: cannot read: {err.strerror}") from None
        except UnicodeDecodeError:
            raise LandmarkMapError(f"{path}: not a text (YAML) file") from None
        key = (str(path), text)
        if key not in _PARSED:
            if len(_PARSED) >= PARSED_KEPT:
                _PARSED.pop(next(iter(_PARSED)))
            _PARSED[key] = TextLandmarkMap._parse(path, text)
        return TextLandmarkMap(_PARSED[key])

    @staticmethod
    def _parse(path: Path, text: str) -> list[TextLandmark]:
        try:
            doc = load_yaml(text)  # bounded: a landmark file is user input too
        except YamlInputError as err:
            raise LandmarkMapError(f"{path}: not a usable YAML file: {err}") from None
        except yaml.YAMLError as err:
            raise LandmarkMapError(f"{path}: not valid YAML: {err}") from None
        if not isinstance(doc, dict) or not isinstance(doc.get("landmarks"), list):
            raise LandmarkMapError(f"{path}: field 'landmarks': a list of landmarks is required")
        out = []
        for i, item in enumerate(doc["landmarks"]):
            where = f"{path}: field 'landmarks[{i}]"
            try:
                pose = item["pose"]
                out.append(TextLandmark(str(item["text"]), int(item["floor"]), str(item["kind"]), float(pose["x"]),
                                        float(pose["y"]), math.radians(float(pose["yaw_deg"]))))
            except (KeyError, TypeError, ValueError) as err:
                raise LandmarkMapError(f"{where}': missing or malformed ({err})") from None
        return out


def front_range(scan: LaserScan) -> float | None:
    """Median range of the beams straight ahead of the laser."""
    index, _ = beams.near(scan, 0.0, FRONT_WINDOW)
    r = np.asarray(scan.ranges, dtype=float)[index]
    sel = np.isfinite(r)
    return beams.median(r[sel]) if sel.any() else None


def front_wall(scan: LaserScan) -> tuple[float, float] | None:
    """The surface straight ahead (the door leaf the robot faces) as (perpendicular
    distance [m], direction of its foot point in the laser frame [rad]): a line fitted to
    the beams near straight ahead. The direction says how far the robot is turned from
    facing the plate square on, to a fraction of a degree."""
    ahead = front_range(scan)
    if ahead is None:
        return None
    index, a = beams.near(scan, 0.0, WALL_FIT_WINDOW)
    r = np.asarray(scan.ranges, dtype=float)[index]
    sel = np.isfinite(r)
    sel &= np.abs(r * np.cos(a) - ahead) <= WALL_FIT_BAND
    if sel.sum() < WALL_FIT_MIN_BEAMS:
        return None
    pts = np.column_stack([r[sel] * np.cos(a[sel]), r[sel] * np.sin(a[sel])])
    centre = pts.mean(axis=0)
    _, _, vt = np.linalg.svd(pts - centre, full_matrices=False)
    normal = vt[1] if np.dot(vt[1], centre) > 0 else -vt[1]  # pointing away from the laser
    return float(np.dot(normal, centre)), float(math.atan2(normal[1], normal[0]))
