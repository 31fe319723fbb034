"""The `twin` command line.

    twin run SCENARIO|--example NAME [--seed N] [--start NAME] [--record DIR|FILE.mcap] [--report FILE.png] [--no-timing] [--json]
    twin sweep SCENARIO|--example NAME [--seeds N] [--jobs J] [--engine local|ray [--address ADDR]] [--json]
                        [--baseline OLD.json [--alpha A] [--margin M] [--timing-margin T]]
                        [--progress auto|bar|log|none] [--progress-every S]
    twin scenarios list | twin scenarios copy DIR   (the shipped scenarios, harness/shipped.py)
    twin layout foxglove [PATH|-]   (the Foxglove layout for traces, docs/traces.md "Foxglove")
    twin replay BAG [--map map.yaml] [--method M] [--params JSON|nav2.yaml] [--start initialpose|truth|global]
                [--scan-topic T --odom-topic T --truth-topic T --truth-tf PARENT:CHILD --base-frame F ...]
                [--rate R] [--progress] [--no-timing] [--record DIR|OUT.mcap] [--report FILE.png] [--tum DIR]
                [--max-time-diff S] [--align] [--rpe-delta M] [--rpe-delta-tol F] [--bounds M,DEG] [--json]
    twin map-text PRESET|--spec FILE|--map FILE [--floors 4,5] [--floor N] [--start X,Y,YAW_DEG] --out DIR|FILE.yaml
    twin map-text --merge A.yaml B.yaml ... --out FILE.yaml
    twin recognize PRESET [--seeds N] [--first-seed K] [--floor N]
    twin demo [--out demo.png] [--seed N] [--camera] [--lidar-range 8]
    twin world list
    twin world export PRESET [--floor N] [--floors 4,5,6] [--resolution R]
                             [--laser-height H] --out DIR
    twin world export --spec FILE.yaml ... (a world spec file instead of a preset)
    twin world export --map map.yaml ...   (a map world: its own map back)
    twin --version

Exit codes: 0 success, 1 a check failed (or a regression against --baseline), 2 bad input (the
message names the file/field).
"""

from __future__ import annotations

import argparse
import contextlib
import json
import math
import os
import signal
import sys
from importlib import metadata
from pathlib import Path

from twin.map_export import DEFAULT_LASER_HEIGHT, DEFAULT_RESOLUTION, EXPORT_FILES, export_map
from twin.presets import PRESETS, map_world, preset
from twin.world_spec import WorldSpecError, load_world_spec
from stack.localizer import StackConfigError
from harness.scenario.gates import DEFAULT_ALPHA, DEFAULT_MARGIN, DEFAULT_TIMING_MARGIN, BaselineError
from harness.scenario.model import ScenarioError
from harness import shipped
from harness.scenario.progress import DEFAULT_EVERY, MODES
from harness.scenario.model import ENGINES  # not through the sweep module: it imports the live runner
from harness.threads import limit_threads

EXIT_OK, EXIT_FAILED, EXIT_BAD_INPUT, EXIT_INTERRUPTED = 0, 1, 2, 130


class BadInput(Exception):
    """Input that the user can fix; printed without a traceback, exit code 2."""


NO_TIMING_HELP = ("do not time reference work beside the updates and the twin's steps (harness/timing.py): faster, "
                  "but the update time ratios and twin speed metrics are not measured and an expectation on one "
                  "fails saying so")

