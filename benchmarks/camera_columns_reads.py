"""Does a camera window change what Table 3's doorplate reader reads? Over Text-MCL runs of
paper001_table3_global.yaml, every capture is rendered as the reader's default band (the upper
half, full width) and, from the same pose, again through each window (its columns, and the rows
of --rows); the window's pixels (with the capture's own noise) are read by a reader searching
that window and compared with the default reader on the default band. Prints, per run and in total, the captures whose window
render differs from the full render in any pixel, whose reading differs, and whose text differs
(a run uses the text alone: `TextMcl.on_image`), and the columns the read text lay in.

    PYTHONPATH=. python benchmarks/camera_columns_reads.py --seeds 0,1,2,3,4 [--starts L01,L05] \
        [--columns 0.25:0.75,0.375:0.625] [--rows 0.05:0.4]

(benchmarks/results/table3.md, round 4: 600 captures of 100 runs, seeds 0-4; round 8: the rows.)
"""

import argparse
import time
from dataclasses import replace

import numpy as np
from twin.bullet import pybullet as p

import twin.camera as camera
from harness.scenario.loader import load_scenario
from harness.scenario.runner import run_scenario
from stack.text.doorplate_reader import ReaderParams, shared_reader
from twin.sim import WorldCache

SCENARIO = "scenarios/paper001_table3_global.yaml"


def render(cam: camera.SimulatedCamera, optical_pose, first: int, end: int, left: int, right: int) -> np.ndarray:
    """The noiseless pixels of rows first..end, columns left..right, as the camera renders a window."""
    s = cam.spec
    pos = np.asarray(optical_pose[0])
    rot = np.asarray(p.getMatrixFromQuaternion(optical_pose[1], physicsClientId=cam.client)).reshape(3, 3)
    view = p.computeViewMatrix(pos.tolist(), (pos + rot[:, 2]).tolist(), (-rot[:, 1]).tolist(),
                               physicsClientId=cam.client)
    _, _, rgba, _, _ = p.getCameraImage(right - left, end - first, viewMatrix=view,
                                        projectionMatrix=camera.projection(s, first, end, left, right),
                                        renderer=p.ER_TINY_RENDERER, flags=p.ER_NO_SEGMENTATION_MASK,
                                        physicsClientId=cam.client)
    return np.asarray(rgba, dtype=np.uint8).reshape(end - first, right - left, 4)[:, :, :3]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", default="0")
    ap.add_argument("--starts", help="comma-separated start names (default: all of the file's)")
    ap.add_argument("--columns", default="0.25:0.75,0.375:0.625", help="windows, left:right fractions")
    ap.add_argument("--rows", default="0:0.5", help="the windows' rows, top:bottom fractions (default: the "
                                                   "reader's default band)")
    args = ap.parse_args()
    windows = [tuple(float(x) for x in w.split(":")) for w in args.columns.split(",")]
    top, bottom = (float(x) for x in args.rows.split(":"))
    whole = shared_reader()
    default = (whole.params.band_top, whole.params.band_bottom)
    if not default[0] <= top < bottom <= default[1]:
        ap.error(f"--rows {args.rows}: must lie within the reader's default band {default[0]:g}:{default[1]:g}")
    sc = load_scenario(SCENARIO)
    row = sc.variant("Text-MCL 100")
    # the reference: the reader's default band, full width (whatever the file renders)
    row = replace(row, robot=replace(row.robot, camera_band=default, camera_columns=None))
    camera.NOISE_CACHE_BYTES = 0  # each capture draws its noise into the camera's buffer (read back below)
    starts = args.starts.split(",") if args.starts else [s.name for s in sc.start.poses]
    readers = {w: shared_reader(ReaderParams(band_top=top, band_bottom=bottom, band_left=w[0], band_right=w[1]))
               for w in windows}
    totals = {w: {"pixels": 0, "reading": 0, "text": 0} for w in windows}
    captures, columns, rows = [], [], []
    original = camera.SimulatedCamera.capture

    def capture(cam, optical_pose, stamp):
        shot = original(cam, optical_pose, stamp)
        s = cam.spec
        first, end = s.rendered_rows
        full = render(cam, optical_pose, first, end, 0, s.width)
        expected = whole.read(shot[0])
        if expected.box is not None:
            columns.append((expected.box.x, expected.box.x + expected.box.w))
            rows.append((expected.box.y, expected.box.y + expected.box.h))
        record = {}
        wf, we = int(np.floor(top * s.height)), int(np.ceil(bottom * s.height))  # the window's rows, as rendered
        for w in windows:
            left, right = int(w[0] * s.width), int(w[1] * s.width)
            pixels = render(cam, optical_pose, wf, we, left, right)
            noise = cam._noise[wf:we, left:right].astype(np.float32)  # sigma * z, as the capture drew it
            data = np.full_like(shot[0].data, camera.RENDER_FILL)  # what a run rendering the window ships
            data[wf:we, left:right] = np.clip(np.rint(noise + pixels), 0, 255).astype(np.uint8)
            got = readers[w].read(replace(shot[0], data=data))
            record[w] = (bool(np.any(pixels != full[wf - first:we - first, left:right])), got != expected,
                         got.text != expected.text)
        captures.append(record)
        return shot

    camera.SimulatedCamera.capture = capture
    with WorldCache() as worlds:
        for seed in (int(s) for s in args.seeds.split(",")):
            for start in starts:
                n0, cpu = len(captures), time.process_time()
                run_scenario(row, seed=seed, start=start, worlds=worlds)
                new = captures[n0:]
                for w in windows:
                    for key, i in (("pixels", 0), ("reading", 1), ("text", 2)):
                        totals[w][key] += sum(r[w][i] for r in new)
                print(f"{start} seed {seed}: {len(new)} captures ({time.process_time() - cpu:.1f} s); "
                      + "; ".join(f"{w[0]:g}-{w[1]:g}: pixels differ {sum(r[w][0] for r in new)}, text differs "
                                  f"{sum(r[w][2] for r in new)}" for w in windows), flush=True)
    print(f"{len(captures)} captures; the read text in columns {min(c[0] for c in columns)}-"
          f"{max(c[1] for c in columns)}, rows {min(r[0] for r in rows)}-{max(r[1] for r in rows)}" if columns
          else f"{len(captures)} captures; nothing read")
    for w in windows:
        t = totals[w]
        print(f"columns {w[0]:g}-{w[1]:g}, rows {top:g}-{bottom:g}: render differs in {t['pixels']}, reading in {t['reading']}, "
              f"text in {t['text']} of {len(captures)} captures")


if __name__ == "__main__":
    main()
