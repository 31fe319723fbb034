"""Paper 000's claim, measured: SFML against full grid Markov localization, and SFML on
the paper's 300 x 400 grid.

Run with `pytest benchmarks --benchmark-only` (tox -e bench). Goals are reported, not
asserted (benchmarks/conftest.py prints them with the medians; the ratio gate, tox -e
bench-gate, fails on a regression of the ratios).

1. Group `sfml-vs-markov-corridor`: one full Markov update (`stack.grid.markov`, every state,
   every beam; the other engineer's implementation through `benchmarks/grid_setup.py`) is
   the BASELINE, and one SFML measurement update on the same map (paper000_corridor at
   10 cm), the same grid (10 cm, 4 degrees) and the same scan is the item; both from the
   uniform belief, in the same run. The speed-up (goal: at least 325, paper 000 sec. 4.2,
   met when the lowest of its rounds is) is measured interleaved: INTERLEAVED_ROUNDS
   Markov updates, each next to INTERLEAVED_SFML SFML updates, one ratio per round
   of their CPU times (median, quartiles, min, max in extra_info["speedup_vs_markov"]; the
   same rounds' wall-time ratios in "speedup_vs_markov_wall", reported); also the operation
   counts as the paper defines them, Nx * Ny * Ntheta * Ndata against
   Nx * Ny * (reduced Ntheta) * 5.
2. Group `sfml-paper-grid`: SFML on a synthetic orthogonal building of 30 m x 40 m at
   10 cm (300 x 400 cells, the paper's example), epsilon = +-10 deg at 4 deg steps.
   Baseline: the numpy floor for the same count, one float32 multiply-add per reduced
   state and feature (a cell-major matrix-vector product). The goal, at most 20 ms per
   update, is absolute on the issue's machine; here it is the update's cost in floors
   timed interleaved (one floor next to each update, CPU time: extra_info["update_over_floor"];
   wall time of the same rounds: "update_over_floor_wall", reported),
   at most FLOOR_RATIO_GOAL (20 ms over the issue machine's floor, ISSUE_FLOOR_S) at its
   upper quartile; extra_info["update_at_issue_floor_ms"] is the median in ms there.
3. The precomputed table's memory per grid size, in each item's extra_info and printed.

Asserted (so a broken path is never timed): after the timed SFML update the true state
holds the best or a near-best weight and its heading is inside the reduced window.
"""

from __future__ import annotations

import math
import time

import numpy as np
import pytest

from benchmarks.grid_setup import corridor_grid_and_scan, prepared_markov, render_scan
from stack.registry import create_localizer
from stack.maps import OccupancyGrid
from stack.grid.markov import usable_beams
from twin.robots import robot_profile

ROUNDS = 5  # the full Markov update takes about a second
SFML_ROUNDS = 25  # milliseconds each: more rounds for a steadier median
SPEEDUP_GOAL = 325.0  # paper 000 sec. 4.2: 3,909,600,000 / 12,000,000 = 1/325
PAPER_GRID_GOAL_S = 0.020  # the issue: one SFML update on 300 x 400 cells in at most 20 ms
# The 20 ms is absolute, on the issue's machine; on a loaded one the update is judged by its
# ratio to the numpy floor timed next to it. The issue's machine measured 16.8-21.9 ms with
# the update at 1.65 x floor (1.59-1.67, measured here interleaved before the feature-major
# table), so its floor was about 10.2-13.3 ms: 20 ms there is at most 20 / 13.3 = 1.5 x floor.
ISSUE_FLOOR_S = 0.0133
FLOOR_RATIO_GOAL = PAPER_GRID_GOAL_S / ISSUE_FLOOR_S
INTERLEAVED_ROUNDS = 5  # Markov updates timed between SFML ones (about a second each)
INTERLEAVED_SFML = 5  # SFML updates next to each Markov one (their median)
SFML_PARAMS = {"cell_size": 0.1, "heading_step_deg": 4.0, "heading_window_deg": 10.0}
PAPER_GRID = (30.0, 40.0)  # m: 300 x 400 cells of 10 cm (paper 000 sec. 2)
PAPER_GRID_RES = 0.10
PAPER_TRUE_LASER_POSE = (13.37, 21.63, math.radians(-37.0))  # off cell centres and heading steps

