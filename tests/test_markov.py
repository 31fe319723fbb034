"""Full grid Markov localization (stack/grid/markov.py) and its expected-range table
(stack/maps/expected_ranges.py), on small synthetic maps with scans rendered by cast_rays."""

from __future__ import annotations

import math

import numpy as np
import pytest

from stack.localizer import StackConfigError
from stack.registry import create_localizer, methods
from stack.maps import OccupancyGrid, cast_rays
from stack.maps.expected_ranges import (beam_direction_offsets, clear_memory_cache, direction_subdivision,
                                        expected_range_table, state_lattice)
from stack.grid.markov import GridMarkov, usable_beams
from stack.msgs import Header, LaserScan, Odometry, Pose, PoseWithCovariance, Time, TwistWithCovariance

MAP_RES = 0.05  # the runner hands the stack 5 cm maps; the Markov lattice is coarser
CELL = 0.10
STEP_DEG = 4.0
SICK = dict(angle_min=-math.pi / 2, angle_increment=math.radians(0.5), n=361, range_min=0.1, range_max=4.0)
RPLIDAR = dict(angle_min=-math.pi, angle_increment=2 * math.pi / 800, n=800, range_min=0.15, range_max=8.0)


def room_grid() -> OccupancyGrid:
    """A 4.0 x 3.0 m room (5 cm cells, 0.5 m unknown margin) with an L-shaped cabinet, a
    pillar and a wall stub: no symmetry, so one pose explains a scan."""
    w, h = int(5.0 / MAP_RES), int(4.0 / MAP_RES)
    occ = np.zeros((h, w), dtype=bool)
    free = np.zeros((h, w), dtype=bool)

    def box(x0, y0, x1, y1, mask=occ):
        mask[int(round(y0 / MAP_RES)):int(round(y1 / MAP_RES)), int(round(x0 / MAP_RES)):int(round(x1 / MAP_RES))] = True

    box(0.5, 0.5, 4.5, 3.5, free)
    box(0.4, 0.4, 4.6, 0.5), box(0.4, 3.5, 4.6, 3.6), box(0.4, 0.4, 0.5, 3.6), box(4.5, 0.4, 4.6, 3.6)
    box(0.5, 2.9, 1.6, 3.5), box(0.5, 2.3, 0.9, 2.9)  # L-shaped cabinet, north-west
    box(3.3, 1.4, 3.6, 1.7)  # pillar
    box(2.4, 0.5, 2.5, 1.1)  # wall stub on the south wall
    free &= ~occ
    return OccupancyGrid.from_occupied(occ, free, MAP_RES, (-0.5, -0.5, 0.0))


def make_scan(grid, laser_pose, sensor=SICK, noise=0.0, rng=None, stamp=0.0) -> LaserScan:
    angles = sensor["angle_min"] + sensor["angle_increment"] * np.arange(sensor["n"])
    r = cast_rays(grid, np.array([laser_pose], dtype=float), angles, sensor["range_max"])[0]
    if noise:
        hit = np.isfinite(r)
        r[hit] += rng.normal(0.0, noise, hit.sum())
        r[hit & (r >= sensor["range_max"])] = np.inf
    return LaserScan(Header(Time.from_seconds(stamp), "laser_link"), sensor["angle_min"],
                     sensor["angle_min"] + (sensor["n"] - 1) * sensor["angle_increment"], sensor["angle_increment"],
                     0.0, 0.1, sensor["range_min"], sensor["range_max"], r.astype(np.float32))


def odometry(pose, stamp=0.0) -> Odometry:
    return Odometry(Header(Time.from_seconds(stamp), "odom"), "base_footprint",
                    PoseWithCovariance(Pose.from_xyyaw(*pose)), TwistWithCovariance())


def markov(grid, **params) -> GridMarkov:
    return create_localizer("markov", grid, params, np.random.default_rng(0))


def state_pose(loc: GridMarkov, cell_index: int, heading_index: int):
    x, y = loc.lattice.centres()[cell_index]
    return (float(x), float(y), heading_index * loc.heading_step)


def wrapped(a):
    return abs(math.atan2(math.sin(a), math.cos(a)))


@pytest.fixture(scope="module")
def grid():
    return room_grid()


# ---------------------------------------------------------------------- table
def test_registered():
    assert "markov" in methods()


def test_lattice_covers_free_cells_only(grid):
    lat = state_lattice(grid, CELL)
    centres = lat.centres()
    assert lat.n_cells > 500
    assert grid.is_free(grid.world_to_cell(centres)).all()
    assert lat.free.sum() == lat.n_cells
    # the cabinet's cells are not states
    assert not lat.free[lat.cell_of([1.0, 3.2])[1], lat.cell_of([1.0, 3.2])[0]]


