"""The scenario as typed, frozen structures: what `load_scenario` returns.

Code works in SI units and radians; the file format takes degrees where a person writes
angles (`yaw_deg`, `angle_deg`, `rate_deg_s`, `max_heading_error_deg`) and the loader
converts them. The file format, field by field, is in docs/scenarios.md; the metric
names and their meanings live here (RUN_METRICS, SWEEP_METRICS) and nowhere else.
"""

from __future__ import annotations

import math
import operator
import re
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, ClassVar, Literal
from collections.abc import Mapping

# --- defaults, each with its source ------------------------------------------------------
DEFAULT_SEEDS = 1
DEFAULT_DURATION_LIMIT = 600.0  # s of simulated time; a run that reaches it stops there
DEFAULT_METHOD = "dead_reckoning"
# Paper 001 sec. 4.2: a localization is a success within 0.05 m and 0.5 degree of the truth.
PAPER001_MAX_POSITION_ERROR = 0.05
PAPER001_MAX_HEADING_ERROR = math.radians(0.5)
# ROS amcl's initial_cov_xx / initial_cov_yy (0.5 m)^2 and initial_cov_aa (pi/12)^2,
# written here as standard deviations (x [m], y [m], yaw [rad]).
DEFAULT_INITIAL_STD = (0.5, 0.5, math.pi / 12)


# --- bounds: every value that sizes memory or time, and every number, has one -------------
# (docs/scenarios.md, "Bounds"). The loader refuses a value past its bound naming the field.
MAX_SEEDS = 10_000  # runs per start location (paper 001's Table 3: 10)
ENGINES = ("local", "ray")  # what runs a sweep's runs (harness.scenario.sweep.open_engine)
MAX_START_LOCATIONS = 1_000  # named starts (Table 3: 20)
MAX_COMPARED_STACKS = 10  # compare entries (Table 3: 3)
MAX_RUNS = 100_000  # start locations x seeds x compared stacks of one sweep (Table 3: 600; ~10 s each)
MAX_DURATION = 3_600.0  # s of simulated time: duration_limit, a wait, an event (the shipped: at most 200)
MAX_COORDINATE = 1_000.0  # m, |x| and |y| of a pose, region, goto (no world is larger: twin.world_spec)
MAX_DISTANCE = 10_000.0  # m: a drive step, after_distance, a success radius, a start deviation
MAX_ANGLE_DEG = 3_600.0  # deg, |value| of any angle (ten turns)
MAX_NUMBER = 1.0e6  # |value| of any other number (thresholds, event parameters)


class ScenarioError(ValueError):
    """A scenario file that cannot be used. The message reads
    `FILE:LINE: field 'PATH': what is wrong, and what is allowed`; the parts are kept as
    attributes too (`path`, `line`, `field`; any of them may be None)."""

    def __init__(self, message: str, *, path: str | None = None, line: int | None = None,
                 field: str | None = None):
        super().__init__(message)
        self.path, self.line, self.field = path, line, field


def located_error(path: str, line: int | None, field_path: str | None, message: str) -> ScenarioError:
    """A ScenarioError in the standard form."""
    where = f"{path}:{line}" if line else str(path)
    text = f"{where}: field '{field_path}': {message}" if field_path else f"{where}: {message}"
    return ScenarioError(text, path=str(path), line=line, field=field_path)


# --- metrics -------------------------------------------------------------------------------
@dataclass(frozen=True)
class Metric:
    name: str
    unit: str  # "" for counts, flags and ratios
    meaning: str
    bounds: tuple[float, float] | None = None  # the values the metric can take, when limited


def _metrics(*items: Metric) -> dict[str, Metric]:
    return {m.name: m for m in items}