def _timed(fn, reset) -> tuple[float, float]:
    """(wall, CPU) seconds of fn(): perf_counter and process_time around the same call."""
    reset()
    c0, t0 = time.process_time(), time.perf_counter()
    fn()
    return time.perf_counter() - t0, time.process_time() - c0


def interleaved_ratios(item, item_reset, base, base_reset, rounds: int, per_round: int = 1) -> dict:
    """base / item per round, each round one base run next to `per_round` item runs (their
    median), so a load that comes and goes slows both sides of each ratio alike. Each run is
    timed on both clocks at once: {"cpu": ratios of CPU time, "wall": of wall time}. The
    goals are judged on CPU time (one thread per numeric pool, harness/threads.py, so the
    process's CPU time is the work's): a preemption, which lands on the long side (a Markov
    update, about a second) far more often than on the short one, is left out of it."""
    cpu, wall = [], []
    for _ in range(rounds):
        bw, bc = _timed(base, base_reset)
        items = np.array([_timed(item, item_reset) for _ in range(per_round)])
        wall.append(bw / float(np.median(items[:, 0])))
        cpu.append(bc / float(np.median(items[:, 1])))
    return {"cpu": np.array(cpu), "wall": np.array(wall)}


def _spread(ratios: np.ndarray) -> dict:
    return {"median": round(float(np.median(ratios)), 3), "q1": round(float(np.percentile(ratios, 25)), 3),
            "q3": round(float(np.percentile(ratios, 75)), 3), "min": round(float(ratios.min()), 3),
            "max": round(float(ratios.max()), 3), "rounds": int(ratios.size)}


def _prepared_sfml(grid: OccupancyGrid, scan, params=None):
    loc = create_localizer("sfml", grid, {**SFML_PARAMS, **(params or {})}, np.random.default_rng(0))
    loc.initialize(None)
    t0 = time.perf_counter()
    loc.prepare(scan)
    return loc, time.perf_counter() - t0


def _check_true_state(loc, truth) -> dict:
    """The true state's rank after the update, and that its heading was compared."""
    sg = loc.sg
    prob = loc.belief.probability()
    k = int(round(truth[2] / sg.step)) % sg.n_theta
    i, j = int((truth[0] - sg.x0) / sg.cell), int((truth[1] - sg.y0) / sg.cell)
    near = prob[[(k + d) % sg.n_theta for d in (-1, 0, 1)], max(0, j - 1):j + 2, max(0, i - 1):i + 2].max()
    kept = set()
    for _, a, b in loc.window_slices(loc._histogram_heading(loc._fold)):
        kept.update(range(a, b))
    better = int((prob > near).sum())
    assert k in kept, "the true heading is outside the reduced window"
    # one scan: the true state is among the best 0.1 % of the states (repeated rooms of a
    # building can look alike to a single scan; the ranking says the update is working)
    assert better < 0.001 * prob.size, (near / prob.max(), better)
    return {"true_state_relative_weight": round(float(near / prob.max()), 3), "states_above_true": better}


# ---------------------------------------------------------------------------- corridor
@pytest.fixture(scope="module")
def corridor():
    grid, scan, truth = corridor_grid_and_scan()
    markov, markov_build = prepared_markov(grid, scan)
    sfml, sfml_build = _prepared_sfml(grid, scan)  # the scan's pose is the laser's: no mount offset
    return grid, scan, truth, markov, markov_build, sfml, sfml_build


@pytest.mark.benchmark(group="sfml-vs-markov-corridor")
def test_markov_update_is_the_baseline(benchmark, record, corridor):
    """One full grid Markov update on paper000_corridor, 10 cm, 4 degrees, 361 beams."""
    _, scan, _, markov, build_s, _, _ = corridor

    def reset():
        markov.initialize(None)
        return (scan,), {}

    benchmark.pedantic(markov.update, setup=reset, rounds=ROUNDS, iterations=1)
    n_beams = usable_beams(scan, None).index.size
    lat = markov.lattice
    benchmark.extra_info.update(
        operations_paper=lat.nx * lat.ny * markov.n_headings * n_beams,  # Nx*Ny*Ntheta*Ndata
        operations_evaluated=markov.last_operation_count,  # free cells x headings x beams
        table_memory_bytes=markov.memory_bytes()["table"], table_build_seconds=round(build_s, 3))
    record(f"full Markov update: {lat.nx} x {lat.ny} x {markov.n_headings} states x {n_beams} beams",
           baseline=True)


