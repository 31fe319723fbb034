"""Text-MCL's costs with 100 particles (issue 6), against AMCL with the same 100 particles
and the same parameters measured in the same run (the baseline).

- one update between plates, `TextMcl.on_scan`: the door-leaf line fit (front_wall) plus
  AMCL's motion + likelihood field + resampling + clusters;
- one re-seeding at a read plate, `TextMcl._close_visit`: the vote, the landmark lookup, and
  the seeding: 5000 candidates drawn in the ellipse, weighed by the Gaussian and by the scan
  at the plate (the likelihood field over 5000 poses), 100 particles resampled from them.
The scan is a ray-cast RPLIDAR scan (1 % range noise) in front of door 505 on paper 001's
corridor map; each round advances the odometry 0.3 m (over update_min_d) so the update runs.
Timings are reported, not asserted; what is asserted is that the timed call did its job.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest

from benchmarks.amcl_setup import kobuki_corridor, odometry, primed_update
from stack.amcl.filter import Amcl
from stack.amcl.params import resolve_params
from stack.registry import create_localizer
from stack.msgs import Header, Pose, PoseWithCovariance, Time

ROOT = Path(__file__).resolve().parents[1]
LANDMARKS = ROOT / "scenarios" / "maps" / "paper001_text_landmarks.yaml"
AMCL_FILE = ROOT / "scenarios" / "params" / "nav2_amcl_kobuki.yaml"
DOOR_505 = (23.6, 0.925, math.pi / 2)  # facing door 505's plate from the centre line
STEP = 0.3  # m of odometry per timed update (> update_min_d)
PARTICLES = 100  # paper 001


@pytest.fixture(scope="module")
def corridor():
    return kobuki_corridor(DOOR_505)


AMCL_PARAMS = {"params_file": str(AMCL_FILE), "min_particles": PARTICLES, "max_particles": PARTICLES,
               "likelihood_field_subdivision": 5}


def _timed_update(benchmark, filter_amcl, scan, call):
    """Rounds that each start from particles around the true pose and 0.3 m of odometry."""
    start = PoseWithCovariance(Pose.from_xyyaw(*DOOR_505), np.diag([0.05 ** 2, 0.05 ** 2, 0, 0, 0, 0.02 ** 2]).ravel())
    return benchmark.pedantic(call, setup=primed_update(filter_amcl, start, scan, STEP), rounds=50, iterations=1)


@pytest.mark.benchmark(group="text-mcl-100")
def test_amcl_100_update_baseline(benchmark, record, corridor):
    grid, scan = corridor
    amcl = Amcl(grid, resolve_params(AMCL_PARAMS), np.random.default_rng(1))
    estimate = _timed_update(benchmark, amcl, scan, amcl.on_scan)
    assert estimate is not None and len(amcl.particles) == PARTICLES
    record("AMCL update, 100 particles (same parameters)", baseline=True)


@pytest.mark.benchmark(group="text-mcl-100")
def test_text_mcl_update_between_plates(benchmark, record, corridor):
    grid, scan = corridor
    tm = create_localizer("text_mcl", grid, {"landmarks": str(LANDMARKS), "amcl": AMCL_PARAMS},
                          np.random.default_rng(1))
    tm.localized = True
    estimate = _timed_update(benchmark, tm.amcl, scan, tm.on_scan)
    assert estimate is not None and len(tm.amcl.particles) == PARTICLES
    assert tm.last_front_wall is not None and abs(tm.last_front_wall[0] - 1.075) < 0.05  # the leaf 1.075 m ahead
    record("Text-MCL update between plates (front-wall fit + AMCL), 100 particles")


@pytest.mark.benchmark(group="text-mcl-100")
def test_text_mcl_reseed_at_a_plate(benchmark, record, corridor):
    grid, scan = corridor
    tm = create_localizer("text_mcl", grid, {"landmarks": str(LANDMARKS), "amcl": AMCL_PARAMS},
                          np.random.default_rng(1))
    tm.on_odometry(odometry(1.0, 0.0))
    tm.on_scan(dataclasses.replace(scan, header=Header(Time.from_seconds(1.0), scan.header.frame_id)))

    def setup():
        tm.visit = [(2.0, "505"), (2.5, "505"), (3.0, "504")]
        return (), {}

    benchmark.pedantic(tm._close_visit, setup=setup, rounds=200, iterations=1)
    assert tm.reseeds and tm.reseeds[-1][1] == "505" and len(tm.amcl.particles) == PARTICLES
    record("Text-MCL re-seeding at a read plate (vote, lookup, 5000 laser-weighed candidates -> 100)")