@pytest.mark.parametrize("sensor", [SICK, RPLIDAR], ids=["sick180", "rplidar360"])
def test_expected_range_table_equals_cast_rays(grid, sensor):
    step = math.radians(STEP_DEG)
    angles = sensor["angle_min"] + sensor["angle_increment"] * np.arange(sensor["n"])
    tol = math.radians(0.25)
    k = direction_subdivision(angles, step, tol)
    table = expected_range_table(grid, CELL, 90 * k, sensor["range_max"], 0.01)
    rng = np.random.default_rng(1)
    cells = rng.integers(0, table.lattice.n_cells, 40)
    headings = rng.integers(0, 90, 40)
    beams = rng.integers(0, sensor["n"], 40)
    offsets = beam_direction_offsets(angles[beams], table.direction_step)
    got = table.ranges(cells, headings * k + offsets)
    centres = table.lattice.centres()[cells]
    # direct: the ray from the cell centre at heading h + the (table-rounded) beam direction
    direct = np.array([cast_rays(grid, np.array([[cx, cy, h * step]]), [o * table.direction_step],
                                 sensor["range_max"])[0, 0]
                       for (cx, cy), h, o in zip(centres, headings, offsets, strict=True)])
    assert np.array_equal(np.isinf(got), np.isinf(direct))
    fin = np.isfinite(direct)
    assert np.abs(got[fin] - direct[fin]).max() <= 0.005 + 1e-9  # the 1 cm codes
    assert np.abs(angles[beams] - offsets * table.direction_step).max() <= tol + 1e-12
    if sensor is SICK:  # 0.5 degree beams from -90 degrees at 4 degree headings: exact, k = 8
        assert k == 8 and np.allclose(angles, beam_direction_offsets(angles, table.direction_step)
                                      * table.direction_step, atol=1e-9)


def test_table_cache_and_memory(grid, tmp_path):
    clear_memory_cache()
    a = expected_range_table(grid, CELL, 90, 4.0, 0.01, cache_dir=tmp_path)
    assert expected_range_table(grid, CELL, 90, 4.0, 0.01) is a  # memory
    assert a.memory_bytes() >= a.codes.nbytes == 90 * a.lattice.n_cells * 2
    files = list(tmp_path.glob("expected_ranges_*.npz"))
    assert len(files) == 1 and a.key in files[0].name
    clear_memory_cache()
    b = expected_range_table(grid, CELL, 90, 4.0, 0.01, cache_dir=tmp_path)  # disk
    assert b is not a and np.array_equal(a.codes, b.codes)
    changed = OccupancyGrid(grid.data.copy(), grid.resolution, grid.origin)
    changed.data[40, 40] = 100
    assert expected_range_table(changed, CELL, 90, 4.0, 0.01).key != a.key  # keyed by map content
    assert expected_range_table(grid, CELL, 90, 3.0, 0.01).key != a.key  # and by parameters


# ---------------------------------------------------------------------- motion
def _delta_belief(loc, cell, heading):
    loc.initialize(None)
    loc.belief[:] = 0
    i, j = loc.lattice.cells[cell]
    loc.belief[heading, j, i] = 1.0


def _moments(loc):
    bel = loc.belief.astype(np.float64)
    pxy = bel.sum(axis=0)
    x, y = loc.lattice.x_centres()[None, :], loc.lattice.y_centres()[:, None]
    mx, my = (pxy * x).sum(), (pxy * y).sum()
    sx = math.sqrt((pxy * (x - mx) ** 2).sum())
    ph = bel.sum(axis=(1, 2))
    th = loc.headings
    mth = math.atan2((ph * np.sin(th)).sum(), (ph * np.cos(th)).sum())
    return mx, my, sx, mth


