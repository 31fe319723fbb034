"""A robot as data: a URDF (geometry, masses, frames) and a profile file (YAML: drive limits,
encoder and gyro models, each lidar's and camera's model and the frames they sit on).

`load_robot(profile_file, urdf_file, package_path)` reads both and returns a
`twin.robots.RobotProfile`, refusing a mistake with `FILE:LINE: field 'PATH': what is wrong`
(unknown key, wrong type, a number out of its bound, NaN, a frame the URDF does not have).
The format, field by field, is in docs/robots.md; FIELDS below is its one definition.
"""

from __future__ import annotations

import math
import re
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from stack.core.yaml_input import YamlInputError, compose_yaml, construct_yaml, index_lines
from twin.robots import (CAMERA_MAX_RATE_HZ, CAMERA_SIZE, LIDAR_BEAMS, LIDAR_MAX_RANGE, LIDAR_RATE_HZ, CameraSpec,
                         DriveSpec, LidarSpec, OdometrySpec, RobotProfile, RobotProfileError, nominal_geometry)
from twin.urdf_frames import UrdfError, UrdfModel
from twin.urdf_source import resolve_urdf

WHEEL_GEOMETRY_TOLERANCE = 0.0005  # m: a profile's wheel_radius / wheel_separation must match the URDF's


@dataclass(frozen=True)
class Spec:
    """One field: its kind ('number', 'integer', 'text', 'boolean'), bounds [lo, hi] (a number
    must be > lo when lo_open), default (None: optional, absent; REQUIRED: must be given)."""

    kind: str
    lo: float = -math.inf
    hi: float = math.inf
    default: Any = None
    lo_open: bool = False
    unit: str = ""
    allow_inf: bool = False


REQUIRED = object()


def _pos(hi: float, unit: str, default: Any = REQUIRED) -> Spec:
    return Spec("number", 0.0, hi, default, lo_open=True, unit=unit)


def _nonneg(hi: float, unit: str, default: Any = REQUIRED) -> Spec:
    return Spec("number", 0.0, hi, default, unit=unit)