# Counting as paper 001 counts (docs/scenarios.md, "Definitions"): an iteration is one
# filter update; "converged" means a single cluster from some iteration to the end.
RUN_METRICS: dict[str, Metric] = _metrics(
    Metric("final_position_error", "m", "distance in the floor plane between the last estimate and the truth at its stamp"),
    Metric("final_heading_error", "deg", "absolute heading difference (wrapped) between the last estimate and the truth"),
    Metric("converged", "", "1 if the estimate is a single cluster from some iteration to the end of the run, else 0", (0, 1)),
    Metric("convergence_distance", "m", "true distance travelled from the start to the convergence iteration"),
    Metric("convergence_iterations", "", "number of iterations (filter updates) up to and including the convergence iteration"),
    Metric("max_error_after_convergence", "m", "largest position error from the convergence iteration to the end"),
    Metric("mean_x_error_after_convergence", "m", "mean absolute x error (map frame) from the convergence iteration to the end"),
    Metric("mean_y_error_after_convergence", "m", "mean absolute y error (map frame) from the convergence iteration to the end"),
    Metric("mean_heading_error_after_convergence", "deg", "mean heading error from the convergence iteration to the end"),
    Metric("max_heading_error_after_convergence", "deg", "largest heading error from the convergence iteration to the end"),
    Metric("final_best_probability", "", "probability of the best state at the last iteration (grid methods: "
           "PoseEstimate.best_probability; missing for methods that do not report it)", (0, 1)),
    Metric("max_position_error_after_first_metre", "m", "largest position error over the iterations after the first "
           "metre of true path (tracking: the start-up transient excluded)"),
    Metric("max_heading_error_after_first_metre", "deg", "largest heading error over the iterations after the first "
           "metre of true path"),
    Metric("wrong_door", "", "1 if the run converged with its final position error within a quarter door spacing of a "
           "whole number (>= 1) of door spacings (a corridor of evenly spaced doors), else 0", (0, 1)),
    Metric("wrong_floor", "", "1 if the last estimate names another floor than the robot is on (a method without a floor "
           "estimate is taken to be on the floor of the map it was given), else 0", (0, 1)),
    Metric("recovered_after_kidnap_distance", "m", "true distance travelled after the last kidnap until the estimate is within "
           "the success criterion and stays so to the end (inf if it never does)"),
    Metric("wrong_jumps", "", "iterations at which the estimate, tracking within 0.5 m of the truth, jumped more than "
           "1 m to a pose more than 1 m from the truth (e.g. re-seeded at a plate that moved after mapping)"),
    Metric("mean_update_time_ratio", "", "mean over the updates of each update's CPU time divided by reference "
                                         "work timed next to it (ray casting on the run's map, median of the last 9 "
                                         "timings, at most a tenth of the updates' time beyond a run after each of "
                                         "the first 5 updates; harness/timing.py)"),
    Metric("median_update_time_ratio", "", "median over the updates of the same ratio"),
    Metric("p90_update_time_ratio", "", "90th percentile over the updates of the same ratio: the spread a timing "
                                        "gate allows for"),
    Metric("twin_step_time_ratio", "", "CPU time the twin spent stepping (physics, sensors, captures) per simulated "
           "second, in reference work timed between its steps (ray casting on a fixed map, mean CPU time of the "
           "last 9 runs, at most 2 % of the stepping's; harness/timing.py); live runs only"),
    Metric("twin_real_time_factor_normalised", "", "the twin's real-time factor on the nominal machine: "
           "1 / (twin_step_time_ratio x 5.2 ms, the reference work's CPU time there; docs/timing.md); "
           "live runs only"),
    Metric("distance_travelled", "m", "length of the true path driven (a kidnap's jump not counted)"),
    Metric("collisions", "", "times the robot came into contact with a wall or obstacle (its bumper; /events kind contact)"),
    Metric("iterations", "", "number of iterations (filter updates) in the run"),
    Metric("success", "", "1 if the run converged and its final estimate is within the success criterion (right floor), else 0",
           (0, 1)),
)
SWEEP_METRICS: dict[str, Metric] = _metrics(
    Metric("success_rate", "", "successful runs / all runs (crashed runs count as failures), a fraction", (0, 1)),
    Metric("mean_convergence_distance", "m", "mean convergence_distance over the converged runs"),
    Metric("mean_iterations", "", "mean convergence_iterations over the converged runs"),
    Metric("min_iterations", "", "smallest convergence_iterations over the converged runs"),
    Metric("max_iterations", "", "largest convergence_iterations over the converged runs"),
    Metric("wrong_door_rate", "", "converged runs with wrong_door = 1 / converged runs (paper 001: AMCL converges at "
           "the wrong door), a fraction", (0, 1)),
    Metric("recovery_rate", "", "runs with a kidnap whose estimate came back within the success criterion and stayed "
           "(finite recovered_after_kidnap_distance) / all runs (crashed runs count as failures), a fraction", (0, 1)),
    Metric("mean_recovery_distance", "m", "mean recovered_after_kidnap_distance over the runs that recovered"),
    Metric("wrong_jump_rate", "", "runs with wrong_jumps >= 1 / all runs (crashed runs count as such runs: a crash "
           "is no evidence of safety), a fraction", (0, 1)),
    Metric("total_wrong_jumps", "", "sum of wrong_jumps over the finished runs"),
    Metric("crashed_runs", "", "number of runs that raised an error instead of finishing"),
    Metric("update_time_ratio", "", "median over the finished runs of each run's median_update_time_ratio: the "
           "stack's update cost in reference work timed at the same moments (harness/timing.py)"),
)

