"""A twin-made bag as MRPT's pf-localization reads it (issue 14 part 9).

`export(bag, out_dir, settings)` writes, from the same deliveries `twin replay` reads
(harness.trace.TraceSource):

* `log.carmen`: one CARMEN ROBOTLASER1 line per scan (the documented input of MRPT's
  `carmen2rawlog`): the ranges, the laser's pose and the robot's odometry pose at the
  scan. MRPT's CARMEN parser spreads the N beams evenly over the aperture, centred on the
  laser's x axis (the start angle is read and ignored), so the 360-degree scan is written
  as its first N-1 beams (aperture (N-2) x increment) and the laser's yaw turned by the
  centre of those beams; a reading that is not a return (+inf, NaN, <= range_min) is
  written as range_max, which MRPT marks invalid.
  MRPT treats a scan as taken at one instant; the odometry is taken at the middle of the
  sweep (stamp + scan_time / 2), the instant a scan that is not deskewed fits best, and
  the estimate is scored against the truth at that instant.
* `map.yaml` + `map.pgm` (map_server's format, the bag's /map) and `map.gridmap` from it
  through MRPT's `ros-map-yaml2mrpt`.
* `log.rawlog` through `carmen2rawlog`.
* `pf.ini`: the pf-localization configuration (`ini_text`), the initial particles uniform
  in the box of the bag's /initialpose +- 2 sigma (x, y, yaw).
* `scans.npy`: per scan the instant its estimate refers to, for scoring.

Nothing here times anything; benchmarks/mrpt_side_by_side.py does.
"""

from __future__ import annotations

import math
import shutil
import subprocess
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from harness.stream import GROUND_TRUTH, INITIAL_POSE, MAP, ODOM, SCAN, TF_STATIC
from harness.trace.source import TraceSource
from stack.msgs import Quaternion

TOOLS = ("pf-localization", "carmen2rawlog", "ros-map-yaml2mrpt")


class MrptMissing(RuntimeError):
    pass


def require_tools() -> dict[str, str]:
    found = {t: shutil.which(t) for t in TOOLS}
    missing = [t for t, p in found.items() if p is None]
    if missing:
        raise MrptMissing(f"MRPT tools not found on PATH: {', '.join(missing)} (Debian: apt-get install mrpt-apps)")
    return found


@dataclass(frozen=True)
class MrptSettings:
    """pf-localization's settings, matched to the Kobuki nav2 file where MRPT has the same
    notion (scenarios/params/nav2_amcl_kobuki.yaml): KLD between 500 and 2000 particles with
    nav2's 0.5 m / 10 deg bins, pf_err 0.05 and pf_z 0.99 (KLD_epsilon / KLD_delta), the
    likelihood field of Thrun (MRPT's method 4) with sigma_hit 0.1, z_hit 0.5, z_rand 0.5,
    8 m range, 2 m correspondence distance and 100 of the 800 beams (decimation 8).
    Motion: MRPT's Gaussian odometry model for observation-only rawlogs; `min_std_xy` /
    `min_std_phi_deg` are its per-step noise floors ([DummyOdometryParams]), tuned on the
    bag (benchmarks/mrpt_side_by_side.py --tune), MRPT's demo has 0.10 m / 2 deg."""

    particles: int = 2000
    kld_min: int = 500
    kld_max: int = 2000
    kld_bin_xy: float = 0.5
    kld_bin_phi_deg: float = 10.0
    kld_delta: float = 0.01
    kld_epsilon: float = 0.05
    std_hit: float = 0.1
    z_hit: float = 0.5
    z_random: float = 0.5
    max_corrs_distance: float = 2.0
    max_range: float = 8.0
    decimation: int = 8
    min_std_xy: float = 0.005  # the most accurate of --tune's grid on the corridor bag (3 runs each)
    min_std_phi_deg: float = 0.2
    resampling: int = 0  # prMultinomial, MRPT's demo
    beta: float = 0.5  # resample when the ESS falls below this fraction


def ini_text(s: MrptSettings, map_file: Path, rawlog: Path, out_prefix: Path, box) -> str:
    (x0, x1), (y0, y1), (a0, a1) = box
    return f"""[KLD_options]
KLD_binSize_PHI_deg={s.kld_bin_phi_deg}
KLD_binSize_XY={s.kld_bin_xy}
KLD_delta={s.kld_delta}
KLD_epsilon={s.kld_epsilon}
KLD_maxSampleSize={s.kld_max}
KLD_minSampleSize={s.kld_min}
KLD_minSamplesPerBin=0

[PF_options]
PF_algorithm=0
resamplingMethod={s.resampling}
adaptiveSampleSize=1
BETA={s.beta}
sampleSize=1

[DummyOdometryParams]
minStdXY={s.min_std_xy}
minStdPHI={s.min_std_phi_deg}

[LocalizationExperiment]
use_3D_poses=false
map_file={map_file}
rawlog_file={rawlog}
logOutput_dir={out_prefix}
3DSceneFrequency=-1
SAVE_STATS_ONLY=false
experimentRepetitions=1
particles_count={s.particles}
init_PDF_mode=1
init_PDF_min_x={x0}
init_PDF_max_x={x1}
init_PDF_min_y={y0}
init_PDF_max_y={y1}
init_PDF_min_yaw_deg={math.degrees(a0)}
init_PDF_max_yaw_deg={math.degrees(a1)}
SHOW_PROGRESS_3D_REAL_TIME=false

[MetricMap]
occupancyGrid_count=1
gasGrid_count=0
landmarksMap_count=0
pointsMap_count=0
beaconMap_count=0
likelihoodMapSelection=-1
enableInsertion_pointsMap=0
enableInsertion_landmarksMap=0
enableInsertion_gridMaps=0
enableInsertion_gasGridMaps=0
enableInsertion_beaconMap=0

[MetricMap_occupancyGrid_00_creationOpts]
resolution=0.05

[MetricMap_occupancyGrid_00_insertOpts]
mapAltitude=0
useMapAltitude=0

[MetricMap_occupancyGrid_00_likelihoodOpts]
likelihoodMethod=4
LF_decimation={s.decimation}
LF_stdHit={s.std_hit}
LF_maxCorrsDistance={s.max_corrs_distance}
LF_zHit={s.z_hit}
LF_zRandom={s.z_random}
LF_maxRange={s.max_range}
LF_alternateAverageMethod=0
"""