@pytest.mark.parametrize("heading_index", [0, 22, 50])
def test_motion_moves_delta_belief_by_the_commanded_motion(grid, heading_index):
    loc = markov(grid, alpha1=0.05, alpha2=0.05, alpha3=0.05, alpha4=0.05)
    cell = int(np.argmin(np.hypot(*(loc.lattice.centres() - [2.0, 1.8]).T)))
    _delta_belief(loc, cell, heading_index)
    x0, y0, th0 = state_pose(loc, cell, heading_index)
    move = (0.33, 0.07, 0.3)  # forward, left, turn: in the robot's frame
    loc.predict(move)
    mx, my, sx, mth = _moments(loc)
    c, s = math.cos(th0), math.sin(th0)
    assert math.hypot(mx - (x0 + c * move[0] - s * move[1]), my - (y0 + s * move[0] + c * move[1])) < CELL
    assert wrapped(mth - (th0 + move[2])) < loc.heading_step
    assert sx > 0.3 * CELL  # and spread
    assert loc.belief.sum() == pytest.approx(1.0, abs=1e-5)
    assert (loc.belief[:, ~loc.lattice.free] == 0).all()
    # more motion, more spread
    _delta_belief(loc, cell, heading_index)
    loc.predict((0.66, 0.14, 0.6))
    assert _moments(loc)[2] > sx


def test_motion_with_laser_mount_rotates_the_laser_about_the_base(grid):
    """Turning in place moves the laser (the state) on a circle around the base."""
    loc = markov(grid, laser_x=0.3, alpha1=0.0, alpha2=0.0, alpha3=0.0, alpha4=0.0)
    cell = int(np.argmin(np.hypot(*(loc.lattice.centres() - [2.0, 1.8]).T)))
    _delta_belief(loc, cell, 0)
    x0, y0, _ = state_pose(loc, cell, 0)
    loc.predict((0.0, 0.0, math.pi / 2))
    mx, my, _, mth = _moments(loc)  # base at (x0 - 0.3, y0): the laser ends at (x0 - 0.3, y0 + 0.3)
    assert math.hypot(mx - (x0 - 0.3), my - (y0 + 0.3)) < CELL
    assert wrapped(mth - math.pi / 2) < 1e-6


# ---------------------------------------------------------------------- sensor update
def test_update_makes_the_scanned_state_the_argmax(grid):
    loc = markov(grid)
    loc.initialize(None)
    cell = int(np.argmin(np.hypot(*(loc.lattice.centres() - [1.4, 1.1]).T)))
    heading = 17
    truth = state_pose(loc, cell, heading)
    est = loc.on_scan(make_scan(grid, truth))
    h, j, i = np.unravel_index(int(np.argmax(loc.belief)), loc.belief.shape)
    assert (h, i, j) == (heading, *loc.lattice.cells[cell])
    assert est.best_probability > 0.9
    assert est.hypotheses == 1
    x, y, yaw = est.pose.pose.xyyaw()
    assert math.hypot(x - truth[0], y - truth[1]) < CELL / 2 and wrapped(yaw - truth[2]) < loc.heading_step / 2
    cov = np.asarray(est.pose.covariance).reshape(6, 6)
    assert 0 < cov[0, 0] < CELL ** 2 and 0 < cov[5, 5] < loc.heading_step ** 2
    assert loc.last_operation_count == loc.lattice.n_cells * 90 * 361


def test_lookup_table_is_the_beam_mixture(grid):
    """The per-code lookup equals the hit/short/max/rand mixture evaluated directly."""
    loc = markov(grid)
    loc.initialize(None)
    scan = make_scan(grid, (1.43, 1.12, 0.7), noise=0.01, rng=np.random.default_rng(3))
    r = scan.ranges.copy()
    r[5], r[6] = np.inf, 0.05  # a max reading, and one below range_min (ignored)
    scan = LaserScan(**{**scan.__dict__, "ranges": r})
    beams = usable_beams(scan, None)
    loglik = loc.log_likelihood(scan, beams)
    table = loc.table
    p = loc.params
    rng = np.random.default_rng(4)
    for _ in range(20):
        c, h = int(rng.integers(table.lattice.n_cells)), int(rng.integers(90))
        x, y = table.lattice.centres()[c]
        exp_r = cast_rays(grid, np.array([[x, y, h * loc.heading_step]]), scan.angles()[beams.index], 4.0)[0]
        total = 0.0
        for z, mx, e in zip(beams.ranges, beams.is_max, exp_r, strict=True):
            sig, lam = p["beam_sigma_hit"], p["beam_lambda_short"]
            if mx:
                hit = 1.0 if math.isinf(e) else 0.5 * math.erfc((4.0 - e) / (sig * math.sqrt(2)))
                pz = p["beam_z_hit"] * hit + p["beam_z_max"]
            else:
                hit = 0.0 if math.isinf(e) else math.exp(-0.5 * ((z - e) / sig) ** 2) / (sig * math.sqrt(2 * math.pi))
                re = min(e, 4.0)
                short = lam * math.exp(-lam * z) / (1 - math.exp(-lam * re)) if z < re else 0.0
                pz = p["beam_z_hit"] * hit + p["beam_z_short"] * short + p["beam_z_rand"] / 4.0
            total += math.log(pz)
        # the table rounds expected ranges to 1 cm: per beam |d log p| <= 0.005 * |z - r| / sigma^2
        assert loglik[h, c] == pytest.approx(total, abs=0.02 * len(beams.ranges) * 0.005 / 0.04 + 1e-3)
    assert 6 not in beams.index and 5 in beams.index