# Which way a metric gets better, for the regression gates against a baseline
# (harness/scenario/gates.py, docs/sweeps.md). A metric not listed has no better direction
# (distance_travelled, iterations, final_best_probability) and is not gated; an expectation
# on a metric in the scenario states the direction with its operator, and that wins.
BETTER: dict[str, Literal["lower", "higher"]] = {
    **dict.fromkeys(("converged", "success", "success_rate", "recovery_rate", "twin_real_time_factor_normalised"),
                    "higher"),
    **dict.fromkeys((
        "final_position_error", "final_heading_error", "convergence_distance", "convergence_iterations",
        "max_error_after_convergence", "mean_x_error_after_convergence", "mean_y_error_after_convergence",
        "mean_heading_error_after_convergence", "max_heading_error_after_convergence",
        "max_position_error_after_first_metre", "max_heading_error_after_first_metre", "wrong_door", "wrong_floor",
        "recovered_after_kidnap_distance", "wrong_jumps", "mean_update_time_ratio", "median_update_time_ratio",
        "p90_update_time_ratio", "twin_step_time_ratio", "collisions",
        "mean_convergence_distance", "mean_iterations", "min_iterations", "max_iterations", "wrong_door_rate",
        "mean_recovery_distance", "wrong_jump_rate", "total_wrong_jumps", "crashed_runs", "update_time_ratio"),
        "lower"),
}

OPERATORS: dict[str, Any] = {"<=": operator.le, ">=": operator.ge, "<": operator.lt, ">": operator.gt,
                             "==": operator.eq}


# --- world, robot, stack ---------------------------------------------------------------------
_FIELD_IN_MESSAGE = re.compile(r"field '([^']+)': (.*)$", re.DOTALL)