@dataclass
class Exported:
    out: Path
    rawlog: Path
    gridmap: Path
    scan_times: np.ndarray  # per scan: the instant MRPT's estimate for it refers to
    truth: np.ndarray  # (n, 4): t, x, y, yaw
    box: tuple
    source: TraceSource


def _interp_pose(t: float, times: np.ndarray, poses: np.ndarray) -> np.ndarray:
    i = int(np.searchsorted(times, t))
    if i <= 0:
        return poses[0]
    if i >= len(times):
        return poses[-1]
    w = (t - times[i - 1]) / (times[i] - times[i - 1])
    a, b = poses[i - 1], poses[i]
    yaw = a[2] + w * math.remainder(b[2] - a[2], 2 * math.pi)
    return np.array([a[0] + w * (b[0] - a[0]), a[1] + w * (b[1] - a[1]), yaw])


def export(bag: Path, out: Path, run_tools: bool = True) -> Exported:
    out.mkdir(parents=True, exist_ok=True)
    source = TraceSource(bag)
    odo_t, odo_p, truth, mount, init, grid, scans = [], [], [], (0.0, 0.0, 0.0), None, None, []
    for d in source:
        if d.topic == ODOM:
            p = d.msg.pose.pose
            odo_t.append(d.msg.header.stamp.to_seconds())
            odo_p.append(p.xyyaw())
        elif d.topic == SCAN:
            scans.append(d.msg)
        elif d.topic == GROUND_TRUTH:
            truth.append((d.msg.stamp, *d.msg.pose.xyyaw()))
        elif d.topic == TF_STATIC:
            for m in d.msg:
                if m.child == "laser_link" or m.child.endswith("laser"):
                    mount = (m.xyz[0], m.xyz[1], Quaternion(*m.quaternion).yaw())
        elif d.topic == INITIAL_POSE and init is None:
            init = d.msg
        elif d.topic == MAP and grid is None:
            grid = d.msg
    grid = grid or source.grid
    if init is None:
        raise ValueError(f"{bag}: no /initialpose: the side-by-side is a tracking comparison")
    odo_t, odo_p = np.array(odo_t), np.array(odo_p)
    order = np.argsort(odo_t, kind="stable")
    odo_t, odo_p = odo_t[order], odo_p[order]
    truth = np.array(sorted(truth))
    lines, scan_times = [], []
    for s in scans:
        n = len(s.ranges) - 1
        r = np.asarray(s.ranges[:n], dtype=np.float64)
        r = np.where(np.isfinite(r) & (r > s.range_min) & (r < s.range_max), r, s.range_max)
        inc = s.angle_increment
        centre = s.angle_min + 0.5 * (n - 1) * inc
        aperture = (n - 1) * inc
        t = s.header.stamp.to_seconds() + 0.5 * s.scan_time
        ox, oy, oa = _interp_pose(t, odo_t, odo_p)
        c, sn = math.cos(oa), math.sin(oa)
        lx, ly, la = ox + c * mount[0] - sn * mount[1], oy + sn * mount[0] + c * mount[1], oa + mount[2] + centre
        ranges = " ".join(f"{v:.4f}" for v in r)
        lines.append(f"ROBOTLASER1 0 {-0.5 * aperture:.9f} {aperture:.9f} {inc:.9f} {s.range_max:.3f} 0.01 0 {n} "
                     f"{ranges} 0 {lx:.6f} {ly:.6f} {la:.9f} {ox:.6f} {oy:.6f} {oa:.9f} 0 0 0 0 0 {t:.6f} twin {t:.6f}")
        scan_times.append(t)
    (out / "log.carmen").write_text("\n".join(lines) + "\n")
    np.save(out / "scans.npy", np.array(scan_times))
    grid.save(out / "map.yaml")
    x, y, yaw = init.pose.xyyaw()
    c6 = np.asarray(init.covariance, dtype=np.float64).reshape(6, 6)
    sx, sy, sa = (2 * math.sqrt(max(c6[i, i], 1e-6)) for i in (0, 1, 5))
    box = ((x - sx, x + sx), (y - sy, y + sy), (yaw - sa, yaw + sa))
    rawlog, gridmap = out / "log.rawlog", out / "map.gridmap"
    if run_tools:
        require_tools()
        _run(["carmen2rawlog", "-q", "-w", "-i", str(out / "log.carmen"), "-o", str(rawlog)])
        _run(["ros-map-yaml2mrpt", "-q", "-w", "-i", str(out / "map.yaml"), "-d", str(out)])
        made = sorted(out.glob("map*.gridmap*"))
        if not made:
            raise RuntimeError(f"ros-map-yaml2mrpt wrote no .gridmap in {out}: {sorted(p.name for p in out.iterdir())}")
        gridmap = made[0]
    return Exported(out, rawlog, gridmap, np.array(scan_times), truth, box, source)


def _run(cmd: list[str]) -> None:
    done = subprocess.run(cmd, capture_output=True, text=True)
    if done.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)}: exit {done.returncode}\n{done.stdout[-2000:]}\n{done.stderr[-2000:]}")
