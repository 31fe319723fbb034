"""Where a replay's CPU time goes, per component (docs/amcl_speed.md):

    PYTHONPATH=. python -m benchmarks.mrpt_replay_components BAG [--every-scan]

Replays BAG twice in this process (the first warms caches and imports) with AMCL and the
recorded run's parameters (`--every-scan`: update_min_d = update_min_a = 0), wrapping the
per-scan steps in CPU-time counters (each wrapper adds about a microsecond a call), and
prints the replay's total CPU seconds and each step's seconds and milliseconds per scan.
Steps nest: `on_scan` holds the motion model, the deskewed beams, the sensor model, the
resampling, the clusters and the estimate; the reference work (harness.timing, the
update-time ratios' denominator) and the scorer run beside it in the pump.
"""

from __future__ import annotations

import argparse
import collections
import time
from pathlib import Path

STEPS = (("stack.amcl.filter", "Amcl", "on_scan"), ("stack.amcl.filter", "Amcl", "_beams"),
         ("stack.amcl.likelihood_field", "LikelihoodFieldProbModel", "likelihoods"),
         ("stack.amcl.likelihood_field", "LikelihoodFieldModel", "likelihoods"),
         ("stack.amcl.resampling", "AdaptiveResampler", "resample"),
         ("stack.amcl.motion_model", "DifferentialMotionModel", "sample"), ("stack.amcl.filter", None, "cluster"),
         ("stack.amcl.filter", "Amcl", "_estimate"), ("stack.amcl.filter", "Amcl", "on_odometry"),
         ("harness.timing", "InterleavedReference", "tick"), ("harness.scorer", "Scorer", "on_message"))


def main(argv=None) -> int:
    import importlib

    from harness.replay import replay
    from harness.trace.source import run_metadata

    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("bag", type=Path)
    ap.add_argument("--every-scan", action="store_true")
    args = ap.parse_args(argv)
    spent: collections.Counter = collections.Counter()
    for module, cls, name in STEPS:
        owner = importlib.import_module(module)
        owner = getattr(owner, cls) if cls else owner
        key = f"{cls}.{name}" if cls else name
        fn = getattr(owner, name)

        def timed(*a, _fn=fn, _key=key, **k):
            c = time.process_time()
            try:
                return _fn(*a, **k)
            finally:
                spent[_key] += time.process_time() - c
        setattr(owner, name, timed)
    params = dict(run_metadata(args.bag)["params"], update_min_d=0.0, update_min_a=0.0) if args.every_scan else None
    method = "amcl" if args.every_scan else None
    replay(args.bag, method=method, params=params)
    spent.clear()
    c = time.process_time()
    result = replay(args.bag, method=method, params=params)
    total = time.process_time() - c
    print(f"{args.bag}: {result.scans} scans, {len(result.estimates)} updates, replay CPU {total:.2f} s")
    for key, s in spent.most_common():
        print(f"  {key:<42} {s:6.3f} s  {s / result.scans * 1e3:6.3f} ms/scan")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
