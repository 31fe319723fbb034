"""AMCL's parameters: nav2's names and defaults, nav2's YAML layout, and the few extras the
harness needs in place of ROS machinery.

Every parameter nav2_amcl declares is accepted under its nav2 name with nav2's default
(navigation2 `nav2_amcl/src/amcl_node.cpp`, docs.nav2.org "Configuring AMCL"), so a team can
paste the `amcl:` section of its robot's `nav2_params.yaml`. Those that steer ROS plumbing
(frame and topic names, TF broadcasting, saving the pose, `use_sim_time`) are accepted and
have no effect here; everything that shapes the filter is implemented. Unknown names, wrong
types and impossible values are refused with a StackConfigError naming the parameter (and
the file, for a parameter file). Every parameter is declared once, as a field of
`AmclParams` with its default, unit, meaning and check (`stack.core.params`).

A scenario's `stack.params` is either the parameters themselves, or `params_file: PATH`
(a nav2 YAML, `amcl: ros__parameters: {...}`; other nodes' sections in the file are
ignored) plus overrides that win over the file. The scenario loader makes a relative
`params_file` relative to the scenario file.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from stack.core.params import (FRACTION, NON_NEGATIVE, PATH, POSITIVE, Check, Param, at_least, between, convert,
                               param, param_error, params_table, refuse_unknown, resolve)
from stack.core.yaml_input import YamlInputError, load_yaml
from stack.localizer import StackConfigError

METHOD = "amcl"

LASER_MODELS = ("likelihood_field", "beam", "likelihood_field_prob")
# nav2 names its motion-model plugins; Foxy and Galactic took the short name.
DIFFERENTIAL_MODELS = ("nav2_amcl::DifferentialMotionModel", "differential")
OMNI_MODELS = ("nav2_amcl::OmniMotionModel", "omnidirectional")
INITIAL_POSE_KEYS = ("x", "y", "z", "yaw")
# Accepted for the ROS plumbing they configure; nothing here to steer with them.
NO_EFFECT = ("base_frame_id", "global_frame_id", "odom_frame_id", "save_pose_rate", "tf_broadcast",
             "transform_tolerance", "always_reset_initial_pose", "first_map_only", "scan_topic",
             "map_topic", "use_sim_time", "alpha5", "random_seed", "freespace_downsampling",
             "service_introspection_mode", "initialize_at_saved_pose", "saved_pose_filepath")
# Not nav2 parameters: what the harness needs where nav2 has ROS machinery or leaves a
# judgement to the person at rviz (their declarations below say why).
HARNESS_NAMES = ("base_to_laser", "hypothesis_min_weight", "scan_deskew", "likelihood_field_subdivision",
                 "beam_range_table", "beam_table_cache_dir", "params_file", "params_namespace")
INTROSPECTION_MODES = ("disabled", "metadata", "contents")


def _initial_pose(value: Any, name: str, where: str) -> dict:
    if not isinstance(value, dict):
        raise param_error(name, f"must be a mapping of x, y, z, yaw, got {value!r}", where)
    pose = {"x": 0.0, "y": 0.0, "z": 0.0, "yaw": 0.0}
    for key, v in value.items():
        if key not in INITIAL_POSE_KEYS:
            raise param_error(f"{name}.{key}", f"unknown; allowed: {', '.join(INITIAL_POSE_KEYS)}", where)
        pose[key] = convert(f"{name}.{key}", v, Param(0.0), where)
    return pose


def _mount(value: Any, name: str, where: str) -> tuple[float, float, float]:
    if not isinstance(value, (list, tuple)) or len(value) != 3:
        raise param_error(name, f"must be [x, y, yaw] (m, m, rad), got {value!r}", where)
    return tuple(convert(f"{name}[{i}]", v, Param(0.0), where) for i, v in enumerate(value))


# Bounds on what sizes a filter update: particles (nav2's default 2000; paper 001's AMCL 5000)
# and particle x beam pairs scored per update (a (particles, beams) float32 block: 40 MB).
MAX_PARTICLES = 100_000
MAX_BEAMS = 10_000  # a scan has at most twin.robots.LIDAR_BEAMS beams
MAX_PARTICLE_BEAMS = 10_000_000
PARTICLES = Check(lambda v: 1 <= v <= MAX_PARTICLES, f"an integer from 1 to {MAX_PARTICLES} (MAX_PARTICLES)")
Z_WEIGHTS = {"likelihood_field": ("z_hit", "z_rand"), "likelihood_field_prob": ("z_hit", "z_rand"),
             "beam": ("z_hit", "z_short", "z_max", "z_rand")}

MOTION_MODEL = Check(lambda v: v in DIFFERENTIAL_MODELS, f"one of {', '.join(DIFFERENTIAL_MODELS)} (the "
                     "omnidirectional model is not implemented here)")
ALPHA = "variance per squared motion (nav2's differential model)"


@dataclass(frozen=True)
class AmclParams:
    # nav2_amcl's declared parameters, with nav2's defaults (amcl_node.cpp)
    alpha1: float = param(0.2, doc=f"rotation noise from rotation: {ALPHA}", check=NON_NEGATIVE)
    alpha2: float = param(0.2, doc=f"rotation noise from translation: {ALPHA}", check=NON_NEGATIVE)
    alpha3: float = param(0.2, doc=f"translation noise from translation: {ALPHA}", check=NON_NEGATIVE)
    alpha4: float = param(0.2, doc=f"translation noise from rotation: {ALPHA}", check=NON_NEGATIVE)
    alpha5: float = param(0.2, doc="omnidirectional models only (no effect)", check=NON_NEGATIVE)
    base_frame_id: str = param("base_footprint", doc="ROS plumbing (no effect)")
    beam_skip_distance: float = param(0.5, unit="m", doc="beam skipping: a beam this far from the map is "
                                      "an outlier", check=NON_NEGATIVE)
    beam_skip_error_threshold: float = param(0.9, doc="beam skipping: above this share of outliers, skip "
                                             "none", check=FRACTION)
    beam_skip_threshold: float = param(0.3, doc="beam skipping: share of particles that must see a beam as "
                                       "an outlier", check=FRACTION)
    do_beamskip: bool = param(False, doc="beam skipping (likelihood_field_prob only)")
    global_frame_id: str = param("map", doc="ROS plumbing (no effect)")
    lambda_short: float = param(0.1, unit="1/m", doc="beam model: decay of the short-reading component",
                                check=NON_NEGATIVE)
    laser_likelihood_max_dist: float = param(2.0, unit="m", doc="likelihood field: distances are capped at "
                                             "this", check=POSITIVE)
    laser_max_range: float = param(100.0, unit="m", doc="<= 0: the scan's range_max")
    laser_min_range: float = param(-1.0, unit="m", doc="<= 0: the scan's range_min")
    laser_model_type: str = param("likelihood_field", doc="the sensor model",
                                  check=Check(lambda v: v in LASER_MODELS, f"one of {', '.join(LASER_MODELS)}"))
    set_initial_pose: bool = param(False, doc="start from initial_pose when no pose is given")
    initial_pose: dict = param({"x": 0.0, "y": 0.0, "z": 0.0, "yaw": 0.0}, object, unit="m, rad",
                               doc="x, y, z, yaw of set_initial_pose", parse=_initial_pose)
    max_beams: int = param(60, doc="beams the sensor model reads per scan",
                           check=Check(lambda v: 2 <= v <= MAX_BEAMS, f"an integer from 2 (nav2 divides by "
                                       f"max_beams - 1) to {MAX_BEAMS} (MAX_BEAMS)"))
    max_particles: int = param(2000, doc="KLD-sampling's upper bound (at most MAX_PARTICLES)", check=PARTICLES)
    min_particles: int = param(500, doc="KLD-sampling's lower bound (at most MAX_PARTICLES)", check=PARTICLES)
    odom_frame_id: str = param("odom", doc="ROS plumbing (no effect)")
    pf_err: float = param(0.05, doc="KLD-sampling: the error bound",
                          check=between(0, 1, open_lo=True, open_hi=True))
    pf_z: float = param(0.99, doc="KLD-sampling: the upper standard normal quantile", check=POSITIVE)
    recovery_alpha_fast: float = param(0.0, doc="augmented MCL: the fast average's rate (0: off)", check=FRACTION)
    recovery_alpha_slow: float = param(0.0, doc="augmented MCL: the slow average's rate (0: off)", check=FRACTION)
    resample_interval: int = param(1, doc="resample on every n-th filter update",
                                   check=at_least(1, "an integer >= 1"))
    robot_model_type: str = param("nav2_amcl::DifferentialMotionModel", doc="the motion model",
                                  check=MOTION_MODEL)
    save_pose_rate: float = param(0.5, unit="Hz", doc="ROS plumbing (no effect)")
    sigma_hit: float = param(0.2, unit="m", doc="std of a beam's hit component", check=POSITIVE)
    tf_broadcast: bool = param(True, doc="ROS plumbing (no effect)")
    transform_tolerance: float = param(1.0, unit="s", doc="ROS plumbing (no effect)")
    update_min_a: float = param(0.2, unit="rad", doc="update when turned more than this (nav2's gate: "
                                "stack.core.update_policy.Nav2MotionGate)", check=NON_NEGATIVE)
    update_min_d: float = param(0.25, unit="m", doc="update when moved more than this in x or in y, odom frame "
                                "(nav2's gate)", check=NON_NEGATIVE)
    z_hit: float = param(0.5, doc="weight of a beam's hit component", check=FRACTION)
    z_max: float = param(0.05, doc="weight of a beam's max-range component", check=FRACTION)
    z_rand: float = param(0.5, doc="weight of a beam's random component", check=FRACTION)
    z_short: float = param(0.05, doc="weight of a beam's short-reading component", check=FRACTION)
    always_reset_initial_pose: bool = param(False, doc="ROS plumbing (no effect)")
    first_map_only: bool = param(False, doc="ROS plumbing (no effect)")
    scan_topic: str = param("scan", doc="ROS plumbing (no effect)")
    map_topic: str = param("map", doc="ROS plumbing (no effect)")
    use_sim_time: bool = param(False, doc="every ROS 2 node has it; nav2 files always set it (no effect)")
    # added after Humble (docs/nav2_params.md cites where each is declared)
    random_seed: int = param(-1, doc="nav2: >= 0 seeds nav2's RNG, < 0 seeds it from the clock (no effect: "
                                     "every run here is seeded by the scenario's seed)")
    freespace_downsampling: bool = param(False, doc="nav2: keep fewer free cells for the uniform pose generator "
                                                    "on large maps, to save memory (no effect: every free cell is "
                                                    "kept, nav2's default)")
    service_introspection_mode: str = param(
        "disabled", doc="ROS 2 service introspection (no effect)",
        check=Check(lambda v: v in INTROSPECTION_MODES, f"one of {', '.join(INTROSPECTION_MODES)}"))
    initialize_at_saved_pose: bool | None = param(None, bool, doc="nav2: start from a pose saved to a file by an "
                                                                  "earlier run (no effect: a run starts afresh)")
    saved_pose_filepath: str = param("/tmp/amcl_saved_pose", doc="nav2: the file of initialize_at_saved_pose "
                                                                 "(no effect)")
    # not nav2 (HARNESS_NAMES)
    base_to_laser: tuple[float, float, float] = param(
        (0.0, 0.0, 0.0), object, unit="m, m, rad", parse=_mount,
        doc="the laser's mount [x, y, yaw] in base_frame: nav2 reads it from TF, the stack gets no TF "
            "(default: from /tf_static)")
    hypothesis_min_weight: float = param(
        0.05, check=FRACTION, doc="a cluster counts as a hypothesis (PoseEstimate.hypotheses, paper 001's "
                                  "'one cluster') when it holds at least this share of the weight")
    scan_deskew: bool = param(
        False, doc="move every beam to the scan's reference time with the odometry (nav2 scores a spinning "
                   "lidar's scan as if taken at one instant; not nav2, off by default)")
    likelihood_field_subdivision: int = param(
        1, check=Check(lambda v: 1 <= v <= 20, "an integer from 1 (nav2) to 20"),
        doc="k > 1: the likelihood field is the distance to the occupied cells' edges on a k-times finer grid "
            "(nav2 measures between cell centres, taking an occupied cell to contain the surface as in a SLAM "
            "map; the twin's exact maps have surfaces on cell edges)")
    beam_range_table: bool = param(
        True, doc="beam model: read the expected ranges from a range table built once per map "
                  "(docs/amcl_beam_table.md); false: cast every ray exactly, nav2's way")
    beam_table_cache_dir: str | None = param(None, PATH, doc="beam model: a folder keeping the range tables on "
                                                             "disk across runs (default: in memory only)")
    params_file: str | None = param(None, PATH, doc="a nav2 YAML (module docstring)")
    params_namespace: str | None = param(None, str, doc="the namespace whose amcl section params_file holds "
                                                        "(needed when the file has several)")


TABLE: dict[str, Param] = params_table(AmclParams)
NAV2_PARAMETERS: dict[str, Param] = {n: p for n, p in TABLE.items() if n not in HARNESS_NAMES}
HARNESS_PARAMETERS: dict[str, Param] = {n: p for n, p in TABLE.items() if n in HARNESS_NAMES}


def defaults() -> AmclParams:
    return resolve_params({})


def resolve_params(params: dict | None, where: str = "stack.params.") -> AmclParams:
    """nav2's defaults, then `params_file` (if given), then the other entries of `params`
    (`where` names them in errors: Text-MCL passes 'stack.params.amcl.')."""
    params = dict(params or {})
    refuse_unknown(METHOD, params, TABLE, where)
    file = params.pop("params_file", None)
    namespace = params.pop("params_namespace", None)
    base = None
    if namespace is not None and (not isinstance(namespace, str) or file is None):
        raise param_error("params_namespace", f"must be a namespace (a string) and comes with params_file, got "
                                              f"{namespace!r}", where)
    if file is not None:
        if not isinstance(file, PATH):
            raise param_error("params_file", f"must be a file path, got {file!r}", where)
        base = resolve(METHOD, TABLE, load_nav2_yaml(file, where, namespace), where=f"{file}: amcl.ros__parameters.")
    p = resolve(METHOD, TABLE, params, where=where, base=base)
    if file is not None:
        p["params_file"] = str(file)
        p["params_namespace"] = namespace
    if p["max_particles"] < p["min_particles"]:
        raise param_error("max_particles", f"must be at least min_particles ({p['min_particles']}), "
                                           f"got {p['max_particles']!r}", where)
    if p["max_particles"] * p["max_beams"] > MAX_PARTICLE_BEAMS:
        raise param_error("max_particles", f"max_particles x max_beams = {p['max_particles']} x {p['max_beams']} "
                                           f"particle-beam pairs per update; at most {MAX_PARTICLE_BEAMS} "
                                           "(MAX_PARTICLE_BEAMS)", where)
    z = Z_WEIGHTS[p["laser_model_type"]]
    if sum(p[k] for k in z) <= 0:
        raise param_error(z[0], f"the {p['laser_model_type']} model's weights {' + '.join(z)} must sum to more "
                                f"than 0, got {' + '.join(f'{p[k]:g}' for k in z)}", where)
    return AmclParams(**p)


NODE = "amcl"
WILDCARD = "**"


def _ros_sections(doc: Any) -> dict[str, Any]:
    """Every `ros__parameters` mapping of a ROS 2 parameter file under its node's fully
    qualified name without the leading slash ('amcl', 'robot1/amcl', '**', '**/amcl'): ROS 2
    nests namespaces as mappings (`robot1: amcl: ...`) or joins them with slashes
    (`/robot1/amcl:`), or mixes the two."""
    sections: dict[str, Any] = {}

    def walk(node: Any, names: list[str]) -> None:
        if not isinstance(node, dict):
            return
        for key, value in node.items():
            if key == "ros__parameters":  # other nodes' sections are not checked
                name = "/".join(names)
                if isinstance(sections.get(name), dict) and isinstance(value, dict):
                    value = {**sections[name], **value}
                sections[name] = value
            elif isinstance(key, str):
                walk(value, names + [k for k in key.split("/") if k])

    walk(doc, [])
    return sections


def _amcl_sections(doc: Any, path: Path, namespace: str | None, where: str) -> list[tuple[str, dict, bool]]:
    """(section name, parameters, wildcard) of the sections that apply to AMCL in `namespace`,
    the weakest first: `/**` (every node), `/**/amcl` (AMCL in any namespace), then the
    namespace's own `amcl` section, which wins."""
    sections = _ros_sections(doc)
    own = {name.rpartition("/")[0]: params for name, params in sections.items()
           if name.rpartition("/")[2] == NODE and WILDCARD not in name}
    if namespace is not None:
        namespace = namespace.strip("/")
        if own and namespace not in own:
            raise param_error("params_namespace", f"{path} has no amcl section in namespace {namespace!r}; its "
                                                  f"namespaces: {_namespaces(own)}", where)
    elif len(own) > 1:
        raise param_error("params_namespace", f"{path} holds amcl sections of several namespaces: "
                                              f"{_namespaces(own)}; choose one with params_namespace", where)
    else:
        namespace = next(iter(own), "")
    found = [(f"/{WILDCARD}", sections[WILDCARD], True)] if WILDCARD in sections else []
    if f"{WILDCARD}/{NODE}" in sections:
        found.append((f"/{WILDCARD}/{NODE}", sections[f"{WILDCARD}/{NODE}"], False))
    if namespace in own:
        found.append(("/".join(filter(None, [namespace, NODE])), own[namespace], False))
    return found