@pytest.mark.benchmark(group="sfml-vs-markov-corridor")
def test_sfml_update_on_the_same_map_and_scan(benchmark, record, corridor):
    """One SFML measurement update (scan -> folded histogram -> 20 of 90 headings x 4 parts
    + 1 minimum range -> normalised belief) on the same map, grid and scan."""
    grid, scan, truth, markov, _, sfml, build_s = corridor

    def reset():
        sfml.initialize(None)
        return (scan,), {}

    benchmark.pedantic(sfml.update, setup=reset, rounds=SFML_ROUNDS, iterations=1)
    extra = _check_true_state(sfml, truth)
    sg, info = sfml.sg, sfml.last_update
    n_beams = usable_beams(scan, None).index.size
    ml_ops = sg.nx * sg.ny * sg.n_theta * n_beams
    extra.update(grid=f"{sg.nx} x {sg.ny} cells x {sg.n_theta} headings", reduced_headings=info.headings,
                 operations_paper=info.operations, operations_markov_paper=ml_ops,
                 operation_ratio=f"1/{ml_ops / info.operations:.1f}", table_memory_bytes=sfml.table_bytes,
                 table_build_seconds=round(build_s, 3))
    # the speed-up, interleaved: each Markov update next to SFML updates (not the two
    # benchmarks' medians, measured minutes apart under whatever load came and went)
    speedups = interleaved_ratios(lambda: sfml.update(scan), lambda: sfml.initialize(None),
                                  lambda: markov.update(scan), lambda: markov.initialize(None),
                                  INTERLEAVED_ROUNDS, INTERLEAVED_SFML)
    extra["speedup_vs_markov"] = _spread(speedups["cpu"])
    extra["speedup_vs_markov_wall"] = _spread(speedups["wall"])
    benchmark.extra_info.update(extra)
    s, sw = extra["speedup_vs_markov"], extra["speedup_vs_markov_wall"]
    record(f"SFML update: {sg.nx} x {sg.ny} x {info.headings} states x {info.features} features; Markov / SFML "
           f"interleaved, CPU time {s['median']:.0f} x (min {s['min']:.0f}, max {s['max']:.0f}, {s['rounds']} rounds; "
           f"wall time {sw['median']:.0f} x, min {sw['min']:.0f})",
           goal=f"Markov / SFML >= {SPEEDUP_GOAL:g} (paper 000: 1/325), lowest round",
           check=lambda m, x: x["speedup_vs_markov"]["min"] >= SPEEDUP_GOAL)