FIELDS: dict[str, dict[str, Spec]] = {
    "": {
        "name": Spec("text", default=REQUIRED),
        "base_frame": Spec("text", default="base_footprint"),
        "caster_link": Spec("text", default=None),
    },
    "drive": {
        "max_linear": _pos(10.0, "m/s"),
        "max_angular": _pos(20.0, "rad/s"),
        "max_linear_accel": _pos(50.0, "m/s^2"),
        "max_angular_accel": _pos(100.0, "rad/s^2"),
        "wheel_max_torque": _pos(1000.0, "N m"),
        "wheel_armature": _nonneg(10.0, "kg m^2", 0.0),
        "wheel_radius": _pos(1.0, "m", None),
        "wheel_separation": _pos(5.0, "m", None),
    },
    "odometry": {
        "ticks_per_revolution": _pos(1e7, "ticks"),
        "encoder_bits": Spec("integer", 8, 64, REQUIRED, unit="bits"),
        "rate_hz": _pos(100.0, "Hz"),
        "use_gyro_heading": Spec("boolean", default=REQUIRED),
        "gyro_noise_density_deg": _nonneg(10.0, "deg/s/sqrt(Hz)", 0.0),
        "gyro_bias_sigma_deg": _nonneg(10.0, "deg/s", 0.0),
    },
    "lidar": {
        "frame_id": Spec("text", default=REQUIRED),
        "angle_min_deg": Spec("number", -180.0, 180.0, REQUIRED, unit="deg"),
        "angle_increment_deg": _pos(90.0, "deg"),
        "beam_count": Spec("integer", LIDAR_BEAMS[0], LIDAR_BEAMS[1], REQUIRED, unit="beams"),
        "rate_hz": Spec("number", LIDAR_RATE_HZ[0], LIDAR_RATE_HZ[1], REQUIRED, unit="Hz"),
        "sweep_fraction": _pos(1.0, "", 1.0),
        "range_min": _nonneg(LIDAR_MAX_RANGE, "m"),
        "range_max": _pos(LIDAR_MAX_RANGE, "m"),
        "noise_sigma_near": _nonneg(1.0, "m"),
        "noise_near_limit": Spec("number", 0.0, math.inf, REQUIRED, unit="m", allow_inf=True),
        "noise_sigma_rel": _nonneg(1.0, ""),
        "systematic_error": _nonneg(1.0, "m", 0.0),
        "dropout_prob": _nonneg(1.0, "", 0.0),
        "intensity": _nonneg(1e6, "", 47.0),
        "samples_per_second": _pos(1e6, "samples/s", None),
        "topic": Spec("text", default=None),  # None: /scan for the first lidar, required for the others
    },
    "camera": {
        "frame_id": Spec("text", default=REQUIRED),
        "width": Spec("integer", CAMERA_SIZE[0], CAMERA_SIZE[1], REQUIRED, unit="px"),
        "height": Spec("integer", CAMERA_SIZE[0], CAMERA_SIZE[1], REQUIRED, unit="px"),
        "horizontal_fov_deg": Spec("number", 0.0, 179.0, REQUIRED, lo_open=True, unit="deg"),
        "rate_hz": _pos(CAMERA_MAX_RATE_HZ, "Hz"),
        "near": _pos(10.0, "m", 0.05),
        "far": _pos(1000.0, "m", 30.0),
        "pixel_noise_sigma": _nonneg(255.0, "intensity", 2.0),
        "topic": Spec("text", default=None),  # None: /camera for the first camera, required for the others
    },
}
SECTIONS_REQUIRED = ("drive", "odometry")  # and lidar or lidars; camera is optional: a robot without one
MAX_LIDARS = 8  # lidars per robot: each is cast every physics step its beams fall due in
FIRST_SCAN_TOPIC = "/scan"
MAX_CAMERAS = 4  # cameras per robot: each render is a TinyRenderer pass, the slowest part of a run
FIRST_CAMERA_TOPIC = "/camera"  # a camera's namespace: <namespace>/image_raw, <namespace>/camera_info
# The harness's own topics (harness/trace/writer.py TOPICS but /scan): a lidar may not publish on them.
RESERVED_TOPICS = ("/odom", "/tf", "/tf_static", "/map", "/initialpose", "/ground_truth", "/events", "/amcl_pose",
                   "/particle_cloud", "/localizer/tf", "/localizer/status", "/localizer/hypotheses",
                   "/localizer/best_probability", "/twin/position_error", "/twin/heading_error", "/rosout",
                   "/robot_description", "/joint_states", "/world_markers")
RESERVED_PREFIX = "/camera/"
_TOPIC_NAME = re.compile(r"/[A-Za-z_][A-Za-z0-9_]*(/[A-Za-z_][A-Za-z0-9_]*)*")


class _Reader:
    def __init__(self, source: str, lines: dict[str, int]):
        self.source, self.lines = source, lines

    def fail(self, path: str, message: str):
        """Raise the error at `path`'s line (or its nearest enclosing field's: a missing key)."""
        up, line = path, None
        while line is None and up:
            line = self.lines.get(up)
            up = up.rpartition(".")[0]
        where = f"{self.source}:{line}" if line else self.source
        raise RobotProfileError(f"{where}: field '{path}': {message}" if path else f"{where}: {message}")

    def section(self, data: Any, prefix: str, kind: str | None = None) -> dict[str, Any]:
        """The fields of `data`, a section of FIELDS[kind] (default: `prefix`) at path `prefix`."""
        specs = FIELDS[prefix if kind is None else kind]
        if not isinstance(data, dict):
            self.fail(prefix, f"must be a mapping with keys {', '.join(specs)}, got {_short(data)}")
        out = {}
        for key, value in data.items():
            path = f"{prefix}.{key}" if prefix else str(key)
            if key not in specs:
                allowed = list(specs) + (list(s for s in FIELDS if s) + ["lidars", "cameras"] if not prefix else [])
                self.fail(path, f"unknown key; allowed: {', '.join(allowed)}")
            out[key] = self.value(value, specs[key], path)
        for key, spec in specs.items():
            if key not in out:
                if spec.default is REQUIRED:
                    self.fail(f"{prefix}.{key}" if prefix else key, "required")
                out[key] = spec.default
        return out

    def value(self, v: Any, spec: Spec, path: str) -> Any:
        if spec.kind == "text":
            if not isinstance(v, str) or not v.strip():
                self.fail(path, f"must be a non-empty text, got {_short(v)}")
            return v
        if spec.kind == "boolean":
            if not isinstance(v, bool):
                self.fail(path, f"must be true or false, got {_short(v)}")
            return v
        unit = f" {spec.unit}" if spec.unit else ""
        if spec.kind == "integer":
            if isinstance(v, bool) or not isinstance(v, int) or not spec.lo <= v <= spec.hi:
                self.fail(path, f"must be an integer from {spec.lo:g} to {spec.hi:g}{unit}, got {_short(v)}")
            return v
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            self.fail(path, f"must be a number{unit and ' in' + unit}, got {_short(v)}")
        if math.isnan(v) or (math.isinf(v) and not (spec.allow_inf and v > 0)):
            self.fail(path, f"must be a finite number{unit and ' in' + unit}, got {v!r}")
        low_ok = v > spec.lo if spec.lo_open else v >= spec.lo
        if not (low_ok and v <= spec.hi):
            if spec.lo_open:
                wanted = f"above {spec.lo:g}" + ("" if math.isinf(spec.hi) else f" and at most {spec.hi:g}")
            else:
                wanted = f"from {spec.lo:g}" + (" up" if math.isinf(spec.hi) else f" to {spec.hi:g}")
            self.fail(path, f"must be {wanted}{unit}, got {v!r}")
        return float(v)