def test_nan_and_inf_readings(grid):
    loc = markov(grid)
    loc.initialize(None)
    truth = (2.03, 1.57, 1.1)
    clean = make_scan(grid, truth)
    r = clean.ranges.copy()
    bad = np.arange(0, 361, 7)
    r[bad[::2]] = np.nan
    r[bad[1::2]] = -np.inf
    dirty = LaserScan(**{**clean.__dict__, "ranges": r})
    beams = usable_beams(dirty, None)
    assert not np.isin(bad, beams.index).any() and beams.index.size == 361 - bad.size
    keep = usable_beams(clean, None)
    keep = type(keep)(*(a[~np.isin(keep.index, bad)] for a in (keep.index, keep.ranges, keep.is_max)))
    assert np.array_equal(loc.log_likelihood(dirty), loc.log_likelihood(clean, keep))
    # +inf is a max-range reading, like a reading at range_max
    r2 = clean.ranges.copy()
    r2[100] = np.inf
    r3 = clean.ranges.copy()
    r3[100] = clean.range_max
    b2, b3 = usable_beams(LaserScan(**{**clean.__dict__, "ranges": r2}), None), \
        usable_beams(LaserScan(**{**clean.__dict__, "ranges": r3}), None)
    assert b2.is_max[100] and b3.is_max[100] and b2.ranges[100] == b3.ranges[100] == 4.0
    # a scan with no usable beam does not update
    before = loc.belief.copy()
    nothing = LaserScan(**{**clean.__dict__, "ranges": np.full(361, np.nan, dtype=np.float32)})
    assert loc.on_scan(nothing) is None
    assert np.array_equal(loc.belief, before)
    # the dirty scan still localizes
    est = loc.on_scan(dirty)
    x, y, yaw = est.pose.pose.xyyaw()
    assert math.hypot(x - truth[0], y - truth[1]) <= CELL and wrapped(yaw - truth[2]) <= loc.heading_step


# ---------------------------------------------------------------------- global localization
@pytest.mark.parametrize("sensor,mount", [(SICK, (0.18, 0.0)), (RPLIDAR, (0.0, 0.0))], ids=["kara", "kobuki"])
def test_global_localization_converges(grid, sensor, mount):
    """Uniform start, the robot turning in place: a few noisy scans localize it."""
    loc = markov(grid, laser_x=mount[0], laser_y=mount[1])
    loc.initialize(None)
    rng = np.random.default_rng(7)
    base = (2.87, 2.21, math.radians(-63.0))  # off the lattice and off the heading steps
    odom0 = (5.0, -1.0, 0.4)  # the odometry frame is anywhere
    estimates = []
    for step in range(6):
        yaw = base[2] + step * 0.25
        truth = (base[0], base[1], yaw)
        laser = (truth[0] + mount[0] * math.cos(yaw) - mount[1] * math.sin(yaw),
                 truth[1] + mount[0] * math.sin(yaw) + mount[1] * math.cos(yaw), yaw)
        loc.on_odometry(odometry((odom0[0], odom0[1], odom0[2] + step * 0.25), stamp=step))
        est = loc.on_scan(make_scan(grid, laser, sensor, noise=0.005, rng=rng, stamp=step))
        assert est is not None  # every 0.25 rad > min_travel_angle
        estimates.append(est)
    est = estimates[-1]
    assert est.hypotheses == 1
    x, y, yaw = est.pose.pose.xyyaw()
    assert math.hypot(x - truth[0], y - truth[1]) <= CELL
    assert wrapped(yaw - truth[2]) <= math.radians(STEP_DEG)
    # a scan right after without motion is not an update
    assert loc.on_scan(make_scan(grid, laser, sensor)) is None


def test_uniform_belief_is_not_a_hypothesis(grid):
    loc = markov(grid)
    loc.initialize(None)
    assert loc.count_modes() == 0