# ---------------------------------------------------------------------------- paper grid
def synthetic_building(width: float = PAPER_GRID[0], height: float = PAPER_GRID[1],
                       res: float = PAPER_GRID_RES) -> OccupancyGrid:
    """An orthogonal office floor of width x height m (paper 000 sec. 2.1: walls and
    furniture parallel or orthogonal): outer walls, a corridor cross, rooms with doors,
    cabinets and desks along the walls. Deterministic, not symmetric."""
    nx, ny = int(round(width / res)), int(round(height / res))
    pad = 5
    occ = np.zeros((ny + 2 * pad, nx + 2 * pad), bool)

    def box(x0, y0, x1, y1):
        occ[pad + int(round(y0 / res)):pad + int(round(y1 / res)), pad + int(round(x0 / res)):pad + int(round(x1 / res))] = True

    t = 0.2
    box(-t, -t, width + t, 0)
    box(-t, height, width + t, height + t)
    box(-t, -t, 0, height + t)
    box(width, -t, width + t, height + t)
    # corridors: 2.4 m wide, along y = 18 .. 20.4 and x = 12 .. 14.4
    for y0 in (18.0 - t, 20.4):
        for x0, x1 in ((0, 12.0), (14.4, width)):
            box(x0, y0, x1, y0 + t)
    for x0 in (12.0 - t, 14.4):
        for y_lo, y_hi in ((0, 18.0 - t), (20.4 + t, height)):
            box(x0, y_lo, x0 + t, y_hi)
    # room walls every 6 m along the corridors, each with a 1 m door
    for x in (6.0, 20.4, 26.0):
        box(x, 0, x + t, 18.0 - t)
        box(x, 20.4 + t, x + t, height)
    for y in (6.0, 12.0, 26.0, 33.0):
        box(0, y, 12.0 - t, y + t)
        box(14.4 + t, y, width, y + t)
    rng = np.random.default_rng(0)
    doors = []
    for x in (6.0, 20.4, 26.0):
        for y in (9.0, 15.0, 23.0, 29.5, 36.5):
            doors.append((x - 0.05, y, x + t + 0.05, y + 1.0))
    for y in (6.0, 12.0, 26.0, 33.0):
        for x in (3.0, 9.0, 17.0, 23.0, 28.0):
            doors.append((x, y - 0.05, x + 1.0, y + t + 0.05))
    for x0, y0, x1, y1 in doors:  # doors cut into the walls
        occ[pad + int(round(y0 / res)):pad + int(round(y1 / res)), pad + int(round(x0 / res)):pad + int(round(x1 / res))] = False
    for x0, y0, w, h in ((0.3, 1.0, 0.6, 2.0), (4.0, 16.8, 1.6, 0.6), (8.0, 2.0, 1.2, 0.8), (15.0, 1.0, 0.5, 3.0),
                         (22.0, 14.0, 2.0, 1.0), (27.0, 21.5, 0.6, 1.8), (2.0, 30.0, 1.5, 0.8), (16.0, 36.0, 2.4, 0.6),
                         (9.5, 23.0, 0.8, 0.8), (24.0, 38.5, 1.2, 0.6), (13.0, 8.0, 0.4, 0.4), (13.0, 30.0, 0.4, 0.4)):
        box(x0, y0, x0 + w, y0 + h)
    for _ in range(8):  # a few more desks, seeded
        x0, y0 = rng.uniform(1, width - 3), rng.uniform(1, height - 3)
        if not (11.5 < x0 < 15 or 17.5 < y0 < 21):
            box(round(x0, 1), round(y0, 1), round(x0, 1) + 1.2, round(y0, 1) + 0.6)
    free = np.zeros_like(occ)
    free[pad:pad + ny, pad:pad + nx] = True
    return OccupancyGrid.from_occupied(occ, free & ~occ, res, (-pad * res, -pad * res, 0.0))


@pytest.fixture(scope="module")
def paper_grid():
    grid = synthetic_building()
    scan = render_scan(grid, PAPER_TRUE_LASER_POSE, robot_profile("kara").lidar, np.random.default_rng(0))
    sfml, build_s = _prepared_sfml(grid, scan)
    return grid, scan, sfml, build_s


def _floor_work(sfml):
    """The floor's operands: 20 slices' table cell-major (states x 6), as the update's
    table was laid out until it went feature-major, so the floor stays the same work and
    its ratios compare across versions and with the issue's figures."""
    table = np.ascontiguousarray(sfml._aug[:20].transpose(0, 2, 1)).reshape(-1, sfml._aug.shape[1])
    return table, np.ones(table.shape[1], np.float32), np.empty(table.shape[0], np.float32)


@pytest.mark.benchmark(group="sfml-paper-grid")
def test_baseline_numpy_floor_on_the_reduced_states(benchmark, record, paper_grid):
    """Baseline: reading each reduced state's features once, as one float32 matrix-vector
    product over 20 headings x 300 x 400 cells x (5 features + 1 constant): the least any
    update of that many comparisons can do."""
    _, _, sfml, _ = paper_grid
    table, w, out = _floor_work(sfml)

    benchmark.pedantic(lambda: np.matmul(table, w, out=out), rounds=SFML_ROUNDS, iterations=1)
    record(f"numpy floor: one pass over 20 x {sfml.sg.nx * sfml.sg.ny} states' features", baseline=True)