def _short(v: Any) -> str:
    if isinstance(v, dict):
        return "a mapping"
    if isinstance(v, list):
        return "a list"
    text = "null" if v is None else repr(v)
    return text if len(text) <= 80 else text[:80] + "..."


def read_profile_file(path: Path | str) -> tuple[dict[str, Any], _Reader]:
    """The profile file's sections, each field checked against FIELDS (defaults filled in)."""
    path = Path(path)
    source = str(path)
    try:
        text = path.read_text(encoding="utf-8")
    except UnicodeDecodeError:
        raise RobotProfileError(f"{source}: not a text file (UTF-8 expected)") from None
    except OSError as err:
        raise RobotProfileError(f"{source}: cannot read robot profile: {err.strerror or err}") from None
    try:
        root = compose_yaml(text)  # bounded: no alias bomb, no endless nesting
        data = None if root is None else construct_yaml(root)
    except YamlInputError as err:
        raise RobotProfileError(f"{source}" + (f":{err.line}" if err.line else "")
                                + f": not a usable YAML file: {err}") from None
    except yaml.YAMLError as err:
        mark = getattr(err, "problem_mark", None)
        raise RobotProfileError(f"{source}" + (f":{mark.line + 1}" if mark else "")
                                + f": not valid YAML: {getattr(err, 'problem', None) or err}") from None
    lines: dict[str, int] = {}
    if root is not None:
        index_lines(root, "", lines)
    reader = _Reader(source, lines)
    if not isinstance(data, dict):
        reader.fail("", "a robot profile is a mapping with name, drive, odometry, lidar and optionally camera "
                        "(or lidars, cameras), "
                        f"got {_short(data)}")
    top = {k: v for k, v in data.items() if (k not in FIELDS or not k) and k not in ("lidars", "cameras")}
    sections = {k: v for k, v in data.items() if k in FIELDS and k}
    out = {"": reader.section(top, "")}
    for name in FIELDS:
        if name in ("", "lidar", "camera"):
            continue
        if name in sections:
            out[name] = reader.section(sections[name], name)
        elif name in SECTIONS_REQUIRED:
            reader.fail(name, "required")
    out["lidars"] = _lidar_sections(data, reader)
    out["cameras"] = _camera_sections(data, reader, out["lidars"])
    return out, reader


def _lidar_sections(data: dict, reader: _Reader) -> list[tuple[str, dict[str, Any]]]:
    """(path, fields) of each lidar: `lidar:` (one) or `lidars:` (a list), each with its topic."""
    given = _listed(data, reader, "lidar", MAX_LIDARS, "MAX_LIDARS", FIRST_SCAN_TOPIC, "/scan_rear", "topic name")
    if not given:
        reader.fail("lidar", "required (one lidar; or lidars: a list of them)")
    return given