def test_initial_pose_gaussian(grid):
    loc = markov(grid, laser_x=0.18)
    cov = np.zeros((6, 6))
    cov[0, 0] = cov[1, 1] = 0.1 ** 2
    cov[5, 5] = math.radians(5) ** 2
    loc.initialize(PoseWithCovariance(Pose.from_xyyaw(2.0, 1.5, 0.5), cov.ravel()))
    est = loc.estimate(Time())
    x, y, yaw = est.pose.pose.xyyaw()
    assert math.hypot(x - 2.0, y - 1.5) <= CELL and wrapped(yaw - 0.5) <= math.radians(STEP_DEG)
    assert est.hypotheses == 1


# ---------------------------------------------------------------------- parameters
@pytest.mark.parametrize("params,named", [
    ({"beam_sigma_hitt": 0.2}, "beam_sigma_hitt"),
    ({"sigma_hit": 0.2}, "sigma_hit: unknown parameter for method 'markov' \\(did you mean 'beam_sigma_hit'"),
    ({"max_particles": 500}, "max_particles"),
    ({"heading_step_deg": 7.0}, "heading_step_deg"),
    ({"cell_size": -0.1}, "cell_size"),
    ({"max_beams": 2.5}, "max_beams"),
    ({"beam_z_rand": "a lot"}, "beam_z_rand: must be a number"),
    ({"beam_z_hit": 0.0, "beam_z_short": 0.0, "beam_z_max": 0.0, "beam_z_rand": 0.0}, "beam_z_hit"),
])
def test_bad_params_are_refused_naming_the_param(grid, params, named):
    with pytest.raises(StackConfigError, match=f"stack.params.{named}"):
        markov(grid, **params)


def test_max_beams_subsamples(grid):
    loc = markov(grid, max_beams=37)
    loc.initialize(None)
    scan = make_scan(grid, (2.0, 1.5, 0.3))
    est = loc.on_scan(scan)
    assert loc.last_operation_count == loc.lattice.n_cells * 90 * 37
    x, y, _ = est.pose.pose.xyyaw()
    assert math.hypot(x - 2.0, y - 1.5) <= CELL


def test_modes_are_counted_in_position_and_heading(grid):
    loc = markov(grid)
    loc.initialize(None)
    lat = loc.lattice
    a = int(np.argmin(np.hypot(*(lat.centres() - [1.2, 1.0]).T)))
    b = int(np.argmin(np.hypot(*(lat.centres() - [3.8, 2.6]).T)))
    a2 = int(np.argmin(np.hypot(*(lat.centres() - [1.4, 1.0]).T)))
    for placed, expected in (([(a, 10, 0.6), (b, 40, 0.4)], 2),     # two places
                             ([(a, 10, 0.5), (a, 55, 0.5)], 2),     # one place, two headings
                             ([(a, 0, 0.5), (a, 1, 0.3), (a, 89, 0.2)], 1),  # one mode: headings wrap
                             ([(a, 10, 0.6), (a2, 11, 0.4)], 1),    # 0.2 m apart, next heading: one
                             ([(a, 10, 0.97), (b, 40, 0.03)], 1)):  # the second holds too little
        loc.belief[:] = 0
        for cell, h, p in placed:
            i, j = lat.cells[cell]
            loc.belief[h, j, i] = p
        assert loc.count_modes() == expected, placed


def test_covariance_is_the_second_moment_about_the_estimate(grid):
    loc = markov(grid, laser_x=0.18, laser_y=-0.05)
    loc.initialize(None)
    rng = np.random.default_rng(5)
    loc.belief *= rng.random(loc.belief.shape).astype(np.float32) ** 8  # lumpy, everywhere
    loc.belief /= loc.belief.sum()
    est = loc.estimate(Time())
    base = est.pose.pose.xyyaw()
    hh, jj, ii = np.nonzero(loc.belief)
    w = loc.belief[hh, jj, ii].astype(np.float64)
    yaw = loc.headings[hh]  # laser heading = base heading (no mount yaw)
    bx = loc.lattice.x_centres()[ii] - (0.18 * np.cos(yaw) + 0.05 * np.sin(yaw))
    by = loc.lattice.y_centres()[jj] - (0.18 * np.sin(yaw) - 0.05 * np.cos(yaw))
    d = np.stack([bx - base[0], by - base[1], np.angle(np.exp(1j * (yaw - base[2])))])
    expected = (d * w) @ d.T / w.sum() + np.diag([CELL ** 2 / 12] * 2 + [loc.heading_step ** 2 / 12])
    cov = np.asarray(est.pose.covariance).reshape(6, 6)[np.ix_([0, 1, 5], [0, 1, 5])]
    assert np.allclose(cov, expected, rtol=1e-4, atol=1e-8)