@pytest.mark.benchmark(group="sfml-paper-grid")
def test_sfml_update_on_the_papers_300_by_400_grid(benchmark, record, paper_grid):
    grid, scan, sfml, build_s = paper_grid

    def reset():
        sfml.initialize(None)
        return (scan,), {}

    benchmark.pedantic(sfml.update, setup=reset, rounds=SFML_ROUNDS, iterations=1)
    extra = _check_true_state(sfml, PAPER_TRUE_LASER_POSE)
    sg, info = sfml.sg, sfml.last_update
    n_beams = usable_beams(scan, None).index.size
    extra.update(grid=f"{sg.nx} x {sg.ny} cells x {sg.n_theta} headings", reduced_headings=info.headings,
                 operations_paper=info.operations,  # paper: 12,000,000
                 operations_markov_paper=sg.nx * sg.ny * 180 * 181,  # paper: 3,909,600,000 (2 deg, 181 beams)
                 operations_markov_same_grid=sg.nx * sg.ny * sg.n_theta * n_beams,
                 table_memory_bytes=sfml.table_bytes, table_build_seconds=round(build_s, 1),
                 belief_memory_bytes=int(sfml.belief.p.nbytes), validity_mask_bytes=int(sfml._invalid.nbytes))
    # the cost in numpy floors, interleaved: each round one floor pass next to one update
    table, w, out = _floor_work(sfml)
    floors = interleaved_ratios(lambda: np.matmul(table, w, out=out), lambda: None,
                                lambda: sfml.update(scan), lambda: sfml.initialize(None), SFML_ROUNDS)
    extra["update_over_floor"] = _spread(floors["cpu"])
    extra["update_over_floor_wall"] = _spread(floors["wall"])
    extra["update_at_issue_floor_ms"] = round(extra["update_over_floor"]["median"] * ISSUE_FLOOR_S * 1e3, 1)
    benchmark.extra_info.update(extra)
    f, fw = extra["update_over_floor"], extra["update_over_floor_wall"]
    record(f"SFML update: {sg.nx} x {sg.ny} x {info.headings} states x {info.features} features = "
           f"{f['median']:.2f} x floor interleaved, CPU time (q1 {f['q1']:.2f}, q3 {f['q3']:.2f}; wall time "
           f"{fw['median']:.2f}, q3 {fw['q3']:.2f}; "
           f"{extra['update_at_issue_floor_ms']} ms at the issue's {ISSUE_FLOOR_S * 1e3:g} ms floor)",
           goal=f"<= {FLOOR_RATIO_GOAL:.2f} x floor, q3 (= {PAPER_GRID_GOAL_S * 1e3:g} ms on the issue's machine)",
           check=lambda m, x: x["update_over_floor"]["q3"] <= FLOOR_RATIO_GOAL)


@pytest.mark.benchmark(group="sfml-table-memory")
def test_table_memory_per_grid_size(benchmark, corridor, paper_grid, capsys):
    """Reported, not timed (a benchmark only so that --benchmark-only runs it): the
    precomputed table for each grid size."""
    _, _, _, markov, _, sfml_c, _ = corridor
    _, _, sfml_p, _ = paper_grid
    rows = [("paper000_corridor SFML", sfml_c), ("300 x 400 SFML", sfml_p)]
    with capsys.disabled():
        print()
        for label, loc in rows:
            sg = loc.sg
            print(f"table memory: {label}: {sg.nx} x {sg.ny} x {sg.n_theta} states x 6 float32 = "
                  f"{loc.table_bytes / 1e6:.1f} MB")
        print(f"table memory: paper000_corridor full Markov: {markov.memory_bytes()['table'] / 1e6:.1f} MB")
    benchmark.pedantic(lambda: sfml_p.table_bytes, rounds=1, iterations=1)
    benchmark.extra_info.update({label: loc.table_bytes for label, loc in rows})
    assert sfml_p.table_bytes == sfml_p.sg.nx * sfml_p.sg.ny * sfml_p.sg.n_theta * 6 * 4