@dataclass(frozen=True)
class WorldRef:
    """A preset or a map (with overrides merged in) or an inline world spec, and the start
    floor. `source`, `line` and `lines` (field path -> line in the scenario file) only serve
    error messages."""

    preset: str | None = None
    overrides: dict = field(default_factory=dict)
    spec: dict | None = None
    map: str | None = None  # a nav2 map YAML (path resolved against the scenario's directory)
    floor: int | None = None  # the floor the robot starts on; None: the world's lowest
    source: str = field(default="<scenario>", compare=False)
    line: int = field(default=0, compare=False)
    lines: Mapping[str, int] = field(default_factory=dict, compare=False, repr=False)

    def build(self):
        """The validated twin.world_spec.WorldSpec; an impossible world is a ScenarioError
        pointing at the line of the offending override / spec field."""
        from twin.presets import map_world, preset
        from twin.world_spec import WorldSpecError, world_spec_from_dict

        base = "world.overrides" if self.spec is None else "world.spec"
        try:
            if self.spec is not None:
                world = world_spec_from_dict(self.spec, source=base)
            elif self.map is not None:
                world = map_world(self.map, self.overrides or None)
            elif self.preset is not None:
                world = preset(self.preset, self.overrides or None)
            else:
                raise located_error(self.source, self.line, "world", "give a preset or an inline spec")
        except WorldSpecError as err:
            text = re.sub(r"^(world\.spec|(preset|map) \S+ with overrides): ", "", str(err))
            match = _FIELD_IN_MESSAGE.match(text)
            if match is None:  # not about one field (e.g. "give exactly one of corridor / outline")
                raise located_error(self.source, self.lines.get(base, self.line), base, text) from None
            path = f"{base}.{match.group(1)}"
            if self.map is not None and match.group(1) == "map.file" and "world.overrides.map" not in self.lines:
                path = "world.map"  # the map file itself (named by world.map) is the problem
            line = line_of(self.lines, path) or self.lines.get(base, self.line)
            raise located_error(self.source, line, path, match.group(2)) from None
        if self.floor is not None and self.floor not in world.floors:
            raise located_error(self.source, self.lines.get("world.floor", self.line), "world.floor",
                                f"floor {self.floor} is not in the world; its floors are {list(world.floors)}")
        return world


@dataclass(frozen=True)
class RobotRef:
    name: str  # a shipped robot (twin.robots.SHIPPED), or the name in the profile file
    lidar: dict = field(default_factory=dict)  # twin.robots.with_lidar overrides
    calibration: dict = field(default_factory=dict)  # twin.odometry.Calibration fields
    camera: bool = False  # stream camera images to the stack
    camera_band: tuple[float, float] | None = None  # twin.robots.with_camera_band: the rows rendered; None: all
    camera_columns: tuple[float, float] | None = None  # ... and the columns of them; None: all
    urdf: Path | None = None  # the robot's URDF (or .xacro) and profile file; None: the shipped pair of `name`
    profile: Path | None = None
    package_path: tuple[Path, ...] = ()  # where package:// URIs are looked for first (twin.urdf_source)
    # the base profile as the loader read it, with the files it read it from: taken instead of
    # reading them again (every run of a sweep, `twin run`) while the fields name those files
    loaded: tuple | None = field(default=None, compare=False, repr=False)

    def base_profile(self):
        """The twin.robots.RobotProfile of the robot's files, before the overrides."""
        from twin.robot_files import load_robot
        from twin.robots import RobotProfileError

        files = self.files()
        if self.loaded is not None and self.loaded[0] == files:
            return self.loaded[1]
        urdf, profile, package_path = files
        try:
            return load_robot(profile, urdf, package_path)
        except RobotProfileError as err:
            raise ScenarioError(str(err), path=str(profile), field="robot") from None

    def files(self) -> tuple:
        """(urdf, profile file, package_path) the robot is read from."""
        from twin.robots import shipped_files

        urdf, profile = (self.urdf, self.profile) if self.profile is not None else shipped_files(self.name)
        return urdf, profile, self.package_path

    def build(self):
        """(twin.robots.RobotProfile with the lidar overrides applied, twin.odometry.Calibration)."""
        from twin.odometry import Calibration
        from twin.robots import RobotProfileError, with_camera_band, with_lidar

        profile = self.base_profile()
        try:
            if self.lidar:
                profile = with_lidar(profile, **self.lidar)
            if self.camera_band is not None or self.camera_columns is not None:
                profile = with_camera_band(profile, *(self.camera_band or (0.0, 1.0)),
                                           columns=self.camera_columns or (0.0, 1.0))
            return profile, Calibration(**self.calibration)
        except (RobotProfileError, TypeError) as err:
            raise ScenarioError(f"robot: {err}", field="robot") from None


@dataclass(frozen=True)
class StackRef:
    method: str = DEFAULT_METHOD
    params: dict = field(default_factory=dict)  # free-form; the method validates them
    map: str | None = None  # a nav2 map YAML (path resolved); None: the map exported from the world
    scan_topic: str = "/scan"  # the robot's lidar the stack localizes on (one of its lidars' topics)
    camera_topic: str = "/camera"  # the robot's camera whose images the stack reads (one of its cameras' namespaces)