def _floors(text: str) -> list[int]:
    try:
        floors = [int(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected floor numbers like 4,5,6, got {text!r}") from None
    if not floors:
        raise argparse.ArgumentTypeError("expected at least one floor number")
    return floors


def _start(text: str) -> tuple[float, float, float]:
    try:
        x, y, yaw = (float(v) for v in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected X,Y,YAW_DEG like 1.0,5.9,0, got {text!r}") from None
    if not all(math.isfinite(v) for v in (x, y, yaw)):
        raise argparse.ArgumentTypeError(f"expected finite numbers, got {text!r}")
    return x, y, math.radians(yaw)


def _world(args, command: str):
    """The world named on the command line: a preset (with --floors), --spec FILE or --map FILE."""
    given = [k for k, v in (("a preset", args.preset), ("--spec", args.spec), ("--map", getattr(args, "map", None)))
             if v is not None]
    if len(given) != 1:
        raise BadInput(f"{command}: give one of a preset name, --spec FILE" + (", --map FILE" if hasattr(args, "map") else "")
                       + (f"; got {' and '.join(given)}" if given else ""))
    if args.floors and args.preset is None:
        raise BadInput(f"{command}: --floors builds a preset with those floors; a spec or map file names its own")
    if args.spec is not None:
        return load_world_spec(args.spec)
    if getattr(args, "map", None) is not None:
        return map_world(str(args.map))
    return preset(args.preset, {"floors": args.floors} if args.floors else None)


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="twin", description="Hardware twin for mobile-robot localization tests.")
    parser.add_argument("--version", action="version", version=f"%(prog)s {_version()}")
    sub = parser.add_subparsers(dest="command", required=True)
    _add_twin_commands(sub)
    _add_scenario_commands(sub)
    _add_experiment_commands(sub)
    return parser


def _version() -> str:
    try:
        return metadata.version("loc-twin")
    except metadata.PackageNotFoundError:
        return "(not installed: no loc-twin metadata)"


def _scenario_arguments(parser) -> None:
    parser.add_argument("scenario", type=Path, nargs="?", help="a scenario file")
    parser.add_argument("--example", metavar="NAME", help="a shipped scenario instead (`twin scenarios list`)")


def _scenario_file(args) -> Path:
    if (args.scenario is None) == (args.example is None):
        raise BadInput(f"{args.command}: give a scenario file or --example NAME"
                       + (", not both" if args.scenario is not None else ""))
    if args.example is not None:
        return shipped.scenario_file(args.example)
    return args.scenario


def _add_twin_commands(sub) -> None:
    demo = sub.add_parser("demo", help="drive the Kobuki down paper 001's corridor and draw demo.png")
    demo.add_argument("--out", type=Path, default=Path("demo.png"), help="PNG to write (default demo.png)")
    demo.add_argument("--seed", type=int, default=0)
    demo.add_argument("--camera", action="store_true", help="also render the camera at its frame rate")
    demo.add_argument("--lidar-range", type=float, help="RPLIDAR maximum range [m] (default 12; paper 001 used 8)")

    world = sub.add_parser("world", help="world presets and map export")
    world_sub = world.add_subparsers(dest="world_command", required=True)
    world_sub.add_parser("list", help="list the world presets")
    export = world_sub.add_parser("export", help="write map.yaml + map.pgm (nav2 format) and landmarks.yaml")
    export.add_argument("preset", nargs="?", help=f"one of: {', '.join(sorted(PRESETS))}")
    export.add_argument("--spec", type=Path, help="a world spec YAML file instead of a preset")
    export.add_argument("--map", type=Path, metavar="map.yaml",
                        help="a nav2 map YAML as the world: writes that map back (its own resolution) and no landmarks")
    export.add_argument("--floor", type=int, help="the floor whose map to write (default: the lowest)")
    export.add_argument("--floors", type=_floors, help="build the preset with these floors, e.g. 4,5,6")
    export.add_argument("--resolution", type=float, default=DEFAULT_RESOLUTION, help="m per cell (default 0.05)")
    export.add_argument("--laser-height", type=float, default=DEFAULT_LASER_HEIGHT,
                        help="height of the slice through the world [m] (default: the Kobuki's lidar, 0.25)")
    export.add_argument("--out", type=Path, required=True, help="directory to write into")


def _add_scenario_commands(sub) -> None:
    run = sub.add_parser("run", help="run a scenario once and check its expectations")
    _scenario_arguments(run)
    run.add_argument("--seed", type=int, default=0)
    run.add_argument("--start", help="the named start location to use (default: the first)")
    run.add_argument("--record", type=Path, metavar="DIR|FILE.mcap",
                     help="write a trace: a rosbag2 bag directory DIR (metadata.yaml + MCAP), or one FILE.mcap "
                     "(docs/traces.md)")
    run.add_argument("--report", type=Path, metavar="FILE.png", help="write the report picture")
    run.add_argument("--variant", metavar="LABEL", help="in a scenario that compares stacks: run only this one")
    run.add_argument("--no-timing", action="store_true", help=NO_TIMING_HELP)
    run.add_argument("--json", action="store_true", help="print one JSON object (schema loc_twin.run/1, "
                     "docs/json.md) and nothing else on stdout")

    sweep = sub.add_parser("sweep", help="run a scenario over every start location x seed in parallel")
    _scenario_arguments(sweep)
    sweep.add_argument("--seeds", type=int, help="how many seeds (default: the scenario's 'seeds')")
    sweep.add_argument("--jobs", type=int, default=2, help="parallel processes (default 2); with --engine ray and "
                       "no --address, the local Ray instance's CPUs")
    sweep.add_argument("--engine", choices=ENGINES, default="local",
                       help="what runs the runs: local, this machine's process pool (default); ray, Ray tasks "
                            "(the extra: pip install -e '.[ray]'; docs/ray.md)")
    sweep.add_argument("--address", metavar="ADDR", help="with --engine ray: the cluster to use (host:port, or auto: "
                       "the one this machine joined with `ray start`); default: a local Ray instance")
    sweep.add_argument("--variant", metavar="LABEL", help="in a scenario that compares stacks: sweep only this one")
    sweep.add_argument("--json", action="store_true", help="print one JSON object (schema loc_twin.sweep/1, "
                       "docs/sweeps.md) and nothing else on stdout; progress goes to stderr")
    sweep.add_argument("--baseline", type=Path, metavar="OLD.json",
                       help="compare every stack with this earlier `twin sweep --json`; a regression is exit 1")
    sweep.add_argument("--alpha", type=float, default=DEFAULT_ALPHA,
                       help=f"significance level of the gates' tests (default {DEFAULT_ALPHA})")
    sweep.add_argument("--margin", type=float, default=DEFAULT_MARGIN,
                       help=f"smallest worsening a regression needs: a rate's absolute drop, Cliff's delta of a "
                            f"per-run metric (default {DEFAULT_MARGIN})")
    sweep.add_argument("--timing-margin", type=float, default=DEFAULT_TIMING_MARGIN,
                       help=f"smallest relative worsening of a timing ratio's median (default {DEFAULT_TIMING_MARGIN})")
    sweep.add_argument("--progress", choices=MODES, default="auto",
                       help="stderr progress: a live bar on a terminal, a line every few seconds otherwise (auto)")
    sweep.add_argument("--progress-every", type=float, default=DEFAULT_EVERY, metavar="S",
                       help=f"seconds between two progress lines in a log (default {DEFAULT_EVERY:g})")

    listing = sub.add_parser("scenarios", help="the scenario files shipped with loc-twin")
    shipped_sub = listing.add_subparsers(dest="scenarios_command", required=True)
    shipped_sub.add_parser("list", help="list the shipped scenarios (run one with `twin run --example NAME`)")
    copy = shipped_sub.add_parser("copy", help="copy them, with their params/, maps/ and robots/, into a folder")
    copy.add_argument("dest", type=Path, metavar="DIR", help="a new or empty folder")

    layout = sub.add_parser("layout", help="the Foxglove layout for a run's trace (docs/traces.md)")
    layout_sub = layout.add_subparsers(dest="layout_command", required=True)
    foxglove = layout_sub.add_parser("foxglove", help="write the Foxglove layout (import it in Foxglove: Layouts > "
                                                      "Import from file); refuses to overwrite a file")
    foxglove.add_argument("path", type=Path, nargs="?", default=Path("foxglove_layout.json"), metavar="PATH",
                          help="file to write (default foxglove_layout.json; - prints it)")

    rep = sub.add_parser("replay", help="feed a recorded trace or a robot's ROS 2 bag through the stack")
    rep.add_argument("trace", type=Path, metavar="BAG",
                     help="a rosbag2 directory (MCAP or sqlite3 storage, split files), its metadata.yaml, "
                          "a .db3, or a single .mcap (a twin trace or a bag file)")
    rep.add_argument("--map", type=Path, metavar="map.yaml", help="nav2 map_server YAML (default: the bag's map topic)")
    rep.add_argument("--method", help="localization method (default: the recorded run's, else dead_reckoning)")
    rep.add_argument("--params", default=None, metavar="JSON|FILE.yaml",
                     help="method parameters as a JSON object, or a nav2 parameter file for AMCL (then the method "
                          "is amcl unless --method says otherwise) (default: the recorded run's with its method)")
    rep.add_argument("--seed", type=int, help="the stack's seed (default: the recorded run's, else 0)")
    rep.add_argument("--scan-topic", help="the LaserScan topic to localize on (default: the recorded run's "
                     "stack.scan_topic, else /scan, else the bag's only LaserScan topic)")
    rep.add_argument("--odom-topic", help="the bag's Odometry topic (default /odom, else its only Odometry topic, "
                     "else TF odom -> base frame)")
    rep.add_argument("--truth-topic", help="ground truth: a PoseStamped, Odometry or PoseWithCovarianceStamped "
                     "topic (default /ground_truth)")
    rep.add_argument("--truth-tf", metavar="PARENT:CHILD", help="ground truth from TF, e.g. map:base_link")
    rep.add_argument("--map-topic", help="the bag's OccupancyGrid topic (default /map, else its only one)")
    rep.add_argument("--initialpose-topic", help="the initial pose topic (default /initialpose)")
    rep.add_argument("--camera-topic", help="the camera whose images the stack reads, by its namespace (NS/image_raw"
                     "[/compressed], NS/camera_info; default: the recorded run's stack.camera_topic, else /camera)")
    rep.add_argument("--image-topic", help="the camera's Image or CompressedImage topic (default: the twin's names, "
                     "else the bag's only image topic)")
    rep.add_argument("--camera-info-topic", help="the camera's CameraInfo topic (default /camera/camera_info, else "
                     "the image topic's sibling camera_info)")
    rep.add_argument("--base-frame", help="the robot's base frame (default: the odometry's child_frame_id, else "
                     "base_footprint or base_link in TF)")
    rep.add_argument("--odom-frame", help="the odometry frame when odometry comes from TF (default: the base "
                     "frame's TF parent)")
    rep.add_argument("--json", action="store_true", help="print one JSON object and nothing else on stdout")
    _add_replay_options(rep)


def _add_replay_options(rep) -> None:
    """Start, pace, outputs and trajectory metrics of `twin replay` (docs/replay.md)."""
    from harness.replay import STARTS

    rep.add_argument("--start", choices=STARTS,
                     help="initialpose: the bag's /initialpose; truth: the first true pose; global: no start pose "
                          "(default: initialpose when the bag has one, else global)")
    rep.add_argument("--rate", type=float, metavar="R",
                     help="real-time factor: sleep to the bag's clock at R x (default: as fast as possible)")
    rep.add_argument("--progress", action="store_true",
                     help="a progress line on stderr (scans done / total, scans per second); on by default when "
                          "stderr is a terminal")
    rep.add_argument("--no-timing", action="store_true", help=NO_TIMING_HELP)
    rep.add_argument("--record", type=Path, metavar="DIR|OUT.mcap", help="write a trace of the replay (a bag "
                     "directory, or one .mcap file): the messages replayed plus the estimates")
    rep.add_argument("--report", type=Path, metavar="FILE.png",
                     help="write the report picture: trajectories on the map, error against time")
    rep.add_argument("--tum", type=Path, metavar="DIR",
                     help="write DIR/estimate.tum and DIR/truth.tum (TUM: timestamp x y z qx qy qz qw) for evo")
    rep.add_argument("--max-time-diff", type=float, default=0.01, metavar="S",
                     help="largest time difference of a matched estimate and true pose [s] (default 0.01, evo's)")
    rep.add_argument("--align", action="store_true", help="align the estimate to the truth first (Umeyama, "
                     "evo's -a); default: none, the estimate is in the map frame")
    rep.add_argument("--rpe-delta", type=float, default=1.0, metavar="M",
                     help="RPE: metres of true path between the two poses of a pair (default 1)")
    rep.add_argument("--rpe-delta-tol", type=float, default=0.1, metavar="F",
                     help="RPE: a pair's path may differ from --rpe-delta by F x delta (default 0.1, evo's --delta_tol)")
    rep.add_argument("--bounds", default="0.2,5", metavar="M,DEG",
                     help="the bounds of within_bounds_fraction and time_to_converge (default 0.2 m, 5 degrees)")


def _add_experiment_commands(sub) -> None:
    tmap = sub.add_parser("map-text", help="a text-mapping run (paper 001 sec. 3.3): read every doorplate")
    tmap.add_argument("preset", nargs="?", help="a world preset, e.g. paper001_corridor")
    tmap.add_argument("--spec", type=Path, help="a world spec YAML file instead of a preset")
    tmap.add_argument("--map", type=Path, metavar="map.yaml", help="a nav2 map YAML as the world (no plates: "
                      "nothing to read; give plates in a --spec with map.plates)")
    tmap.add_argument("--floors", type=_floors, help="build the preset with these floors, e.g. 4,5,6")
    tmap.add_argument("--floor", type=int, help="map only this floor (default: every floor, one run each)")
    tmap.add_argument("--start", type=_start, metavar="X,Y,YAW_DEG",
                      help="where each run starts (default: a corridor world's west end, x = 1 m on its centre line)")
    tmap.add_argument("--seed", type=int, default=0)
    tmap.add_argument("--merge", type=Path, nargs="+", metavar="FILE.yaml",
                      help="no run: merge these landmark files (e.g. one per floor) into --out")
    tmap.add_argument("--out", type=Path, required=True,
                      help="FILE.yaml, or a directory to write text_landmarks.yaml into")

    rec = sub.add_parser("recognize", help="paper 001 Table 1: read every doorplate from the strategy's capture poses")
    rec.add_argument("preset", help="a corridor world preset, e.g. paper001_corridor")
    rec.add_argument("--seeds", type=int, default=10, help="seeds (default 10, the slow test's gate)")
    rec.add_argument("--first-seed", type=int, default=0, help="the first seed (default 0)")
    rec.add_argument("--floor", type=int, help="the floor to read (default: the lowest)")


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    try:
        _limit_threads()
        if args.command == "demo":
            return _demo(args)
        if args.command == "run":
            return _run(args)
        if args.command == "sweep":
            return _sweep(args)
        if args.command == "replay":
            return _replay(args)
        if args.command == "map-text":
            return _map_text(args)
        if args.command == "recognize":
            return _recognize(args)
        if args.command == "scenarios":
            return _scenarios(args)
        if args.command == "layout":
            return _layout(args)
        if args.world_command == "list":
            for name in sorted(PRESETS):
                print(name)
            return EXIT_OK
        return _export(args)
    except (BadInput, WorldSpecError, ScenarioError, StackConfigError, BaselineError, shipped.ShippedScenarioError,
            *_loaded_errors()) as err:
        print(f"twin: error: {err}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:  # SIGINT, or SIGTERM while a trace is open: the trace was finished
        print("twin: interrupted" + (f"; the trace {args.record} is finished up to here"
                                      if getattr(args, "record", None) else ""), file=sys.stderr)
        return EXIT_INTERRUPTED


# bad-input errors of modules a replay never loads: an error can only be raised once its
# module is loaded, and importing them up front cost `twin replay` ~0.85 s of CPU (the
# operator loads the behaviours' text stack and scipy; the robots, the scenario loader)
_LAZY_ERRORS = (("twin.robots", "RobotProfileError"), ("harness.scenario.operator", "ScriptError"))


def _loaded_errors() -> tuple[type[Exception], ...]:
    """The _LAZY_ERRORS classes of the modules loaded so far."""
    return tuple(getattr(sys.modules[m], name) for m, name in _LAZY_ERRORS if m in sys.modules)


def _limit_threads() -> None:
    try:
        limit_threads()
    except ValueError as err:  # LOC_TWIN_THREADS is not a thread count
        raise BadInput(str(err)) from None


def _export(args) -> int:
    from harness.trace.outputs import OutputError, describe_os_error

    spec = _world(args, "world export")
    if args.floor is not None and args.floor not in spec.floors:
        raise BadInput(f"--floor {args.floor}: the world has floors {list(spec.floors)}")
    if spec.map is not None and args.resolution != DEFAULT_RESOLUTION:
        raise BadInput("--resolution: a map world's map is its own map file, at its own resolution; "
                       "leave --resolution out")
    if not (math.isfinite(args.resolution) and args.resolution > 0):
        raise BadInput(f"--resolution: must be a positive number, got {args.resolution}")
    if not 0 < args.laser_height < spec.wall_height:  # outside it the slice misses every wall
        raise BadInput(f"--laser-height: must be between 0 and the wall height {spec.wall_height} m, "
                       f"got {args.laser_height}")
    outputs = [("--out", args.out / name) for name in EXPORT_FILES]
    _refuse_inputs(outputs, [("the world spec", args.spec)] if args.spec is not None else []
                   + ([("the map", Path(spec.map.file))] if spec.map is not None else []))
    if args.out.exists() and not args.out.is_dir():
        raise BadInput(f"--out {args.out}: is a file; give a directory to write {', '.join(EXPORT_FILES)} into")
    try:
        args.out.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise BadInput(f"--out {args.out}: cannot create the directory: {describe_os_error(err)}") from None
    with contextlib.ExitStack() as claims:
        for option, path in outputs:
            claims.enter_context(_claim(option, path))
        try:
            result = export_map(spec, args.out, floor=args.floor, resolution=args.resolution,
                                laser_height=args.laser_height)
        except (OSError, OutputError) as err:
            reason = describe_os_error(err) if isinstance(err, OSError) else str(err)
            raise BadInput(f"--out {args.out}: cannot write the map: {reason}; "
                           f"files already there are unchanged") from None
    g = result.grid
    print(f"{spec.name}: {g.width} x {g.height} cells at {g.resolution} m -> {result.yaml_path.parent / 'map.yaml'}, "
          f"{result.landmarks_path}")
    return EXIT_OK


def _claim(option: str, path: Path):
    """This process's claim on an output file for the whole command (see
    harness.trace.outputs.claim_output): BadInput naming the option and the path when the
    file cannot be written there or another process is writing it."""
    from harness.trace.outputs import OutputError, claim_output

    try:
        return claim_output(path)
    except OutputError as err:
        raise BadInput(f"{option} {err}") from None


def _same_file(a: Path, b: Path) -> bool:
    if os.path.realpath(a) == os.path.realpath(b):
        return True
    try:
        return os.path.samefile(a, b)
    except OSError:  # one of them does not exist
        return False


def _refuse_inputs(outputs: list[tuple[str, Path]], inputs: list[tuple[str, Path]]) -> None:
    """BadInput when an output (or the .partial / .lock file beside it) is one of the
    command's inputs, or two outputs are the same file."""
    from harness.trace.outputs import lock_path, partial_path

    for option, out in outputs:
        for written in (out, partial_path(out), lock_path(out)):
            for what, path in inputs:
                if _same_file(written, path):
                    via = "" if written == out else f" (its temporary file {written})"
                    raise BadInput(f"{option} {out}: is {what} {path}{via}; refusing to overwrite an input")
    for i, (option, out) in enumerate(outputs):
        for other_option, other in outputs[:i]:
            if _same_file(out, other):
                raise BadInput(f"{option} {out}: is also {other_option} {other}; give them different files")


def _scenario_inputs(scenario, rows) -> list[tuple[str, Path]]:
    """The files a run reads: the scenario and the files its stacks' parameters name."""
    from harness.trace.param_files import FILE_PARAMS

    inputs = [("the scenario file", Path(scenario.path))]

    def walk(params):
        for key, value in params.items():
            if isinstance(value, dict):
                walk(value)
            elif key in FILE_PARAMS and isinstance(value, str) and value:
                inputs.append((f"the {key} file", Path(value)))

    for row in rows:
        walk(row.stack.params or {})
        if row.stack.map is not None:
            inputs.append(("the stack.map file", Path(row.stack.map)))
    return inputs


def _run(args) -> int:
    """Outputs are checked and claimed before the run starts (an input named as an output,
    an unwritable path or another writer of the same file is exit 2 at once), written as
    <name>.partial and renamed when complete; the table / JSON is printed before the report
    is written, so a report that fails (exit 2) loses no result."""
    from harness.scenario.report import format_run, report_path, run_document, write_report_png
    from harness.scenario.runner import run_scenario
    from harness.trace.outputs import OutputError

    from harness.scenario.loader import load_scenario

    scenario = load_scenario(_scenario_file(args))
    if args.variant is not None:
        rows = [scenario.variant(args.variant)]
    else:
        rows = scenario.expand()
    records = [(_per_row(args.record, row.label) if len(rows) > 1 else args.record) if args.record is not None
               else None for row in rows]
    report = report_path(args.report, scenario.name) if args.report is not None else None
    outputs = [("--record", r) for r in records if r is not None] + ([("--report", report)] if report else [])
    _refuse_inputs(outputs, _scenario_inputs(scenario, rows))
    from harness.scenario.sweep import check_stacks
    check_stacks(scenario, rows)  # every compared stack's method and parameters, before any run
    with contextlib.ExitStack() as claims:
        for option, path in outputs:
            claims.enter_context(_claim(option, path))
        results = []
        for row, record in zip(rows, records, strict=True):
            if results and results[-1].interrupted:
                break  # cut short: the rows not run are not run
            try:
                results.append(run_scenario(row, seed=args.seed, start=args.start, record=record,
                                            progress=not args.json, stop_on_signal=True, timing=not args.no_timing))
            except ValueError as err:  # e.g. an unknown --start name
                raise BadInput(str(err)) from None
            except OutputError as err:
                raise BadInput(f"--record {err}") from None
        if args.variant is None and len(results) == len(rows) and not any(r.interrupted for r in results):
            from harness.scenario.sweep import compare_runs
            compare_runs(scenario.across, results)  # compare_expect, on this one run of each stack
        if args.json:
            print(json.dumps(run_document(scenario.name, results), allow_nan=False), flush=True)
        else:
            print("\n\n".join(format_run(r) for r in results))
            for result, record in zip(results, records, strict=False):
                if record is not None:
                    print(f"wrote trace {record}" + (" (up to the interruption)" if result.interrupted else ""))
            sys.stdout.flush()
        if report is not None:
            try:
                write_report_png(results, report)
            except OutputError as err:
                raise BadInput(f"--report {err} (the run's results are printed above"
                               + (", its traces written)" if args.record is not None else ")")) from None
            if not args.json:
                print(f"wrote report {report}")
    cut = next((r.interrupted for r in results if r.interrupted), "")
    if cut:
        print(f"twin: run cut short by {cut}; the results above are of the run so far"
              + (f" ({len(results)} of {len(rows)} stacks)" if len(rows) > 1 else ""), file=sys.stderr)
        return _cut_short_exit(cut)
    return EXIT_OK if all(r.verdict for r in results) else EXIT_FAILED


def _cut_short_exit(signal_name: str) -> int:
    """The shell's convention, as a sweep's: 130 after SIGINT (EXIT_INTERRUPTED), 143 after SIGTERM."""
    return 128 + int(getattr(signal, signal_name))


def _scenarios(args) -> int:
    if args.scenarios_command == "list":
        for name in shipped.names():
            print(name)
        return EXIT_OK
    written = shipped.copy_to(args.dest)
    print(f"copied {len(written)} scenarios with their params/, maps/ and robots/ from {shipped.scenarios_dir()} "
          f"to {args.dest}; run one with: twin run {args.dest / 'NAME.yaml'}")
    return EXIT_OK


def _layout(args) -> int:
    from harness.trace.foxglove import foxglove_layout
    from harness.trace.outputs import describe_os_error

    text = foxglove_layout()
    if str(args.path) == "-":
        sys.stdout.write(text)
        return EXIT_OK
    try:
        with open(args.path, "x", encoding="utf-8") as f:
            try:
                f.write(text)
            except OSError:
                args.path.unlink(missing_ok=True)  # no half-written layout left behind
                raise
    except FileExistsError:
        if args.path.is_dir():
            raise BadInput(f"layout foxglove: {args.path} is a directory; give a file to write") from None
        raise BadInput(f"layout foxglove: {args.path} exists; refusing to overwrite it "
                       f"(remove it or give another PATH)") from None
    except OSError as err:
        raise BadInput(f"layout foxglove: cannot write {args.path}: {describe_os_error(err)}") from None
    print(f"wrote {args.path}: in Foxglove, open the trace's MCAP, then Layouts > Import from file")
    return EXIT_OK


def _per_row(path: Path, label: str) -> Path:
    """FILE.mcap -> FILE-<label>.mcap: one trace per compared stack."""
    slug = "".join(c if c.isalnum() else "_" for c in label).strip("_").lower()
    return path.with_name(f"{path.stem}-{slug}{path.suffix}")


def _sweep(args) -> int:
    from harness.scenario import gates
    from harness.scenario.model import MAX_RUNS, MAX_SEEDS
    from harness.scenario.progress import Progress
    from harness.scenario.ray_engine import RayEngineError
    from harness.scenario.sweep import comparison_json, format_comparison, open_engine, plan, run_comparison

    from harness.scenario.loader import load_scenario

    scenario = load_scenario(_scenario_file(args))
    if args.seeds is not None and not 1 <= args.seeds <= MAX_SEEDS:
        raise BadInput(f"--seeds: must be from 1 to {MAX_SEEDS} (MAX_SEEDS), got {args.seeds}")
    if args.seeds is not None:
        runs = len(scenario.expand()) * args.seeds * max(1, len(scenario.start.poses))
        if runs > MAX_RUNS:
            raise BadInput(f"--seeds {args.seeds}: {runs} runs; a sweep runs at most {MAX_RUNS} (MAX_RUNS)")
    if args.jobs < 1:
        raise BadInput(f"--jobs: must be at least 1, got {args.jobs}")
    if not 0 < args.alpha < 1:
        raise BadInput(f"--alpha: must be between 0 and 1, got {args.alpha}")
    for option, value in (("--margin", args.margin), ("--timing-margin", args.timing_margin)):
        if not (math.isfinite(value) and 0 <= value < 1):
            raise BadInput(f"{option}: must be from 0 to below 1, got {value}")
    if not (math.isfinite(args.progress_every) and args.progress_every > 0):
        raise BadInput(f"--progress-every: must be a positive number of seconds, got {args.progress_every}")
    rows = [scenario.variant(args.variant)] if args.variant is not None else scenario.expand()
    baseline = None
    if args.baseline is not None:  # a baseline that does not fit is refused before any run
        baseline = gates.load_baseline(args.baseline)
        gates.match_baseline(baseline, scenario.name, [(r.label, r.stack.method) for r in rows], str(args.baseline))
    seeds = args.seeds or scenario.seeds
    total = sum(len(plan(row, seeds)) for row in rows)

    # every stack is checked before any run (a ScenarioError: exit 2); SIGINT / SIGTERM stop the
    # sweep, which returns the finished runs
    if args.address is not None and args.engine != "ray":
        raise BadInput(f"--address {args.address}: names a Ray cluster; it needs --engine ray")
    try:
        with Progress(scenario.name, total, mode=args.progress, every=args.progress_every) as progress, \
                open_engine(args.engine, jobs=args.jobs, address=args.address) as running:
            results = run_comparison(scenario, seeds=args.seeds, variant=args.variant,
                                     on_done=None if args.progress == "none" else progress, engine=running)
    except RayEngineError as err:
        raise BadInput(str(err)) from None
    stopped = results[0].interrupted
    doc = comparison_json(results)
    findings = []
    if baseline is not None and not stopped:
        findings = gates.compare(baseline, doc, alpha=args.alpha, margin=args.margin,
                                 timing_margin=args.timing_margin, baseline=str(args.baseline))
    gate = dict(alpha=args.alpha, margin=args.margin, timing_margin=args.timing_margin)
    regressions = [f for f in findings if f.regression]
    if args.json:
        if baseline is not None:
            doc["baseline_comparison"] = gates.findings_json(findings, str(args.baseline), **gate)
        print(json.dumps(doc, allow_nan=False))
        for f in regressions:  # a CI log shows them
            print(f.line(), file=sys.stderr)
        if stopped:
            print(f"twin: {results[0].interruption}", file=sys.stderr)
    else:
        print(format_comparison(results))
        if baseline is not None and not stopped:
            print(gates.format_findings(findings, str(args.baseline), **gate))
    if stopped:
        return 128 + stopped  # the shell's convention: 130 after SIGINT (EXIT_INTERRUPTED), 143 after SIGTERM
    return EXIT_OK if all(r.verdict for r in results) and not regressions else EXIT_FAILED


def _replay(args) -> int:
    from stack.maps import MapFormatError, OccupancyGrid
    from harness.replay import replay
    from harness.trace import TraceError
    from harness.trace.outputs import OutputError
    from harness.trace.inputs import BagInputs

    params, method = _replay_params(args.params, args.method)
    options = _replay_options(args)
    outputs = _replay_outputs(args)
    inputs = [("the trace", args.trace)] + ([("the map", args.map)] if args.map is not None else []) \
        + ([("the parameter file", Path(params["params_file"]))] if params and "params_file" in params else [])
    _refuse_inputs(outputs, inputs)
    with contextlib.ExitStack() as claims:
        for option, path in outputs:
            claims.enter_context(_claim(option, path))
        try:
            grid = OccupancyGrid.load(args.map) if args.map is not None else None
            inputs = BagInputs(**{k: getattr(args, k) for k in BagInputs.__dataclass_fields__})
            result = replay(args.trace, grid, method, params, seed=args.seed, inputs=inputs, options=options)
        except (MapFormatError, TraceError) as err:
            raise BadInput(str(err)) from None
        except OutputError as err:
            raise BadInput(f"--record {err}") from None
        _print_replay(args, result)
        _write_replay_outputs(args, result)
    if result.interrupted:
        print(f"twin: replay cut short by {result.interrupted} after {result.scans} of {result.scans_total} scans; "
              "the results above are of those", file=sys.stderr)
        return _cut_short_exit(result.interrupted)
    return EXIT_OK


def _replay_params(text: str | None, method: str | None) -> tuple[dict | None, str | None]:
    """--params: a JSON object, or a nav2 parameter file (YAML) for AMCL."""
    if text is None:
        return None, method
    if not text.lstrip().startswith(("{", "[", '"')) and Path(text).suffix in (".yaml", ".yml"):
        if not Path(text).is_file():
            raise BadInput(f"--params {text}: no such file (a nav2 parameter file, or a JSON object)")
        return {"params_file": text}, method or "amcl"
    try:
        params = json.loads(text)
    except ValueError as err:
        raise BadInput(f"--params: neither a JSON object nor a .yaml file: {err}: {text!r}") from None
    if params is None:  # JSON null: no parameters given
        return None, method
    if not isinstance(params, dict):
        raise BadInput(f"--params: must be a JSON object of the method's parameters, e.g. '{{\"alpha1\": 0.2}}', "
                       f"got a JSON {type(params).__name__}: {json.dumps(params)}")
    return params, method


def _replay_options(args):
    from harness.replay import ReplayOptions
    from harness.trajectory_metrics import TrajectoryOptions

    def positive(option: str, value: float, zero: bool = False) -> float:
        if not (math.isfinite(value) and (value >= 0 if zero else value > 0)):
            raise BadInput(f"{option}: must be a {'non-negative' if zero else 'positive'} number, got {value}")
        return value

    if args.rate is not None:
        positive("--rate", args.rate)
    try:
        bound_m, bound_deg = (float(v) for v in args.bounds.split(","))
    except ValueError:
        raise BadInput(f"--bounds: expected M,DEG like 0.2,5, got {args.bounds!r}") from None
    trajectory = TrajectoryOptions(max_time_diff=positive("--max-time-diff", args.max_time_diff, zero=True),
                                   align=args.align, rpe_delta=positive("--rpe-delta", args.rpe_delta),
                                   rpe_delta_tol=positive("--rpe-delta-tol", args.rpe_delta_tol, zero=True),
                                   max_position=positive("--bounds (metres)", bound_m),
                                   max_heading_deg=positive("--bounds (degrees)", bound_deg))
    return ReplayOptions(start=args.start, rate=args.rate, record=args.record, trajectory=trajectory,
                         progress=args.progress or (sys.stderr.isatty() and not args.json), timing=not args.no_timing)


def _replay_outputs(args) -> list[tuple[str, Path]]:
    outputs = [("--record", args.record)] if args.record is not None else []
    if args.report is not None:
        outputs.append(("--report", args.report))
    if args.tum is not None:
        if args.tum.exists() and not args.tum.is_dir():
            raise BadInput(f"--tum {args.tum}: is a file; give a directory to write estimate.tum and truth.tum into")
        try:
            args.tum.mkdir(parents=True, exist_ok=True)
        except OSError as err:
            raise BadInput(f"--tum {args.tum}: cannot create the directory: {err}") from None
        outputs += [("--tum", args.tum / "estimate.tum"), ("--tum", args.tum / "truth.tum")]
    return outputs


REPLAY_SCHEMA = "loc_twin.replay/1"  # docs/json.md


def _print_replay(args, result) -> None:
    from harness.scenario.json_numbers import finite, numbers

    metrics = {**result.metrics, "estimates_off_map": result.estimates_off_map}
    if args.json:
        metrics_json, metrics_inf = numbers(dict(sorted(metrics.items())))
        trajectory_json, trajectory_inf = numbers(dict(sorted(result.trajectory.items())))
        speeds = {"scans_per_second": result.scans_per_second, "bag_scans_per_second": result.bag_scans_per_second}
        _, speeds_inf = numbers({k: v for k, v in speeds.items() if v is not None})
        infinite = {**speeds_inf, **{f"metrics.{k}": v for k, v in metrics_inf.items()},
                    **{f"trajectory.{k}": v for k, v in trajectory_inf.items()}}
        print(json.dumps({"schema": REPLAY_SCHEMA,
                          "trace": str(result.trace), "method": result.method, "seed": result.seed,
                          "messages": result.messages, "inputs": result.inputs, "start": result.start,
                          "from_metadata": list(result.from_metadata), "file_copies": list(result.file_copies),
                          "skipped_scans": result.skipped_scans,
                          "truncated": result.truncated, "scored": result.scored,
                          "interrupted": result.interrupted or None, "scans": result.scans,
                          "scans_total": result.scans_total, "wall_seconds": finite(result.wall_seconds),
                          **{k: finite(v) for k, v in speeds.items()},
                          "trajectory_unscored": result.trajectory_unscored or None,
                          "metrics": metrics_json, "trajectory": trajectory_json, "infinite": infinite,
                          "failures": result.failures,
                          "estimates": [{"t": t, "x": p[0], "y": p[1], "yaw": p[2], "hypotheses": h}
                                        for t, p, h in result.estimates]}, allow_nan=False), flush=True)
        return
    print(f"replayed {result.trace}: {result.messages} messages, {len(result.estimates)} estimates "
          f"with {result.method}, seed {result.seed}, start {result.start}"
          + (f" ({result.skipped_scans} scans before the start pose skipped)" if result.skipped_scans else "")
          + (f" ({', '.join(result.from_metadata)} from the recorded run)" if result.from_metadata else "")
          + (" (trace truncated: replayed up to the damage)" if result.truncated else ""))
    for note in result.file_copies:
        print(f"  {note}")
    if result.interrupted:
        print(f"  CUT SHORT by {result.interrupted}: {result.scans} of {result.scans_total} scans replayed")
    print(f"  speed: {result.scans} scans in {result.wall_seconds:.2f} s wall, {result.scans_per_second:.1f} scans/s "
          f"(the bag: {result.bag_scans_per_second:.1f} scans/s, "
          f"{result.scans_per_second / result.bag_scans_per_second:.1f} x real time)")
    for role, what in result.inputs.items():
        print(f"  {role + ':':34s} {what}")
    for reason in result.failures:
        print(f"  FAIL: {reason}")
    if not result.scored:
        print(f"  {result.unscored}: estimates not scored")
    for name in sorted(metrics if result.scored else ("estimates_off_map",)):
        print(f"  {name:36s} {metrics[name]:.4g}")
    if result.trajectory_unscored and result.scored:
        print(f"  trajectory metrics: none: {result.trajectory_unscored}")
    elif result.trajectory:
        t = args.max_time_diff
        print(f"  trajectory metrics (docs/replay.md; m, deg; matched within {t:g} s"
              + (", aligned" if args.align else "") + "):")
        for name in sorted(result.trajectory):
            print(f"  {name:36s} {result.trajectory[name]:.4g}")
    sys.stdout.flush()


def _write_replay_outputs(args, result) -> None:
    """The TUM files, the report picture (after the printed results, so a failing output
    loses none of them)."""
    from harness.replay import write_replay_report
    from harness.trace.outputs import OutputError
    from harness.trajectory_metrics import write_tum

    if args.record is not None and not args.json:
        print(f"wrote trace {args.record}" + (" (up to the interruption)" if result.interrupted else ""))
    if args.tum is not None:
        try:
            write_tum(args.tum / "estimate.tum", result.estimate_trajectory)
            write_tum(args.tum / "truth.tum", result.truth_trajectory)
        except OSError as err:
            raise BadInput(f"--tum {args.tum}: cannot write: {err}") from None
        except OutputError as err:
            raise BadInput(f"--tum {err}") from None
        if not args.json:
            print(f"wrote {args.tum / 'estimate.tum'} ({len(result.estimate_trajectory)} poses), "
                  f"{args.tum / 'truth.tum'} ({len(result.truth_trajectory)} poses); "
                  f"evo_ape tum {args.tum / 'truth.tum'} {args.tum / 'estimate.tum'}"
                  + (f" --t_max_diff {args.max_time_diff:g}" if args.max_time_diff != 0.01 else "")
                  + (" -a" if args.align else ""))
    if args.report is not None:
        try:
            write_replay_report(result, args.report)
        except OutputError as err:
            raise BadInput(f"--report {err} (the replay's results are printed above)") from None
        if not args.json:
            print(f"wrote report {args.report}")


def _recognize(args) -> int:
    from harness.recognition import format_recognition, meets_table1, recognition_sweep

    if args.seeds < 1:
        raise BadInput(f"--seeds: must be at least 1, got {args.seeds}")
    spec = preset(args.preset)
    if spec.corridor is None:
        raise BadInput(f"recognize: {args.preset} is not a corridor world")
    if args.floor is not None and args.floor not in spec.floors:
        raise BadInput(f"--floor {args.floor}: the world has floors {list(spec.floors)}")
    result = recognition_sweep(spec, args.seeds, floor=args.floor, first_seed=args.first_seed)
    print(format_recognition(result, args.seeds))
    return EXIT_OK if meets_table1(result) else EXIT_FAILED


def _map_text(args) -> int:
    from stack.text.landmark_map import LandmarkMapError
    from twin.geometry import floor_geometry
    from harness.text_mapping import TextMappingError, compare, map_floor_of, map_text_floors, merge_files

    out = args.out if args.out.suffix in (".yaml", ".yml") else args.out / "text_landmarks.yaml"
    if args.merge is not None:
        if args.preset or args.spec or args.map or args.floors or args.floor is not None or args.start:
            raise BadInput("map-text --merge: merges files; give no world, --floor(s) or --start")
        _refuse_inputs([("--out", out)], [("a merged file", p) for p in args.merge])
        try:
            merged = merge_files(args.merge)
        except (LandmarkMapError, TextMappingError) as err:
            raise BadInput(str(err)) from None
        _write_landmarks(merged, out, map_floor_of(merged))
        print(f"{len(merged)} landmarks from {len(args.merge)} files -> {out}")
        return EXIT_OK
    spec = _world(args, "map-text")
    if args.floor is not None and args.floor not in spec.floors:
        raise BadInput(f"--floor {args.floor}: the world has floors {list(spec.floors)}")
    floors = tuple(spec.floors) if args.floor is None else (args.floor,)
    if not any(floor_geometry(spec, f).texts for f in floors):
        raise BadInput(f"map-text: world {spec.name!r} has no plates on floor(s) {list(floors)}: nothing to map"
                       + (" (a map world's plates are its map.plates, docs/worlds.md)" if spec.map is not None else ""))
    try:
        result = map_text_floors(spec, floors, seed=args.seed, start=args.start)
    except TextMappingError as err:
        raise BadInput(f"map-text: {err}") from None
    _write_landmarks(result.landmarks, out, map_floor_of(result.landmarks))
    errors = compare(result.landmarks, spec, floors)
    for text, err in errors.items():
        print(f"  {text:6s} {'not found' if err is None else f'{err:.3f} m from the true plate'}")
    found = sum(e is not None for e in errors.values())
    if result.gave_up:
        print(f"  the moving strategy gave up: {result.gave_up}")
    print(f"{found}/{len(errors)} plates mapped on floor(s) {', '.join(map(str, floors))} in {result.visits} door visits "
          f"({result.sim_time:.0f} s simulated) -> {out}")
    return EXIT_OK if found == len(errors) and not result.gave_up else EXIT_FAILED


def _write_landmarks(lm_map, out: Path, map_floor: int | None) -> None:
    from harness.trace.outputs import describe_os_error

    try:
        out.parent.mkdir(parents=True, exist_ok=True)
        lm_map.save(out, map_floor=map_floor)
    except OSError as err:
        raise BadInput(f"--out {out}: cannot write: {describe_os_error(err)}") from None


def _demo(args) -> int:
    from harness.demo import run_demo

    result = run_demo(args.out, seed=args.seed, camera=args.camera, lidar_range=args.lidar_range)
    print(f"drove {result.distance:.2f} m in {result.sim_time:.1f} s simulated "
          f"({result.scans} scans, {result.odometry_messages} odometry messages)")
    print(f"final odometry drift: {result.drift_position:.3f} m, {abs(result.drift_yaw) * 57.29578:.2f} deg "
          f"(1 % wheel-radius calibration error)")
    print(f"simulation speed: {result.real_time_factor:.1f} x real time ({result.wall_time:.2f} s wall stepping, "
          f"{result.setup_time:.2f} s to build the world)")
    speed = result.speed
    if speed:
        print(f"normalised: {speed['twin_real_time_factor_normalised']:.1f} x real time on the nominal machine "
              f"(stepping {speed['twin_step_time_ratio']:.3g} reference works per simulated second; docs/timing.md)")
    print(f"wrote {result.image}")
    return EXIT_OK


if __name__ == "__main__":
    sys.exit(main())
