"""Load a scenario file into a `Scenario`, refusing mistakes with the file, line and field.

The YAML is composed into nodes (which carry their line marks) and walked field by field,
so every error reads like

    scenarios/x.yaml:12: field 'script[1].drive.speed': must be a positive number, got -0.5

Unknown keys are refused everywhere except inside the free-form mappings (world
overrides and inline spec, which `WorldRef.build` checks against the world spec, and
stack / strategy params, which the method checks). The world itself is not built here.
"""

from __future__ import annotations

import math
from dataclasses import fields as _fields, replace
from pathlib import Path

import yaml
from yaml.nodes import MappingNode, ScalarNode, SequenceNode

from stack.core.yaml_input import YamlInputError, compose_yaml
from twin.odometry import Calibration
from twin.presets import PRESETS
from twin.robots import LIDAR_OVERRIDES, SHIPPED, RobotProfileError, with_camera_band, with_lidar
from twin.world_spec import map_file_relative_to
from harness.scenario.fields import ANGLE, COORDINATE, DISTANCE, DURATION, Context, Field, index_lines
from harness.scenario.people import check_people, parse_people
from harness.scenario.changes import CHANGE_KINDS, NOT_YET, check_changes
from harness.scenario.placement import check_placements
from harness.scenario.stack_map import check_stack_maps, load_stack_map
from harness.trace.param_files import FILE_PARAMS
from harness.scenario.model import (
    MAX_COMPARED_STACKS, MAX_RUNS, MAX_SEEDS, MAX_START_LOCATIONS,
    DEFAULT_DURATION_LIMIT, DEFAULT_INITIAL_STD, DEFAULT_METHOD, DEFAULT_SEEDS, EVENT_KINDS, OPERATORS, RUN_METRICS,
    STEP_KINDS, SWEEP_METRICS, DriveStep, Event, Expectation, Expectations, GotoStep, Kidnap, Metric, NamedPose, Region,
    RobotRef, RotateStep, RunPassRate, Scenario, ScenarioError, StackComparison, StackRef, StartSpec, Step, StrategyStep,
    SuccessCriterion, Trigger,
    Variant, WaitStep, WorldRef, located_error,
)

__all__ = ["load_scenario", "ScenarioError"]

TOP_KEYS = ("name", "description", "tags", "world", "robot", "stack", "compare", "start", "script", "events", "people",
            "allow_contact", "seeds", "success", "expect", "duration_limit", "changes", "compare_expect")
TOP_REQUIRED = ("name", "world", "robot", "start", "script")
VARIANT_KEYS = ("label", "stack", "script", "expect")
POSE_KEYS = ("x", "y", "yaw_deg", "floor")
CALIBRATION_KEYS = tuple(f.name for f in _fields(Calibration))
TRIGGER_KEYS = ("at_time", "after_distance")
ROBOT_KEYS = ("name", "urdf", "profile", "package_path", "lidar", "calibration", "camera", "camera_band",
              "camera_columns")


def load_scenario(path: str | Path) -> Scenario:
    """Read, validate and convert one scenario file (see docs/scenarios.md)."""
    path = Path(path)
    source = str(path)
    try:
        text = path.read_text(encoding="utf-8")
    except UnicodeDecodeError:
        raise ScenarioError(f"{source}: not a text file (UTF-8 expected)", path=source) from None
    except OSError as err:
        raise ScenarioError(f"{source}: cannot read: {err.strerror or err}", path=source) from None
    try:
        root = compose_yaml(text, yaml.SafeLoader)  # bounded: no alias bomb, no endless nesting
    except YamlInputError as err:
        raise located_error(source, err.line, None, f"not a usable YAML file: {err}") from None
    except yaml.YAMLError as err:
        mark = getattr(err, "problem_mark", None) or getattr(err, "context_mark", None)
        line = mark.line + 1 if mark is not None else None
        problem = getattr(err, "problem", None) or str(err)
        context = getattr(err, "context", None)
        detail = f"{context}, {problem}" if context else problem
        raise located_error(source, line, None, f"not valid YAML: {detail}") from None
    if root is None:
        raise ScenarioError(f"{source}: empty file; a scenario is a mapping with at least "
                            f"{', '.join(TOP_REQUIRED)}", path=source)
    ctx = Context(source)
    top = Field(ctx, root, "", root.start_mark.line + 1)
    if not isinstance(root, MappingNode):
        top.fail(f"a scenario is a mapping of fields ({', '.join(TOP_KEYS)}), got {top.describe()}")
    lines: dict[str, int] = {}
    index_lines(root, "", lines)
    parser = _Parser(ctx, top, path, lines)
    scenario = parser.scenario()
    check_placements(scenario)  # every pose the robot is put at is on the free floor
    check_people(scenario, *parser.people)  # every walker's path and region too
    check_changes(scenario)  # the world can take each change made after mapping
    check_stack_maps(scenario)  # a stack's own map covers the starts
    return scenario