# --- start -------------------------------------------------------------------------------------
@dataclass(frozen=True)
class NamedPose:
    name: str
    x: float
    y: float
    yaw: float = 0.0  # radians (files: yaw_deg)
    floor: int | None = None  # None: world.floor, else the world's lowest


@dataclass(frozen=True)
class Region:
    """Where a random start is drawn from (uniformly), per seed."""

    x_min: float
    x_max: float
    y_min: float
    y_max: float
    yaw: tuple[float, float] | None = None  # [a, b] radians; None: any heading (files: yaw_deg: any)
    floor: int | None = None


@dataclass(frozen=True)
class StartSpec:
    kind: Literal["pose", "named", "random"]
    poses: tuple[NamedPose, ...] = ()  # "pose": one pose named "start"; "named": all of them
    region: Region | None = None  # "random" only
    initial_pose_known: bool = False  # False: global localization
    # standard deviations (x [m], y [m], yaw [rad]) given to the stack with the start pose
    # when initial_pose_known (files: initial_covariance: [sx, sy, syaw_deg])
    initial_covariance: tuple[float, float, float] = DEFAULT_INITIAL_STD


# --- script --------------------------------------------------------------------------------------
@dataclass(frozen=True)
class DriveStep:
    kind: ClassVar[str] = "drive"
    distance: float  # m of true path, straight ahead
    speed: float  # m/s


@dataclass(frozen=True)
class RotateStep:
    kind: ClassVar[str] = "rotate"
    angle: float  # rad, + counter-clockwise (files: angle_deg)
    rate: float  # rad/s, > 0 (files: rate_deg_s)


@dataclass(frozen=True)
class GotoStep:
    kind: ClassVar[str] = "goto"
    x: float
    y: float
    speed: float
    yaw: float | None = None  # final heading, rad (files: yaw_deg); None: as it arrives


@dataclass(frozen=True)
class WaitStep:
    kind: ClassVar[str] = "wait"
    duration: float  # s


@dataclass(frozen=True)
class StrategyStep:
    """An autonomous behaviour (added by later issues), validated by the strategy itself."""

    kind: ClassVar[str] = "strategy"
    name: str
    params: dict = field(default_factory=dict)


Step = DriveStep | RotateStep | GotoStep | WaitStep | StrategyStep
STEP_KINDS: dict[str, type] = {c.kind: c for c in (DriveStep, RotateStep, GotoStep, WaitStep, StrategyStep)}


# --- events: harness/scenario/events.py ---------------------------------------------------------
from harness.scenario.events import (EVENT_KINDS, CameraOff, Event, Kidnap, LidarDropout,  # noqa: E402,F401
                                     LidarNoiseBurst, OdometrySlip, Trigger)


# --- expectations and success ----------------------------------------------------------------------
@dataclass(frozen=True)
class StackComparison:
    """compare_expect: the sweep metric of the compared stack `of` against `times` x the same
    metric of the stack `other` (e.g. Text-MCL's update_time_ratio < AMCL 500's)."""

    metric: str
    of: str
    op: Literal["<=", ">=", "<", ">"]
    other: str
    times: float = 1.0
    source: str = ""
    line: int = 0


@dataclass(frozen=True)
class Expectation:
    metric: str
    op: Literal["<=", ">=", "<", ">", "=="]
    value: float
    unit: str = ""
    source: str = ""  # where the threshold comes from: "paper 001 Table 3", "goal", ...
    line: int = 0  # in the scenario file

    def holds(self, measured: float | None) -> bool:
        """Whether a measured value meets the expectation (a missing or NaN value never does)."""
        if measured is None or (isinstance(measured, float) and math.isnan(measured)):
            return False
        return bool(OPERATORS[self.op](measured, self.value))

    def __str__(self) -> str:
        unit = f" {self.unit}" if self.unit else ""
        return f"{self.metric} {self.op} {self.value:g}{unit} ({self.source})"


@dataclass(frozen=True)
class RunPassRate:
    """In a sweep, the fraction of runs that may fail expect.run and still pass the sweep."""

    value: float  # [0, 1]
    source: str


