"""What paper 000's baseline costs: one full grid Markov update on the 25 m x 7 m corridor.

Run with `pytest benchmarks --benchmark-only` (tox -e bench). The map (paper000_corridor
at 10 cm), the scan (KARA's SICK, 361 beams, rendered from a known pose) and a prepared
localizer come from `benchmarks/grid_setup.py`, so the SFML benchmark times its update on
exactly the same map and scan.

What is timed: `GridMarkov.update(scan)`: the beam model's lookup table for this scan,
then for every state (free cell x heading) and every beam the log-likelihood term of its
expected range (Nx * Ny * Ntheta * Ndata evaluations, paper 000 sec. 2), the log-space
Bayes product with the prior, and the normalisation. Each round starts from the uniform
belief (the setup, untimed), so every round does the same work. The expected-range table
is the per-map precomputation (built once before timing, and reported).

Baseline, in the same group: the numpy floor for the same count, one float32 add per
state and beam (Ndata whole-array adds over a headings x cells array). The ratio says how
far the real update is from touching each evaluation once.

Asserted (so a broken path is never timed): after the timed update the best state is
within one cell and one heading step of the scan's true pose.
"""

from __future__ import annotations

import math
import time

import numpy as np
import pytest

from benchmarks.grid_setup import corridor_grid_and_scan, prepared_markov
from stack.grid.markov import usable_beams
from twin.presets import preset

GROUP = "markov-update-corridor"
ROUNDS = 5


@pytest.fixture(scope="module")
def corridor():
    grid, scan, truth = corridor_grid_and_scan()
    loc, build_s = prepared_markov(grid, scan)
    return grid, scan, truth, loc, build_s


@pytest.mark.benchmark(group=GROUP)
def test_baseline_numpy_pass(benchmark, record, corridor):
    """Baseline: Ndata float32 adds of a (headings x free cells) array: one add per
    state and beam, the least numpy can do for the update's evaluation count."""
    _, scan, _, loc, _ = corridor
    n_beams = usable_beams(scan, None).index.size
    term = np.full((loc.n_headings, loc.lattice.n_cells), -1.0, dtype=np.float32)

    def floor_pass():
        acc = np.zeros_like(term)
        for _ in range(n_beams):
            acc += term
        return acc

    acc = benchmark.pedantic(floor_pass, rounds=ROUNDS, iterations=1)
    assert float(acc[0, 0]) == -n_beams
    benchmark.extra_info.update(evaluations=int(term.size) * n_beams)
    record(f"numpy floor: {n_beams} adds of {loc.n_headings} x {loc.lattice.n_cells} float32", baseline=True)


@pytest.mark.benchmark(group=GROUP)
def test_markov_update_corridor(benchmark, record, corridor):
    """One full grid Markov update (every state, every beam) on paper000_corridor at
    10 cm and 4 degrees with a 361-beam SICK scan."""
    grid, scan, truth, loc, build_s = corridor

    def reset():
        loc.initialize(None)
        return (scan,), {}

    benchmark.pedantic(loc.update, setup=reset, rounds=ROUNDS, iterations=1)
    # correctness of what was timed
    h, j, i = np.unravel_index(int(np.argmax(loc.belief)), loc.belief.shape)
    lat = loc.lattice
    x, y = lat.x_centres()[i], lat.y_centres()[j]
    err_xy = math.hypot(x - truth[0], y - truth[1])
    err_h = abs(math.atan2(math.sin(loc.headings[h] - truth[2]), math.cos(loc.headings[h] - truth[2])))
    assert err_xy <= lat.cell_size and err_h <= loc.heading_step, (err_xy, math.degrees(err_h))

    # the rest of a filter iteration, timed once each for the report
    t0 = time.perf_counter()
    loc.predict((0.05, 0.0, 0.2))
    predict_s = time.perf_counter() - t0
    t0 = time.perf_counter()
    loc.estimate(scan.header.stamp)
    estimate_s = time.perf_counter() - t0

    n_beams = usable_beams(scan, None).index.size
    outline = preset("paper000_corridor").outline
    paper_nx, paper_ny = (round(v / lat.cell_size) for v in outline)  # the paper's 250 x 70 grid
    mem = loc.memory_bytes()
    benchmark.extra_info.update(
        map_cells=f"{grid.width} x {grid.height} at {grid.resolution} m",
        lattice=f"{lat.nx} x {lat.ny} cells of {lat.cell_size} m, {lat.n_cells} free",
        headings=loc.n_headings,
        states=lat.n_cells * loc.n_headings,
        beams=n_beams,
        operations=loc.last_operation_count,  # free cells x headings x beams, as evaluated
        operations_paper_grid=paper_nx * paper_ny * loc.n_headings * n_beams,  # Nx*Ny*Ntheta*Ndata
        table_directions=loc.table.n_directions,
        table_memory_bytes=mem["table"],
        belief_memory_bytes=mem["belief"],
        table_build_seconds=round(build_s, 3),
        predict_seconds=round(predict_s, 4),
        estimate_seconds=round(estimate_s, 4),
        best_state_error_m=round(err_xy, 4),
        best_state_heading_error_deg=round(math.degrees(err_h), 3),
    )
    stats = getattr(benchmark, "stats", None)
    if stats is not None:
        benchmark.extra_info["ns_per_evaluation"] = round(stats.stats.median / loc.last_operation_count * 1e9, 3)
    record(f"markov update: {lat.n_cells} cells x {loc.n_headings} headings x {n_beams} beams")