def _camera_sections(data: dict, reader: _Reader,
                     lidars: list[tuple[str, dict[str, Any]]]) -> list[tuple[str, dict[str, Any]]]:
    """(path, fields) of each camera: `camera:` (one), `cameras:` (a list) or none, each with
    the namespace of its image_raw and camera_info; none inside another's or a lidar's topic."""
    given = _listed(data, reader, "camera", MAX_CAMERAS, "MAX_CAMERAS", FIRST_CAMERA_TOPIC, "/camera_left",
                    "namespace")
    for i, (path, cam) in enumerate(given):
        ns = cam["topic"]
        for other, taken in [(p, c["topic"]) for p, c in given[:i]] + [(p, li["topic"]) for p, li in lidars]:
            if taken == ns or taken.startswith(ns + "/") or ns.startswith(taken + "/"):
                reader.fail(f"{path}.topic", f"{ns!r} overlaps {other}'s topic {taken!r}: each camera publishes "
                                             f"{ns}/image_raw and {ns}/camera_info under a namespace of its own")
        for other, li in lidars:
            if li["frame_id"] == cam["frame_id"]:
                reader.fail(f"{path}.frame_id", f"{cam['frame_id']!r} is also {other}'s frame_id: a camera's optical "
                                                "frame is a frame of its own")
    return given


def _listed(data: dict, reader: _Reader, kind: str, limit: int, limit_name: str, first_topic: str, example: str,
            what: str) -> list[tuple[str, dict[str, Any]]]:
    """(path, fields) of `kind:` (one) or `kinds:` (a list), [] when neither is given; the first
    one's topic defaults to `first_topic`, no two share a topic or a frame."""
    plural = f"{kind}s"
    if kind in data and plural in data:
        reader.fail(plural, f"give either {kind} (one {kind}) or {plural} (a list of them), not both")
    if kind in data:
        given = [(kind, reader.section(data[kind], kind))]
    elif plural in data:
        items = data[plural]
        if not isinstance(items, list) or not items:
            reader.fail(plural, f"must be a list of {plural} (mappings like {kind}'s), got {_short(items)}")
        if len(items) > limit:
            reader.fail(plural, f"at most {limit} {plural} ({limit_name}), got {len(items)}")
        given = [(f"{plural}[{i}]", reader.section(item, f"{plural}[{i}]", kind)) for i, item in enumerate(items)]
    else:
        return []
    topics: dict[str, str] = {}
    frames: dict[str, str] = {}
    for i, (path, item) in enumerate(given):
        if item["topic"] is None:
            if i:
                reader.fail(f"{path}.topic", f"required: every {kind} but the first ({first_topic}) names its "
                                             f"topic, e.g. {example}")
            item["topic"] = first_topic
        topic = item["topic"]
        if not _TOPIC_NAME.fullmatch(topic):
            reader.fail(f"{path}.topic", f"must be a ROS {what} like {example} (a '/' then letters, digits, "
                                         f"'_' and '/'-separated parts), got {topic!r}")
        if topic in RESERVED_TOPICS or topic.startswith(RESERVED_PREFIX):
            reader.fail(f"{path}.topic", f"{topic!r} is one of the harness's own topics (odometry, transforms, map, "
                                         f"camera, ground truth, events, estimates); give the {kind} another")
        for key, seen, value in (("topic", topics, topic), ("frame_id", frames, item["frame_id"])):
            if value in seen:
                reader.fail(f"{path}.{key}", f"{value!r} is also {seen[value]}'s {key}: each {kind} has its own")
            seen[value] = path
    return given