# --- nodes with their lines -----------------------------------------------------------------------


# --- the scenario, section by section ---------------------------------------------------------------
class _Parser:
    def __init__(self, ctx: Context, top: Field, path: Path, lines: dict[str, int]):
        self.ctx, self.top, self.path, self.lines = ctx, top, path, lines
        self.camera_off_fields: list[Field] = []
        self.robot_profile = None  # twin.robots.RobotProfile of the robot section, once read
        self.people: tuple = ([], {})  # walkers and the field of each (harness/scenario/people.py)

    def scenario(self) -> Scenario:
        f = self.top.mapping(TOP_KEYS, TOP_REQUIRED)
        name = f["name"].text()
        description = "" if "description" not in f or f["description"].is_null else f["description"].text()
        tags = tuple(t.text() for t in f["tags"].sequence("a list of tags")) if "tags" in f else ()
        world = self.world(f["world"])
        robot = self.robot(f["robot"])
        stack = self.stack(f["stack"]) if "stack" in f else StackRef(scan_topic=self.robot_profile.lidar.topic,
                                                                      camera_topic=self._first_camera_topic())
        start = self.start(f["start"])
        robot_profile = self.robot_profile
        drive = robot_profile.drive
        script = self.script(f["script"], robot.name, drive)
        seeds = f["seeds"].integer(1, "a positive integer", MAX_SEEDS, "MAX_SEEDS") if "seeds" in f else DEFAULT_SEEDS
        duration_limit = f["duration_limit"].number("positive", bound=DURATION) if "duration_limit" in f \
            else DEFAULT_DURATION_LIMIT
        events = tuple(self.event(item, robot, duration_limit)
                       for item in (f["events"].sequence("a list of events") if "events" in f
                                    and not f["events"].is_null else []))
        if "people" in f:
            self.people = parse_people(f["people"])
        success = self.success(f["success"]) if "success" in f else SuccessCriterion()
        expect = self.expect(f["expect"], events) if "expect" in f else Expectations()
        variants = self.compare(f["compare"], robot.name, drive, events) if "compare" in f else ()
        scripts = [script] + [v.script for v in variants if v.script is not None]
        takes_images = robot.camera or any(isinstance(step, StrategyStep) for sc in scripts for step in sc)
        if takes_images and robot_profile.camera is None:
            f["robot"].fail(f"robot {robot.name!r} has no camera, and a strategy step captures images")
        for body in self.camera_off_fields:
            if not takes_images:
                body.fail("the robot takes no images in this scenario (no robot.camera: true, no strategy step "
                          "that captures); a camera_off event would change nothing")
        across = self.across(f["compare_expect"], variants) if "compare_expect" in f else ()
        if variants and "stack" in f:
            f["stack"].fail("with compare, each compared entry names its own stack; remove the top-level stack")
        self.check_something(f, expect, variants)
        self.check_runs(f, start, seeds, variants)
        return Scenario(name=name, path=self.path, description=description, world=world, robot=robot,
                        stack=stack, start=start, script=script, events=events, seeds=seeds, expect=expect,
                        success=success, duration_limit=duration_limit, tags=tags, variants=variants, across=across,
                        allow_contact=f["allow_contact"].boolean() if "allow_contact" in f else False,
                        people=tuple(self.people[0]),
                        changes=self.changes(f["changes"]) if "changes" in f else (), lines=dict(self.lines))

    def script(self, node: Field, robot: str, drive) -> tuple[Step, ...]:
        items = node.sequence("a list of steps")
        if not items:
            node.fail(f"needs at least one step ({', '.join(STEP_KINDS)})")
        return tuple(self.step(item, robot, drive) for item in items)

    def check_something(self, f, expect: Expectations, variants: tuple[Variant, ...]) -> None:
        """A scenario that checks nothing would pass whatever happened: refuse it."""
        hint = ("a scenario must check something: give expect.run (each run) and/or expect.sweep (the sweep), "
                'e.g. expect: {run: [{metric: final_position_error, "<=": 0.05, unit: m, source: "goal"}]}')
        if not variants:
            if expect.empty:
                (f["expect"] if "expect" in f else self.top).fail(hint)
            return
        for v in variants:
            own = v.expect if v.expect is not None else expect
            if own.empty:
                self.top.fail(f"{hint}; compared stack {v.label!r} has none",
                              line=self.lines.get(v.field_path), path=f"{v.field_path}.expect")

    def check_runs(self, f, start: StartSpec, seeds: int, variants: tuple[Variant, ...]) -> None:
        """A sweep runs start locations x seeds x compared stacks: at most MAX_RUNS."""
        runs = max(1, len(start.poses)) * seeds * max(1, len(variants))
        if runs > MAX_RUNS:
            (f["seeds"] if "seeds" in f else f["start"]).fail(
                f"a sweep of {max(1, len(start.poses))} start location(s) x {seeds} seed(s) x "
                f"{max(1, len(variants))} stack(s) is {runs} runs; at most {MAX_RUNS} (MAX_RUNS)")

    def compare(self, node: Field, robot: str, drive, events) -> tuple[Variant, ...]:
        items = node.sequence("a list of compared stacks, each {label, stack, script?, expect?}")
        if len(items) < 2:
            node.fail(f"compare needs at least two entries (one row each), got {len(items)}")
        if len(items) > MAX_COMPARED_STACKS:
            node.fail(f"at most {MAX_COMPARED_STACKS} compared stacks (MAX_COMPARED_STACKS), got {len(items)}")
        out: list[Variant] = []
        for item in items:
            f = item.mapping(VARIANT_KEYS, ("label", "stack"))
            label = f["label"].text()
            if any(v.label == label for v in out):
                f["label"].fail(f"duplicate label {label!r}; each compared stack needs its own")
            out.append(Variant(label=label, stack=self.stack(f["stack"]),
                               script=self.script(f["script"], robot, drive) if "script" in f else None,
                               expect=self.expect(f["expect"], events) if "expect" in f else None,
                               field_path=item.path))
        return tuple(out)

    # world / robot / stack
    def world(self, node: Field) -> WorldRef:
        f = node.mapping(("preset", "map", "overrides", "spec", "floor"))
        if sum(k in f for k in ("preset", "map", "spec")) != 1:
            node.fail("give exactly one of preset (a named world: " + ", ".join(sorted(PRESETS))
                      + "), map (a nav2 map YAML, docs/worlds.md) or spec (an inline world spec)")
        here = self.path.parent
        preset_name, map_file, overrides, spec = None, None, {}, None
        if "spec" in f:
            if "overrides" in f:
                f["overrides"].fail("overrides apply to a preset or a map; with an inline spec write the values into spec")
            spec = map_file_relative_to(f["spec"].free_mapping(), here)
            if not spec:
                f["spec"].fail("must be a world spec mapping (docs/worlds.md), got an empty one")
        else:
            if "map" in f:
                name = f["map"].text()
                map_file = name if Path(name).is_absolute() else str(here / name)
            else:
                preset_name = f["preset"].text(sorted(PRESETS))
            overrides = map_file_relative_to(f["overrides"].free_mapping(), here) if "overrides" in f else {}
        floor = f["floor"].floor() if "floor" in f else None
        return WorldRef(preset=preset_name, overrides=overrides, spec=spec, map=map_file, floor=floor,
                        source=self.ctx.source,
                        line=node.line, lines={k: v for k, v in self.lines.items() if k.startswith("world")})

    def robot(self, node: Field) -> RobotRef:
        f = node.mapping(ROBOT_KEYS)
        if not {"name", "urdf", "profile"} & set(f):
            node.fail("required (or urdf and profile: a robot's files, see docs/robots.md)", path=node.child("name"))
        if ("name" in f) == ("profile" in f) or ("urdf" in f) != ("profile" in f):
            node.fail(f"give either name (a shipped robot: {', '.join(sorted(SHIPPED))}) or urdf and profile "
                      "(a robot's files, see docs/robots.md)")
        if "package_path" in f and "profile" not in f:
            f["package_path"].fail("package_path resolves the package:// URIs of a robot's urdf; give urdf and profile")
        files = {}
        if "name" in f:
            ref = RobotRef(name=f["name"].text(sorted(SHIPPED)))
        else:
            for key in ("urdf", "profile"):
                files[key] = self._scenario_file(f[key])
            package_path = tuple(self._scenario_dir(item) for item in f["package_path"].sequence("a list of folders")) \
                if "package_path" in f and not f["package_path"].is_null else ()
            ref = RobotRef(name="", urdf=files["urdf"], profile=files["profile"], package_path=package_path)
        try:
            profile = ref.base_profile()
        except ScenarioError as err:
            if "name" in f:
                raise
            at = f["urdf"] if str(err).startswith(str(files["urdf"])) else f["profile"]
            at.fail(str(err))
        lidar: dict[str, float] = {}
        if "lidar" in f and not f["lidar"].is_null:
            for key, item in f["lidar"].mapping(LIDAR_OVERRIDES).items():
                value = item.number(bound=None)  # with_lidar has each override's bound
                try:
                    with_lidar(profile, **{key: value})
                except RobotProfileError as err:
                    item.fail(str(err).split(": ", 1)[-1])
                lidar[key] = value
        calibration: dict[str, float] = {}
        if "calibration" in f and not f["calibration"].is_null:
            for key, item in f["calibration"].mapping(CALIBRATION_KEYS).items():
                value = item.number()
                if not -1.0 < value < 1.0:
                    item.fail(f"must be a fraction between -1 and 1 (0.01 = 1 %), got {value!r}")
                calibration[key] = value
        camera = f["camera"].boolean() if "camera" in f else False
        if camera and profile.camera is None:
            f["camera"].fail(f"robot {profile.name!r} has no camera (its profile has no camera section)")
        band = self._camera_window(f["camera_band"], profile, "rows") \
            if "camera_band" in f and not f["camera_band"].is_null else None
        columns = self._camera_window(f["camera_columns"], profile, "columns") \
            if "camera_columns" in f and not f["camera_columns"].is_null else None
        self.robot_profile = profile  # before the overrides: the drive limits and camera the script is checked against
        return replace(ref, name=profile.name, lidar=lidar, calibration=calibration, camera=camera, camera_band=band,
                       camera_columns=columns, loaded=(ref.files(), profile))

    @staticmethod
    def _camera_window(node: Field, profile, of: str) -> tuple[float, float]:
        """`robot.camera_band: [top, bottom]`: the rows (fractions of the image height) the twin renders;
        `robot.camera_columns: [left, right]`: the columns (fractions of the width) of them."""
        ends, size = ("[top, bottom]", "height") if of == "rows" else ("[left, right]", "width")
        items = node.sequence(f"a list {ends} of fractions of the image {size}")
        if len(items) != 2:
            node.fail(f"must be {ends}, two fractions of the image {size}, got {len(items)} values")
        window = (items[0].number(), items[1].number())
        try:
            if of == "rows":
                with_camera_band(profile, *window)
            else:
                with_camera_band(profile, 0.0, 1.0, columns=window)
        except RobotProfileError as err:
            node.fail(str(err))
        return window

    def _scenario_file(self, node: Field) -> Path:
        path = self._scenario_dir(node)
        if not path.is_file():
            node.fail(f"file not found: {path} (paths are relative to the scenario file)")
        return path

    def _scenario_dir(self, node: Field) -> Path:
        return (self.path.parent / node.text()).resolve()

    def stack(self, node: Field) -> StackRef:
        f = node.mapping(("method", "params", "map", "scan_topic", "camera_topic"))
        method = f["method"].text() if "method" in f else DEFAULT_METHOD
        topics = [lidar.topic for lidar in self.robot_profile.lidars]
        scan_topic = f["scan_topic"].text() if "scan_topic" in f else topics[0]
        if scan_topic not in topics:
            f["scan_topic"].fail(f"robot {self.robot_profile.name!r} has no lidar on {scan_topic!r}; its lidars "
                                 f"publish on {', '.join(topics)} (stack.scan_topic chooses the one the stack "
                                 "localizes on)")
        camera_topic = self._camera_topic(f["camera_topic"]) if "camera_topic" in f else self._first_camera_topic()
        params = f["params"].free_mapping() if "params" in f else {}
        map_path = None
        if "map" in f:
            given = Path(f["map"].text())
            map_path = str(given if given.is_absolute() else self.path.parent / given)
            load_stack_map(map_path, f["map"])  # a bad map file fails here, naming file and field
        return StackRef(method=method, params=self._files_relative_to_scenario(params), map=map_path,
                        scan_topic=scan_topic, camera_topic=camera_topic)

    def _first_camera_topic(self) -> str:
        cameras = self.robot_profile.cameras
        return cameras[0].topic if cameras else StackRef.camera_topic

    def _camera_topic(self, node: Field) -> str:
        """`stack.camera_topic`: the namespace of one of the robot's cameras."""
        topic, profile = node.text(), self.robot_profile
        topics = [camera.topic for camera in profile.cameras]
        if not topics:
            node.fail(f"robot {profile.name!r} has no camera (its profile has no camera or cameras section)")
        if topic not in topics:
            node.fail(f"robot {profile.name!r} has no camera on {topic!r}; its cameras publish under "
                      f"{', '.join(topics)} (stack.camera_topic chooses the one whose images the stack reads)")
        return topic

    def changes(self, node: Field) -> tuple:
        """`changes:` (harness/scenario/changes.py): what changed in the world after mapping."""
        out = []
        for item in [] if node.is_null else node.sequence("a list of changes"):
            kind, body = _one_kind(item, {**CHANGE_KINDS, **NOT_YET}, "change")
            if kind in NOT_YET:
                body.fail(f"{kind} is not available: {NOT_YET[kind]}")
            out.append(CHANGE_KINDS[kind].parse(body))
        return tuple(out)

    def _files_relative_to_scenario(self, params: dict) -> dict:
        """Paths in a method's parameters (at any depth: text_mcl's amcl.params_file) are
        relative to this scenario."""
        out = {}
        for key, value in params.items():
            if isinstance(value, dict):
                value = self._files_relative_to_scenario(value)
            elif key in FILE_PARAMS and isinstance(value, str) and value and not Path(value).is_absolute():
                value = str(self.path.parent / value)
            out[key] = value
        return out

    # start
    def start(self, node: Field) -> StartSpec:
        f = node.mapping(("pose", "named", "random", "initial_pose_known", "initial_covariance"))
        kinds = [k for k in ("pose", "named", "random") if k in f]
        if len(kinds) != 1:
            node.fail("give exactly one of pose (one known start), named (a list of named start poses) or "
                      f"random (a region); got {' and '.join(kinds) if kinds else 'none'}")
        kind = kinds[0]
        poses: tuple[NamedPose, ...] = ()
        region = None
        if kind == "pose":
            poses = (self.pose(f["pose"], "start"),)
        elif kind == "named":
            items = f["named"].sequence("a list of named poses")
            if not items:
                f["named"].fail("needs at least one named pose")
            if len(items) > MAX_START_LOCATIONS:
                f["named"].fail(f"at most {MAX_START_LOCATIONS} named start locations (MAX_START_LOCATIONS), "
                                f"got {len(items)}")
            seen: set[str] = set()
            named = []
            for item in items:
                pose = self.pose(item, None)
                if pose.name in seen:
                    item.fail(f"start name {pose.name!r} is used twice; names must be unique", path=f"{item.path}.name")
                seen.add(pose.name)
                named.append(pose)
            poses = tuple(named)
        else:
            region = self.region(f["random"])
        known = f["initial_pose_known"].boolean() if "initial_pose_known" in f else False
        covariance = DEFAULT_INITIAL_STD
        if "initial_covariance" in f:
            cov = f["initial_covariance"]
            if not known:
                cov.fail("only meaningful with initial_pose_known: true")
            items = cov.sequence("a list [sx, sy, syaw_deg] of standard deviations") \
                if isinstance(cov.node, SequenceNode) else None
            if items is None or len(items) != 3:
                cov.fail(f"must be [sx, sy, syaw_deg] (standard deviations in m, m, deg), got {cov.describe()}")
            sx, sy, syaw = (item.number("positive", bound=b)
                            for item, b in zip(items, (DISTANCE, DISTANCE, ANGLE), strict=True))
            covariance = (sx, sy, math.radians(syaw))
        return StartSpec(kind=kind, poses=poses, region=region, initial_pose_known=known,
                         initial_covariance=covariance)

    def pose(self, node: Field, name: str | None) -> NamedPose:
        keys = POSE_KEYS if name is not None else ("name",) + POSE_KEYS
        f = node.mapping(keys, ("x", "y") if name is not None else ("name", "x", "y"))
        return NamedPose(name=name if name is not None else f["name"].text(), x=f["x"].number(bound=COORDINATE),
                         y=f["y"].number(bound=COORDINATE),
                         yaw=math.radians(f["yaw_deg"].number(bound=ANGLE)) if "yaw_deg" in f else 0.0,
                         floor=f["floor"].floor() if "floor" in f else None)

    def region(self, node: Field) -> Region:
        f = node.mapping(POSE_KEYS, ("x", "y"))
        x_min, x_max = f["x"].pair("m", COORDINATE)
        y_min, y_max = f["y"].pair("m", COORDINATE)
        yaw = None
        if "yaw_deg" in f:
            y = f["yaw_deg"]
            if isinstance(y.node, ScalarNode) and y.value() == "any":
                yaw = None
            elif isinstance(y.node, SequenceNode):
                a, b = y.pair("deg", ANGLE)
                yaw = (math.radians(a), math.radians(b))
            else:
                y.fail(f"must be any or a range [min, max] in deg, got {y.describe()}")
        return Region(x_min=x_min, x_max=x_max, y_min=y_min, y_max=y_max, yaw=yaw,
                      floor=f["floor"].floor() if "floor" in f else None)

    # script
    def step(self, item: Field, robot: str, drive) -> Step:
        kind, body = _one_kind(item, STEP_KINDS, "step")
        if kind == "drive":
            f = body.mapping(("distance", "speed"), ("distance", "speed"))
            return DriveStep(distance=f["distance"].number("positive", bound=DISTANCE),
                             speed=_speed(f["speed"], robot, drive))
        if kind == "rotate":
            f = body.mapping(("angle_deg", "rate_deg_s"), ("angle_deg", "rate_deg_s"))
            angle = f["angle_deg"].number(nonzero=True, bound=ANGLE)
            rate = f["rate_deg_s"].number("positive")
            top = math.degrees(drive.max_angular)
            if rate > top + 1e-9:
                f["rate_deg_s"].fail(f"must be at most {robot}'s turning limit {top:g} deg/s, got {rate:g}")
            return RotateStep(angle=math.radians(angle), rate=math.radians(rate))
        if kind == "goto":
            f = body.mapping(("x", "y", "yaw_deg", "speed"), ("x", "y", "speed"))
            yaw = None if "yaw_deg" not in f or f["yaw_deg"].is_null else math.radians(f["yaw_deg"].number(bound=ANGLE))
            return GotoStep(x=f["x"].number(bound=COORDINATE), y=f["y"].number(bound=COORDINATE),
                            speed=_speed(f["speed"], robot, drive), yaw=yaw)
        if kind == "wait":
            f = body.mapping(("duration",), ("duration",))
            return WaitStep(duration=f["duration"].number("positive", bound=DURATION))
        f = body.mapping(("name", "params"), ("name",))
        return StrategyStep(name=f["name"].text(), params=f["params"].free_mapping() if "params" in f else {})

    # events
    def event(self, item: Field, robot: RobotRef, duration_limit: float) -> Event:
        kind, body = _one_kind(item, EVENT_KINDS, "event")
        cls = EVENT_KINDS[kind]
        f = body.mapping(TRIGGER_KEYS + cls.keys, cls.required)
        given = [k for k in TRIGGER_KEYS if k in f]
        if len(given) != 1:
            body.fail("give exactly one trigger, at_time (s) or after_distance (m travelled); got "
                      + (" and ".join(given) if given else "neither"))
        at_time = f["at_time"].number("non_negative", bound=DURATION) if "at_time" in f else None
        after = f["after_distance"].number("non_negative", bound=DISTANCE) if "after_distance" in f else None
        if at_time is not None and at_time >= duration_limit:
            f["at_time"].fail(f"{at_time:g} s is not before duration_limit {duration_limit:g} s; the event would never fire")
        if getattr(cls, "needs_camera", False):
            self.camera_off_fields.append(body)  # checked once the scripts are known (captures on request count)
        return cls.parse(f, Trigger(at_time=at_time, after_distance=after))

    # success / expectations
    def success(self, node: Field) -> SuccessCriterion:
        f = node.mapping(("max_position_error", "max_heading_error_deg"))
        default = SuccessCriterion()
        return SuccessCriterion(
            max_position_error=f["max_position_error"].number("positive", bound=DISTANCE) if "max_position_error" in f
            else default.max_position_error,
            max_heading_error=math.radians(f["max_heading_error_deg"].number("positive", bound=ANGLE))
            if "max_heading_error_deg" in f else default.max_heading_error)

    def expect(self, node: Field, events: tuple[Event, ...]) -> Expectations:
        f = node.mapping(("run", "sweep", "min_run_pass_rate"))
        out = {}
        for group, known, other in (("run", RUN_METRICS, SWEEP_METRICS), ("sweep", SWEEP_METRICS, RUN_METRICS)):
            items = [] if group not in f or f[group].is_null else f[group].sequence("a list of expectations")
            out[group] = tuple(self.expectation(item, group, known, other, events) for item in items)
        rate = None
        if "min_run_pass_rate" in f:
            r = f["min_run_pass_rate"].mapping(("value", "source"), ("value", "source"),
                                               what=' like {value: 0.9, source: "paper ...: 90 %"}')
            value = r["value"].number()
            if not 0.0 <= value <= 1.0:
                r["value"].fail(f"a fraction of runs in [0, 1] (0.9, not 90), got {value:g}")
            if not out["run"]:
                f["min_run_pass_rate"].fail("applies to expect.run, which is empty")
            rate = RunPassRate(value, r["source"].text())
        return Expectations(run=out["run"], sweep=out["sweep"], min_run_pass_rate=rate)

    def expectation(self, item: Field, group: str, known: dict[str, Metric], other: dict[str, Metric],
                    events: tuple[Event, ...]) -> Expectation:
        ops = tuple(OPERATORS)
        f = item.mapping(("metric",) + ops + ("unit", "source"), ("metric",),
                         what=" like {metric: final_position_error, \"<=\": 0.10, unit: m, source: goal}")
        metric_field = f["metric"]
        metric = metric_field.text()
        if metric not in known:
            hint = (f"; {metric} is a {'sweep' if group == 'run' else 'run'} metric, "
                    f"put it under expect.{'sweep' if group == 'run' else 'run'}") if metric in other else ""
            metric_field.fail(f"unknown {group} metric {metric!r}{hint}; allowed: {', '.join(known)}")
        spec = known[metric]
        given = [op for op in ops if op in f]
        if len(given) != 1:
            item.fail(f"give exactly one comparison ({', '.join(ops)}) with the threshold, e.g. \"<=\": 0.10; got "
                      + (" and ".join(repr(g) for g in given) if given else "none"))
        op = given[0]
        value = f[op].number()
        if spec.bounds is not None and not spec.bounds[0] <= value <= spec.bounds[1]:
            f[op].fail(f"{metric} takes values in [{spec.bounds[0]:g}, {spec.bounds[1]:g}]"
                       + (" (a fraction: 0.962, not 96.2)" if spec.bounds == (0, 1) and "rate" in metric else "")
                       + f", got {value:g}")
        unit = spec.unit
        if "unit" in f:
            written = "" if f["unit"].is_null else f["unit"].value()
            if not isinstance(written, str) or written != spec.unit:
                f["unit"].fail(f"{metric} is measured in {spec.unit or 'no unit (leave unit out)'}, "
                               f"got {f['unit'].describe()}")
        if "source" not in f:
            item.fail("required: say where the threshold comes from (e.g. 'goal', 'paper 001 Table 3')",
                      path=item.child("source"))
        source = f["source"].text()
        if metric == "recovered_after_kidnap_distance" and not any(isinstance(e, Kidnap) for e in events):
            metric_field.fail("recovered_after_kidnap_distance needs a kidnap event in events")
        return Expectation(metric=metric, op=op, value=value, unit=unit, source=source, line=item.line)


    def across(self, node: Field, variants: tuple[Variant, ...]) -> tuple[StackComparison, ...]:
        """compare_expect: a compared stack's sweep metric against another's (times a factor)."""
        if not variants:
            node.fail("compares the stacks of `compare:`; this scenario compares none")
        labels = [v.label for v in variants]
        ops = tuple(op for op in OPERATORS if op != "==")
        out = []
        for item in node.sequence("a list of comparisons between compared stacks"):
            f = item.mapping(("metric", "of", "times", "source") + ops, ("metric", "of", "source"),
                             what=' like {metric: update_time_ratio, of: Text-MCL, "<": AMCL, source: "paper ..."}')
            metric = f["metric"].text()
            if metric not in SWEEP_METRICS:
                f["metric"].fail(f"unknown sweep metric {metric!r}; allowed: {', '.join(SWEEP_METRICS)}")
            of = f["of"].text(labels)
            given = [op for op in ops if op in f]
            if len(given) != 1:
                item.fail(f"give exactly one comparison ({', '.join(ops)}) with the other stack's label; got "
                          + (" and ".join(repr(g) for g in given) if given else "none"))
            other = f[given[0]].text(labels)
            if other == of:
                f[given[0]].fail(f"compares {of!r} with itself")
            times = f["times"].number("positive") if "times" in f else 1.0
            out.append(StackComparison(metric, of, given[0], other, times, f["source"].text(), item.line))
        return tuple(out)


def _one_kind(item: Field, kinds: dict[str, type], what: str) -> tuple[str, Field]:
    allowed = tuple(kinds)
    f = item.mapping(allowed, what=f" with one key naming the {what} kind ({', '.join(allowed)})")
    if len(f) != 1:
        item.fail(f"a {what} has exactly one key naming its kind ({', '.join(allowed)}); "
                  f"got {', '.join(f) if f else 'none'}")
    (kind, body), = f.items()
    return kind, body


def _speed(node: Field, robot: str, drive) -> float:
    speed = node.number("positive")
    if speed > drive.max_linear + 1e-9:
        node.fail(f"must be at most {robot}'s top speed {drive.max_linear:g} m/s, got {speed:g}")
    return speed