@dataclass(frozen=True)
class Expectations:
    run: tuple[Expectation, ...] = ()
    sweep: tuple[Expectation, ...] = ()
    min_run_pass_rate: RunPassRate | None = None  # None: in a sweep, every run must pass expect.run

    @property
    def empty(self) -> bool:
        return not self.run and not self.sweep


@dataclass(frozen=True)
class SuccessCriterion:
    max_position_error: float = PAPER001_MAX_POSITION_ERROR  # m
    max_heading_error: float = PAPER001_MAX_HEADING_ERROR  # rad (files: max_heading_error_deg)


# --- compared stacks -----------------------------------------------------------------------------------
@dataclass(frozen=True)
class Variant:
    """One row of a comparison (`compare:`): a stack, and the script and expectations it
    runs with when they differ from the scenario's. Everything else (world, robot, starts,
    seeds, events, success criterion) is shared, so the rows are measured alike."""

    label: str
    stack: StackRef
    script: tuple | None = None  # None: the scenario's script
    expect: Expectations | None = None  # None: the scenario's expectations
    field_path: str = ""  # 'compare[i]', for error messages


# --- the scenario ------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Scenario:
    name: str
    path: Path
    description: str
    world: WorldRef
    robot: RobotRef
    stack: StackRef
    start: StartSpec
    script: tuple[Step, ...]
    events: tuple[Event, ...] = ()
    seeds: int = DEFAULT_SEEDS
    expect: Expectations = Expectations()
    success: SuccessCriterion = SuccessCriterion()
    duration_limit: float = DEFAULT_DURATION_LIMIT
    tags: tuple[str, ...] = ()  # free labels; "long" keeps a scenario out of the default suite
    allow_contact: bool = False  # True: touching a wall or obstacle does not fail the run
    variants: tuple[Variant, ...] = ()  # compare: several stacks on the same runs
    across: tuple[StackComparison, ...] = ()  # compare_expect: one compared stack's sweep metric against another's
    people: tuple = ()  # twin.people.Walker: who walks the floor (harness/scenario/people.py)
    label: str = ""  # the variant this scenario is, once expanded (see `expand`)
    changes: tuple = ()  # harness/scenario/changes.py: what changed in the world after mapping
    lines: Mapping[str, int] = field(default_factory=dict, compare=False, repr=False)

    def expand(self) -> list[Scenario]:
        """One scenario per compared stack (or just this one): what a run or a sweep runs."""
        if not self.variants:
            return [self]
        return [replace(self, stack=v.stack, script=v.script if v.script is not None else self.script,
                        expect=v.expect if v.expect is not None else self.expect, variants=(), label=v.label)
                for v in self.variants]

    def asserts_twin_timing(self) -> bool:
        """Whether an expectation of each run reads the twin's timing (twin_*): such runs step
        the twin, never replay a recorded drive (twin/tape.py; a replay steps nothing)."""
        return any(e.metric.startswith("twin_") for e in self.expect.run)

    def variant(self, label: str) -> Scenario:
        """The expanded scenario of one compared stack, by its label."""
        for s in self.expand():
            if s.label == label:
                return s
        labels = ", ".join(v.label for v in self.variants) or "(none: the scenario has no compare field)"
        raise self.error("compare", f"no compared stack labelled {label!r}; labels: {labels}")

    def line_of(self, field_path: str) -> int | None:
        """The line of a field (e.g. 'script[2].drive.speed') in the file, or of the
        nearest enclosing field that has one."""
        return line_of(self.lines, field_path)

    def error(self, field_path: str, message: str) -> ScenarioError:
        """A ScenarioError naming this file, the field's line and the field."""
        return located_error(str(self.path), self.line_of(field_path), field_path, message)


def line_of(lines: Mapping[str, int], field_path: str) -> int | None:
    path = field_path
    while path:
        if path in lines:
            return lines[path]
        cut = max(path.rfind("."), path.rfind("["))
        path = path[:cut] if cut > 0 else ""
    return None