def _namespaces(own: dict) -> str:
    return ", ".join(f"/{n}" if n else "(none: amcl at the top)" for n in sorted(own))


def load_nav2_yaml(path: str | Path, where: str = "stack.params.", namespace: str | None = None) -> dict:
    """The AMCL parameters of a nav2 parameter file, names checked: its `amcl: ros__parameters:`
    mapping, under a namespace (`robot1: amcl:` or `/robot1/amcl:`; `namespace` chooses one
    when the file holds several), over what the `/**` and `/**/amcl` wildcard sections give
    every node (of a `/**` section, the names AMCL does not declare are other nodes' and are
    left alone, as ROS 2 does). A file's text is parsed once per process (a sweep worker
    builds hundreds of filters on it); each call gets a copy of its own."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as err:
        raise param_error("params_file", f"cannot read {path}: {err}", where) from None
    key = (str(path), text, where, namespace)
    if key not in _NAV2_PARSED:
        if len(_NAV2_PARSED) >= NAV2_PARSED_KEPT:
            _NAV2_PARSED.pop(next(iter(_NAV2_PARSED)))
        _NAV2_PARSED[key] = _parse_nav2_yaml(path, text, where, namespace)
    return copy.deepcopy(_NAV2_PARSED[key])


NAV2_PARSED_KEPT = 8  # parameter files kept parsed (a sweep reads one or two)
_NAV2_PARSED: dict[tuple, dict] = {}


def _parse_nav2_yaml(path: Path, text: str, where: str, namespace: str | None) -> dict:
    try:
        doc = load_yaml(text)  # bounded (stack.core.yaml_input)
    except (yaml.YAMLError, YamlInputError) as err:
        raise param_error("params_file", f"{path} is not YAML: {err}", where) from None
    found = _amcl_sections(doc, path, namespace, where)
    if not any(not wildcard for _, _, wildcard in found):
        raise StackConfigError(f"{path}: not a nav2 parameter file for AMCL: expected the layout "
                               "'amcl: ros__parameters: {...}' (or under a namespace: "
                               "'robot1: amcl: ros__parameters:', '/robot1/amcl: ros__parameters:')")
    params: dict = {}
    for section, given, wildcard in found:
        if not isinstance(given, dict):
            raise StackConfigError(f"{path}: {section}.ros__parameters: must be a mapping of AMCL's parameters, "
                                   f"got {given!r}")
        given = _dotted_pose(dict(given))
        if wildcard:
            given = {k: v for k, v in given.items() if k in NAV2_PARAMETERS}
        if "params_file" in given:
            raise StackConfigError(f"{path}: {section}.ros__parameters.params_file: a parameter file cannot "
                                   "name another")
        refuse_unknown(METHOD, given, NAV2_PARAMETERS, f"{path}: {section}.ros__parameters.")
        if "initial_pose" in given and isinstance(params.get("initial_pose"), dict) \
                and isinstance(given["initial_pose"], dict):
            given["initial_pose"] = {**params["initial_pose"], **given["initial_pose"]}
        params.update(given)
    return params


def _dotted_pose(params: dict) -> dict:
    """ROS 2 also takes the nested initial pose written with dots."""
    dotted = {k: params.pop(k) for k in list(params) if isinstance(k, str) and k.startswith("initial_pose.")}
    if dotted:
        pose = dict(params.get("initial_pose") or {})
        pose.update({k.split(".", 1)[1]: v for k, v in dotted.items()})
        params["initial_pose"] = pose
    return params