def load_robot(profile_file: Path | str, urdf_file: Path | str,
               package_path: Sequence[Path | str] = ()) -> RobotProfile:
    """The robot of a profile file and a URDF (or .xacro); see the module docstring."""
    f, reader = read_profile_file(profile_file)
    try:
        urdf = resolve_urdf(urdf_file, package_path)
        model = UrdfModel(urdf)
    except UrdfError as err:
        raise RobotProfileError(str(err)) from None
    top, d, o = f[""], f["drive"], f["odometry"]
    for path, li in f["lidars"]:
        if li["range_min"] >= li["range_max"]:
            reader.fail(f"{path}.range_max", f"must be above range_min {li['range_min']:g} m, got {li['range_max']:g}")
        span = (li["beam_count"] - 1) * li["angle_increment_deg"]
        if span > 360.0 + 1e-9:
            reader.fail(f"{path}.beam_count", f"{li['beam_count']} beams of {li['angle_increment_deg']:g} deg span "
                                              f"{span:g} deg, more than a full turn")
    for path, cam in f["cameras"]:
        if cam["near"] >= cam["far"]:
            reader.fail(f"{path}.far", f"must be above near {cam['near']:g} m, got {cam['far']:g}")
    frames = [("base_frame", top["base_frame"])] + [(f"{path}.frame_id", item["frame_id"])
                                                    for path, item in f["lidars"] + f["cameras"]]
    for path, frame in frames:
        if frame not in model.links:
            reader.fail(path, f"frame {frame!r} is not a link of {urdf_file}; its links: {', '.join(model.links)}")
        try:
            model.fixed_transform(frame)
        except UrdfError as err:  # mounted on a moving joint
            reader.fail(path, f"frame {frame!r} in {urdf_file}: {str(err).split(': ', 1)[-1]}")
    if top["caster_link"] is not None and top["caster_link"] not in model.links:
        reader.fail("caster_link", f"link {top['caster_link']!r} is not in {urdf_file}; its links: "
                                   f"{', '.join(model.links)}")
    geometry = nominal_geometry(urdf)
    for key, urdf_value in (("wheel_radius", geometry.wheel_radius), ("wheel_separation", geometry.wheel_separation)):
        stated = d[key]
        if stated is not None and abs(stated - urdf_value) > WHEEL_GEOMETRY_TOLERANCE:
            reader.fail(f"drive.{key}", f"{stated:g} m, but the URDF {urdf_file} has {urdf_value:g} m (the driver "
                                        f"uses the URDF's; robot.calibration models a miscalibrated driver)")
    lidars = [_lidar_spec(li) for _, li in f["lidars"]]
    cameras = [_camera_spec(cam) for _, cam in f["cameras"]]
    profile = RobotProfile(
        name=top["name"], urdf=urdf, base_frame=top["base_frame"], caster_link=top["caster_link"],
        lidar=lidars[0], more_lidars=tuple(lidars[1:]),
        camera=cameras[0] if cameras else None, more_cameras=tuple(cameras[1:]),
        drive=DriveSpec(max_linear=d["max_linear"], max_angular=d["max_angular"],
                        max_linear_accel=d["max_linear_accel"], max_angular_accel=d["max_angular_accel"],
                        wheel_max_torque=d["wheel_max_torque"], wheel_armature=d["wheel_armature"]),
        odometry=OdometrySpec(ticks_per_revolution=o["ticks_per_revolution"], encoder_bits=o["encoder_bits"],
                              rate_hz=o["rate_hz"], use_gyro_heading=o["use_gyro_heading"],
                              gyro_noise_density=math.radians(o["gyro_noise_density_deg"]),
                              gyro_bias_sigma=math.radians(o["gyro_bias_sigma_deg"])))
    for lidar in profile.lidars:
        lidar.check()
    for camera in profile.cameras:
        camera.check()
    return profile


def _camera_spec(cam: dict[str, Any]) -> CameraSpec:
    return CameraSpec(
        frame_id=cam["frame_id"], width=cam["width"], height=cam["height"],
        horizontal_fov=math.radians(cam["horizontal_fov_deg"]), rate_hz=cam["rate_hz"], near=cam["near"],
        far=cam["far"], pixel_noise_sigma=cam["pixel_noise_sigma"], topic=cam["topic"])


def _lidar_spec(li: dict[str, Any]) -> LidarSpec:
    return LidarSpec(
        frame_id=li["frame_id"], angle_min=math.radians(li["angle_min_deg"]),
        angle_increment=math.radians(li["angle_increment_deg"]), beam_count=li["beam_count"],
        rate_hz=li["rate_hz"], sweep_fraction=li["sweep_fraction"], range_min=li["range_min"],
        range_max=li["range_max"], noise_sigma_near=li["noise_sigma_near"],
        noise_near_limit=li["noise_near_limit"], noise_sigma_rel=li["noise_sigma_rel"],
        systematic_error=li["systematic_error"], dropout_prob=li["dropout_prob"], intensity=li["intensity"],
        samples_per_second=li["samples_per_second"], topic=li["topic"])
