"""The angle histogram of paper 000 (stack/grid/histogram.py), its reference tables
(stack/grid/histogram_tables.py), the grid belief (stack/grid/belief.py) and the two
localizers `angle_histogram` and `sfml` (stack/grid/angle_histogram.py).

Synthetic data throughout: points and scans generated here (analytic ray casting against
a few walls), or a small occupancy grid built here with scans rendered by `cast_rays`.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from stack.core.modes import ModeRule
from stack.grid.belief import GridBelief, _blur_heading, _blur_xy, _gaussian_kernel
from stack.grid.histogram import (angle_histogram, box_sum, fold_heading, folded_histogram, part_lengths,
                                  pieces_from_points, scan_pieces, valid_beams)
from stack.grid.lattice_fans import (ScanGeometry, build_state_grid, cast_lattice_fans, fan_angles, fan_layout,
                                     fan_origins, window_min, window_sums)
from stack.localizer import StackConfigError
from stack.registry import create_localizer, methods
from stack.maps import OccupancyGrid, cast_rays
from stack.msgs import Header, LaserScan, Time

DEG = math.pi / 180
SICK = dict(angle_min=-90 * DEG, increment=0.5 * DEG, beams=361, range_max=4.0)  # KARA's laser (FACTS.md)


def wrap(a):
    return (a + math.pi) % (2 * math.pi) - math.pi


def wrap90(a):
    return (a + math.pi / 4) % (math.pi / 2) - math.pi / 4


def polyline_points(corners, spacing=0.01):
    """Points every `spacing` m along the polyline through `corners`, in order."""
    pts = []
    for a, b in zip(corners[:-1], corners[1:], strict=True):
        a, b = np.asarray(a, float), np.asarray(b, float)
        n = max(1, int(round(np.linalg.norm(b - a) / spacing)))
        pts.append(a + (b - a) * np.linspace(0, 1, n, endpoint=False)[:, None])
    pts.append(np.asarray(corners[-1], float)[None])
    return np.concatenate(pts)


def make_scan(ranges, angle_min=SICK["angle_min"], increment=SICK["increment"], range_max=SICK["range_max"],
              stamp=0.0):
    ranges = np.asarray(ranges, dtype=np.float32)
    return LaserScan(Header(Time.from_seconds(stamp), "laser_link"), angle_min,
                     angle_min + increment * (len(ranges) - 1), increment, 0.0, 0.1, 0.1, range_max, ranges)


def room_scan(pose, walls, noise=0.0, rng=None, **sick):
    """Analytic scan of line segments `walls` [((x0, y0), (x1, y1)), ...] from pose (x, y, yaw)."""
    p = {**SICK, **sick}
    angles = pose[2] + p["angle_min"] + p["increment"] * np.arange(p["beams"])
    d = np.column_stack([np.cos(angles), np.sin(angles)])
    o = np.asarray(pose[:2], float)
    best = np.full(len(angles), np.inf)
    for a, b in walls:
        a, b = np.asarray(a, float), np.asarray(b, float)
        e = b - a
        den = d[:, 0] * (-e[1]) - d[:, 1] * (-e[0])
        with np.errstate(divide="ignore", invalid="ignore"):
            t = ((a - o)[0] * (-e[1]) - (a - o)[1] * (-e[0])) / den
            s = (d[:, 0] * (a - o)[1] - d[:, 1] * (a - o)[0]) / den
        hit = (np.abs(den) > 1e-12) & (t > 0) & (s >= 0) & (s <= 1)
        best = np.where(hit & (t < best), t, best)
    if noise:
        best = best + rng.normal(0, noise, best.shape)
    best[best >= p["range_max"]] = np.inf
    return make_scan(best, p["angle_min"], p["increment"], p["range_max"])


def rectangle(x0, y0, x1, y1):
    return [((x0, y0), (x1, y0)), ((x1, y0), (x1, y1)), ((x1, y1), (x0, y1)), ((x0, y1), (x0, y0))]


# ---------------------------------------------------------------------------- the histogram
def test_l_shaped_room_histogram_has_two_peaks_90_degrees_apart_with_the_wall_lengths():
    # the inside corner of an L-shaped room seen in scan order: a 3 m wall going north,
    # then a 4 m wall going west
    pts = polyline_points([(3.0, -2.0), (3.0, 1.0), (-1.0, 1.0)])
    vectors = pieces_from_points(pts, np.ones(len(pts) - 1, bool), jump_distance=0.2, half_window=0)
    v = np.asarray(vectors)
    hist = angle_histogram(np.mod(np.arctan2(v[:, 1], v[:, 0]), 2 * math.pi), np.hypot(v[:, 0], v[:, 1]), 360)
    top = np.argsort(hist)[::-1][:2]
    assert sorted(top.tolist()) == [90, 180]
    assert abs((top[0] - top[1]) % 360) in (90, 270)
    assert hist[90] == pytest.approx(3.0, abs=1e-6) and hist[180] == pytest.approx(4.0, abs=1e-6)
    assert hist.sum() == pytest.approx(7.0, abs=1e-6)  # nothing else


def test_l_shaped_room_from_a_noisy_scan_keeps_the_wall_lengths():
    """The same from a noisy SICK scan of an L-shaped room: the low-pass filtered histogram's
    peaks are 90 degrees apart, and SFML's projected part lengths are the visible walls'."""
    # L-shaped room: the robot at the origin looking north-east into the corner (3, 2)
    walls = [((3.0, -3.5), (3.0, 2.0)), ((3.0, 2.0), (-3.5, 2.0))]
    rng = np.random.default_rng(0)
    scan = room_scan((0.0, 0.0, 45 * DEG), walls, noise=0.005, rng=rng, range_max=8.0)
    pieces = scan_pieces(scan, jump_distance=0.2, half_window=3)
    boxed = box_sum(angle_histogram(pieces.directions, pieces.lengths, 90), 1)  # 4 degree bins
    first = int(np.argmax(boxed))
    rest = boxed.copy()
    rest[[(first + d) % 90 for d in range(-3, 4)]] = 0  # the first peak's bins
    second = int(np.argmax(rest))
    # the walls run at 90 and 180 deg in the map, 45 and 135 deg seen from the robot
    assert sorted([first * 4, second * 4]) == [pytest.approx(45, abs=4), pytest.approx(135, abs=4)]
    assert rest[second] > 0.5 * boxed[first]
    # the FOV (yaw 45 +- 90 deg) sees the east wall from y = -3 (ray at -45 deg) up to the
    # corner, and the north wall from the corner to x = -2 (ray at 135 deg)
    visible_east, visible_north = 2.0 + 3.0, 3.0 + 2.0
    fold = fold_heading(pieces.directions, pieces.lengths, 22)
    parts = part_lengths(pieces.raw_vectors, fold.direction)
    got = sorted(parts[parts > 0.5].tolist())
    assert got == pytest.approx(sorted([visible_east, visible_north]), abs=0.05)


def test_folded_histogram_finds_the_heading_within_one_bin_for_a_rotated_scan():
    rng = np.random.default_rng(1)
    walls = rectangle(-2.0, -1.5, 2.5, 1.8)
    for yaw_deg in (0.0, 7.3, 23.7, 41.0, 58.2, 133.9, -101.4):
        yaw = yaw_deg * DEG
        scan = room_scan((0.3, 0.2, yaw), walls, noise=0.005, rng=rng)
        pieces = scan_pieces(scan, jump_distance=0.2, half_window=2)
        n_bins = 22  # about 4 degree bins (90 / 22)
        hist = folded_histogram(pieces.directions, pieces.lengths, n_bins)
        expected = wrap90(-yaw)  # the walls' direction seen from the robot, modulo 90 deg
        bin_width = math.pi / 2 / n_bins
        peak = int(np.argmax(box_sum(hist, 1)))
        assert abs(wrap90(peak * bin_width - expected)) <= bin_width, yaw_deg
        fold = fold_heading(pieces.directions, pieces.lengths, n_bins)
        assert abs(wrap90(fold.direction - expected)) <= bin_width, yaw_deg
        assert abs(wrap90(fold.direction - expected)) < 1.0 * DEG  # the fitted direction is finer


def test_max_range_nan_and_too_close_beams_are_left_out():
    ranges = np.full(361, 2.0)
    ranges[100:140] = np.inf  # no return (REP 117)
    ranges[200] = np.nan
    ranges[201] = -np.inf  # too close
    ranges[250:260] = 4.0  # a driver that reports range_max for 'no return'
    keep = valid_beams(ranges, 0.1, 4.0)
    assert keep.sum() == 361 - 40 - 2 - 10
    scan = make_scan(ranges)
    pieces = scan_pieces(scan, jump_distance=0.2, half_window=0)
    assert pieces.kept_beams == keep.sum()
    # a circle of radius 2 m: the pieces are chords of the kept arcs only; no piece spans a
    # dropped beam, and the max-range arc contributes nothing
    step = 2 * 2.0 * math.sin(SICK["increment"] / 2)
    n_pieces = (100 - 1) + (200 - 140 - 1) + (250 - 202 - 1) + (361 - 260 - 1)
    assert len(pieces.vectors) == n_pieces
    assert pieces.lengths == pytest.approx(np.full(n_pieces, step), rel=1e-6)
    assert pieces.min_range == pytest.approx(2.0)
    # nothing kept: no pieces, and the minimum range is the range limit
    empty = scan_pieces(make_scan(np.full(361, np.inf)), jump_distance=0.2, half_window=2)
    assert len(empty.vectors) == 0 and empty.min_range == 4.0


def test_a_jump_between_surfaces_is_not_a_piece():
    ranges = np.where(np.arange(361) < 180, 1.0, 3.0)  # two arcs, 2 m apart at beam 180
    pieces = scan_pieces(make_scan(ranges), jump_distance=0.2, half_window=0)
    assert len(pieces.vectors) == 359 and pieces.lengths.max() < 0.03


def test_low_pass_filter_keeps_a_straight_wall_and_its_length():
    rng = np.random.default_rng(2)
    walls = [((1.5, -4.0), (1.5, 4.0))]
    scan = room_scan((0.0, 0.0, 0.0), walls, noise=0.005, rng=rng)
    raw = scan_pieces(scan, jump_distance=0.2, half_window=0)
    smooth = scan_pieces(scan, jump_distance=0.2, half_window=3)
    # the wall from the first to the last beam that returns (about 2 sqrt(4^2 - 1.5^2) m,
    # less the beam spacing at the range limit)
    clean = room_scan((0.0, 0.0, 0.0), walls)
    r = clean.ranges.astype(float)
    y = (r * np.sin(clean.angles()))[np.isfinite(r)]
    true_len = y.max() - y.min()
    # filtered pieces point along the wall (north) far more tightly than raw ones
    assert np.std(wrap(smooth.directions - math.pi / 2)) < 0.5 * np.std(wrap(raw.directions - math.pi / 2))
    hist = angle_histogram(smooth.directions, smooth.lengths, 90)  # 4 degree bins
    assert hist[20:26].sum() == pytest.approx(true_len, rel=0.03)  # 80 to 100 deg: the wall
    assert part_lengths(raw.raw_vectors, 0.0)[1] == pytest.approx(true_len, rel=0.01)


# ---------------------------------------------------------------------------- a small map
@pytest.fixture(scope="module")
def small_map() -> OccupancyGrid:
    """An 8 m x 5 m room at 5 cm with a cabinet, a pillar and a wall stub (not symmetric)."""
    res = 0.05
    w, h = int(9.0 / res), int(6.0 / res)  # 0.5 m border
    occ = np.zeros((h, w), bool)

    def box(x0, y0, x1, y1):
        occ[int(round((y0 + 0.5) / res)):int(round((y1 + 0.5) / res)),
            int(round((x0 + 0.5) / res)):int(round((x1 + 0.5) / res))] = True

    box(-0.2, -0.2, 8.2, 0.0)
    box(-0.2, 5.0, 8.2, 5.2)
    box(-0.2, -0.2, 0.0, 5.2)
    box(8.0, -0.2, 8.2, 5.2)
    box(1.0, 4.4, 2.6, 5.0)  # cabinet on the north wall
    box(5.2, 0.0, 5.6, 0.4)  # pillar on the south wall
    box(6.5, 3.0, 8.0, 3.2)  # wall stub from the east wall
    free = np.zeros_like(occ)
    free[int(0.5 / res):int(5.5 / res), int(0.5 / res):int(8.5 / res)] = True
    return OccupancyGrid.from_occupied(occ, free & ~occ, res, (-0.5, -0.5, 0.0))


def sick_scan(grid, base, laser=(0.0, 0.0), noise=0.0, rng=None, stamp=0.0):
    x, y, yaw = base
    lx, ly = x + math.cos(yaw) * laser[0] - math.sin(yaw) * laser[1], y + math.sin(yaw) * laser[0] + math.cos(yaw) * laser[1]
    angles = SICK["angle_min"] + SICK["increment"] * np.arange(SICK["beams"])
    r = cast_rays(grid, np.array([[lx, ly, yaw]]), angles, SICK["range_max"])[0]
    if noise:
        r = np.where(np.isfinite(r), r + rng.normal(0, noise, r.shape), r)
        r[r >= SICK["range_max"]] = np.inf
    return make_scan(r, stamp=stamp)


def test_lattice_fans_agree_with_cast_rays(small_map):
    sg = build_state_grid(small_map, 0.1, 90)
    assert (sg.nx, sg.ny, sg.x0, sg.y0) == (80, 50, 0.0, 0.0)
    geo = ScanGeometry(SICK["angle_min"], SICK["increment"], SICK["beams"], SICK["range_max"])
    angles = fan_angles(sg, fan_layout(sg, geo))
    fans = cast_lattice_fans(small_map, sg, angles, SICK["range_max"])
    xs, ys = fan_origins(sg, small_map)
    rng = np.random.default_rng(3)
    i, j = rng.integers(0, sg.nx, 60), rng.integers(0, sg.ny, 60)
    slow = cast_rays(small_map, np.column_stack([xs[i], ys[j], np.zeros(60)]), angles, SICK["range_max"])
    fast = fans[:, j, i].T.astype(np.float64)
    assert np.array_equal(np.isfinite(slow), np.isfinite(fast))
    both = np.isfinite(slow)
    assert np.abs(slow[both] - fast[both]).max() < 1e-5


def test_window_sums_and_minima_are_the_blocks_a_heading_sees():
    rng = np.random.default_rng(4)
    blocks = rng.random((12, 3))

    class L:  # a layout: heading k sees blocks k-2 .. k+2
        block_offset, window_blocks = -2, 5

    sums, mins = window_sums(blocks, L), window_min(blocks, L)
    for k in range(12):
        idx = [(k + o) % 12 for o in range(-2, 3)]
        assert sums[k] == pytest.approx(blocks[idx].sum(axis=0))
        assert mins[k] == pytest.approx(blocks[idx].min(axis=0))


def test_a_cell_size_that_is_no_whole_multiple_of_the_map_coarsens_the_map(small_map):
    # 12 cm cells on a 5 cm map: the tables are built on the map coarsened to 6 cm
    loc = create_localizer("sfml", small_map, {"cell_size": 0.12}, np.random.default_rng(0))
    assert loc.grid.resolution == pytest.approx(0.06) and loc.sg.f == 2
    with pytest.raises(StackConfigError, match="map_resolution: cell_size 0.12 m is not a whole multiple"):
        create_localizer("sfml", small_map, {"cell_size": 0.12, "map_resolution": 0.07}, np.random.default_rng(0))
    with pytest.raises(StackConfigError, match="map_resolution: 0.03 m is finer than the map"):
        create_localizer("sfml", small_map, {"cell_size": 0.12, "map_resolution": 0.03}, np.random.default_rng(0))


# ---------------------------------------------------------------------------- the belief
def test_blurs_equal_a_plain_convolution():
    rng = np.random.default_rng(5)
    p = rng.random((6, 5, 7))
    k = _gaussian_kernel(0.8)
    r = len(k) // 2

    def conv(a, axis, circular):
        out = np.zeros_like(a)
        n = a.shape[axis]
        for t in range(-r, r + 1):
            shifted = np.roll(a, t, axis=axis)
            if not circular and t:
                idx = [slice(None)] * 3
                idx[axis] = slice(0, t) if t > 0 else slice(n + t, n)
                shifted[tuple(idx)] = 0
            out += k[r + t] * shifted
        return out

    # the blurs work in place (no copy of the belief): given copies here
    assert np.allclose(_blur_xy(p.copy(), k), conv(conv(p, 2, False), 1, False))
    assert np.allclose(_blur_heading(p.copy(), k), conv(p, 0, True))


def test_prediction_shifts_each_heading_slice_along_its_heading(small_map):
    sg = build_state_grid(small_map, 0.1, 4)  # headings 0, 90, 180, 270 deg
    b = GridBelief(sg)
    b.p[:] = 0.0
    b.p[:, 25, 40] = 1.0
    b._renormalise_all()
    b.predict(0.1, 0.0, 0.0, 0.0, 0.0)  # one cell forward
    prob = b.probability()
    assert prob[0, 25, 41] == pytest.approx(0.25) and prob[1, 26, 40] == pytest.approx(0.25)
    assert prob[2, 25, 39] == pytest.approx(0.25) and prob[3, 24, 40] == pytest.approx(0.25)
    b.predict(0.04, 0.0, 0.0, 0.0, 0.0)  # less than half a cell: kept as the slices' remainder
    assert b.probability()[0, 25, 41] == pytest.approx(0.25)
    b.predict(0.02, 0.0, 0.0, 0.0, 0.0)  # now 0.06 m in all: the next cell
    assert b.probability()[0, 25, 42] == pytest.approx(0.25)
    b.predict(0.0, 0.0, math.pi / 2, 0.0, 0.0)  # a quarter turn rolls the headings
    assert b.probability()[1, 25, 42] == pytest.approx(0.25)
    assert b.probability().sum() == pytest.approx(1.0)


def test_modes_count_separate_blobs_and_headings(small_map):
    sg = build_state_grid(small_map, 0.1, 90)
    b = GridBelief(sg)
    rule = ModeRule(fraction=0.1, separation=0.3, heading_gap=12 * DEG, max_extent=0.6)
    b.p[:] = 0.0
    b.p[10, 20, 20] = 1.0
    b.p[10, 20, 21] = 0.5
    b._renormalise_all()
    assert b.summary(rule).hypotheses == 1
    b.p[10, 30, 60] = 0.8  # a second place
    b._renormalise_all()
    assert b.summary(rule).hypotheses == 2
    b.p[55, 20, 20] = 0.9  # the first place with a second heading, 180 deg away
    b._renormalise_all()
    assert b.summary(rule).hypotheses == 3
    b.set_uniform()  # everything: a region, not a position
    assert b.summary(rule).hypotheses >= 2


# ---------------------------------------------------------------------------- the localizers
def test_both_methods_are_registered():
    assert {"angle_histogram", "sfml"} <= set(methods())


@pytest.mark.parametrize("method,params,match", [
    ("sfml", {"cell_sizee": 0.1}, "stack.params.cell_sizee: unknown parameter for method 'sfml'"),
    ("sfml", {"cell_size": "0.1"}, "cell_size: must be a number"),
    ("sfml", {"cell_size": -0.1}, "cell_size: must be a positive number"),
    ("sfml", {"heading_step_deg": 7.0}, "heading_step_deg: must be a divisor of 360"),
    ("sfml", {"heading_window_deg": 50.0}, "heading_window_deg: must be in"),
    ("sfml", {"likelihood_floor": 0.0}, "likelihood_floor"),
    ("sfml", {"sigma_min_range": 0.0}, "sigma_min_range"),
    ("sfml", {"lowpass_half_window": 2.5}, "lowpass_half_window: must be an integer"),
    ("sfml", {"peaks": 4}, "unknown"),  # a basic-method parameter
    ("angle_histogram", {"peaks": 0}, "peaks"),
    ("angle_histogram", {"heading_window_deg": 10.0}, "unknown"),  # an SFML parameter
    ("angle_histogram", {"alpha1": -0.1}, "alpha1"),
    ("sfml", {"min_travel_angle": -0.1}, "min_travel_angle: must be a number >= 0"),
    ("sfml", {"update_min_a": 0.1}, "update_min_a: unknown parameter"),  # nav2's key, not the grid's
])
def test_parameters_are_validated(small_map, method, params, match):
    with pytest.raises(StackConfigError, match=match):
        create_localizer(method, small_map, params, np.random.default_rng(0))


@pytest.fixture(scope="module")
def sfml(small_map):
    loc = create_localizer("sfml", small_map, {"laser_x": 0.18}, np.random.default_rng(0))
    return loc


def test_sfml_reduced_update_keeps_the_true_state(small_map, sfml):
    truth = (2.33, 2.06, 27.0 * DEG)  # off the cell centres and off the heading steps
    rng = np.random.default_rng(6)
    scan = sick_scan(small_map, truth, laser=(0.18, 0.0), noise=0.005, rng=rng)
    sfml.initialize(None)
    sfml.update(scan)
    sg = sfml.sg
    k_true = int(round(truth[2] / sg.step)) % sg.n_theta
    kept = set()
    for _, a, b in sfml.window_slices(sfml._histogram_heading(sfml._fold)):
        kept.update(range(a, b))
    assert len(kept) == 20  # 4 copies x (2 * floor(10 / 4) + 1), paper sec. 4.2
    assert k_true in kept
    assert sfml.last_update.operations == sg.nx * sg.ny * 20 * 5
    prob = sfml.belief.probability()
    i, j = int(truth[0] / sg.cell), int(truth[1] / sg.cell)
    near = prob[[(k_true + d) % sg.n_theta for d in (-1, 0, 1)], j - 1:j + 2, i - 1:i + 2].max()
    # after one scan the true state keeps a high weight: among the best states of the map
    assert near >= 0.1 * prob.max()
    assert (prob > near).sum() < 0.001 * prob.size
    # the states outside the window got the floor, relative to the best state
    outside = [k for k in range(sg.n_theta) if k not in kept]
    assert prob[outside].max() <= sfml.params["likelihood_floor"] * prob.max() * 1.0001


def test_sfml_localizes_globally_while_turning_on_the_spot(small_map, sfml):
    truth = (5.03, 2.47, 0.0)
    rng = np.random.default_rng(7)
    sfml.initialize(None)
    for n in range(45):  # 180 degrees in 4 degree steps, as the odometry would report them
        yaw = truth[2] + n * 4 * DEG + 0.7 * DEG
        if n:
            sfml._predict((0.0, 0.0, 4 * DEG))
        sfml.update(sick_scan(small_map, (truth[0], truth[1], yaw), laser=(0.18, 0.0), noise=0.005, rng=rng))
    est = sfml.estimate(Time())
    x, y, yaw_est = est.pose.pose.xyyaw()
    assert est.hypotheses == 1
    assert math.hypot(x - truth[0], y - truth[1]) < 0.1
    assert abs(wrap(yaw_est - (truth[2] + 44 * 4 * DEG + 0.7 * DEG))) < 1.0 * DEG
    assert est.best_probability > 0.5
    cov = np.asarray(est.pose.covariance).reshape(6, 6)
    assert 0 < cov[0, 0] < 0.01 and 0 < cov[5, 5] < (4 * DEG) ** 2


def test_basic_method_localizes_a_moving_robot(small_map):
    loc = create_localizer("angle_histogram", small_map, {"laser_x": 0.18, "sigma_length": 0.1},
                           np.random.default_rng(0))
    loc.initialize(None)
    rng = np.random.default_rng(8)
    x, y, yaw = 1.2, 2.1, 0.3 * DEG
    for n in range(20):  # 4 m east in 20 cm steps
        if n:
            loc._predict((0.2, 0.0, 0.0))
            x += 0.2
        loc.update(sick_scan(small_map, (x, y, yaw), laser=(0.18, 0.0), noise=0.005, rng=rng))
    est = loc.estimate(Time())
    ex, ey, eyaw = est.pose.pose.xyyaw()
    assert est.hypotheses == 1
    assert math.hypot(ex - x, ey - y) <= 0.2  # one cell
    assert abs(wrap(eyaw - yaw)) < 2 * DEG
    assert loc.last_update.operations == loc.sg.nx * loc.sg.ny * 360 * 4


def test_on_scan_gates_updates_on_odometry_and_extrapolates_to_the_scan(small_map, sfml):
    from stack.msgs import Odometry, Pose, PoseWithCovariance, Twist, TwistWithCovariance, Vector3
    sfml.initialize(None)

    def odom(t, yaw, w):
        return Odometry(Header(Time.from_seconds(t), "odom"), "base_footprint",
                        PoseWithCovariance(Pose.from_xyyaw(0.0, 0.0, yaw)),
                        TwistWithCovariance(Twist(Vector3(), Vector3(0, 0, w))))

    truth = (5.03, 2.47)
    sfml.on_odometry(odom(0.0, 0.0, 0.0))
    first = sfml.on_scan(sick_scan(small_map, (*truth, 0.0), laser=(0.18, 0.0), stamp=0.0))
    assert first is not None  # the first scan always updates
    assert sfml.on_scan(sick_scan(small_map, (*truth, 0.0), laser=(0.18, 0.0), stamp=0.05)) is None  # no motion
    sfml.on_odometry(odom(0.1, 2 * DEG, 0.5))  # turning at 0.5 rad/s
    # min_travel_angle defaults to the heading step (4 deg). Extrapolated with the odometry's
    # twist to the scan's stamp, the robot has turned 2 deg + 0.05 s x 0.5 rad/s = 3.4 deg at
    # 0.15 s (no update yet) and 2 deg + 0.1 s x 0.5 rad/s = 4.9 deg at 0.2 s
    assert sfml.on_scan(sick_scan(small_map, (*truth, 3.4 * DEG), laser=(0.18, 0.0), stamp=0.15)) is None
    est = sfml.on_scan(sick_scan(small_map, (*truth, 4.9 * DEG), laser=(0.18, 0.0), stamp=0.2))
    assert est is not None and est.stamp == Time.from_seconds(0.2)


def test_tables_are_cached_per_map_and_parameters(small_map, sfml):
    scan = sick_scan(small_map, (5.0, 2.5, 0.0), laser=(0.18, 0.0))
    sfml.prepare(scan)
    again = create_localizer("sfml", small_map, {"laser_x": 0.18}, np.random.default_rng(1))
    again.prepare(scan)
    assert again.table is sfml.table
    other = create_localizer("sfml", small_map, {"laser_x": 0.18, "jump_distance": 0.3}, np.random.default_rng(1))
    other.prepare(scan)
    assert other.table is not sfml.table
    # 5 features + the constant of the Gaussian exponent per state, float32
    assert sfml.table_bytes == sfml.sg.nx * sfml.sg.ny * sfml.sg.n_theta * 6 * 4


def test_the_laser_mount_comes_from_tf_static_unless_the_parameters_give_it(small_map):
    loc = create_localizer("sfml", small_map, {}, np.random.default_rng(0))
    loc.on_static_transform("base_footprint", "laser_link", 0.18, 0.0, 0.0)
    loc.on_static_transform("base_footprint", "camera_link", 0.1, 0.0, 0.3)  # not the laser
    assert loc.laser.pose == (0.18, 0.0, 0.0)
    given = create_localizer("sfml", small_map, {"laser_x": 0.1}, np.random.default_rng(0))
    given.on_static_transform("base_footprint", "laser_link", 0.18, 0.0, 0.0)
    assert given.laser.pose == (0.1, 0.0, 0.0)


def test_run_metrics_after_convergence_and_the_best_probability():
    """The per-axis and heading metrics the paper-000 scenarios check (harness/scenario/metrics.py)."""
    from harness.scenario.metrics import RunRecord, Sample, run_metrics

    def sample(i, ex, ey, eh_deg, hyp, pb):
        return Sample(time=float(i), travelled=0.1 * i, true_pose=(1.0, 2.0, 0.0), true_floor=1,
                      estimate=(1.0 + ex, 2.0 + ey, math.radians(eh_deg)), position_std=0.01, hypotheses=hyp,
                      update_seconds=0.001, best_probability=pb)

    record = RunRecord(samples=[sample(0, 3.0, 1.0, 90.0, 3, 0.01), sample(1, 0.02, -0.04, -0.5, 1, 0.6),
                                sample(2, -0.06, 0.02, 1.5, 1, 0.93)])
    m = run_metrics(record, 0.05, math.radians(0.5))
    assert m["convergence_iterations"] == 2
    assert m["mean_x_error_after_convergence"] == pytest.approx(0.04)
    assert m["mean_y_error_after_convergence"] == pytest.approx(0.03)
    assert m["mean_heading_error_after_convergence"] == pytest.approx(1.0)
    assert m["max_heading_error_after_convergence"] == pytest.approx(1.5)
    assert m["final_best_probability"] == pytest.approx(0.93)
    record.samples = [dataclasses_replace(s, best_probability=None) for s in record.samples]
    assert "final_best_probability" not in run_metrics(record, 0.05, math.radians(0.5))


def dataclasses_replace(obj, **changes):
    import dataclasses
    return dataclasses.replace(obj, **changes)
