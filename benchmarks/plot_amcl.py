"""The AMCL latency report, in the manner of beluga's benchmark report: a table and a log-log
plot of the update latency against the particle count, one line per sensor model and beam
count, with beluga's published anchor and this issue's goal marked.

`benchmarks/test_amcl_benchmark.py` writes `benchmarks/results/amcl_latency.json` and calls
`write_report` at the end of its module; `python benchmarks/plot_amcl.py [JSON]` redraws the
table (stdout, and `amcl_latency.md`) and the plot (`amcl_latency.png`) from a saved JSON.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

RESULTS = Path(__file__).resolve().parent / "results"
JSON_NAME, TABLE_NAME, PNG_NAME = "amcl_latency.json", "amcl_latency.md", "amcl_latency.png"
# beluga's benchmark report (C++, one thread, i9-9900), likelihood field, 100 beams
BELUGA_ANCHOR = {2000: 1.6e-3, 10000: 8.0e-3}
GOAL = (2000, 2.0e-3)  # the issue: at most 2 ms at 2000 particles with 100 beams, on one core


def table(rows: list[dict]) -> str:
    """Markdown: one row per particle count, one column per (model, beams)."""
    series = sorted({(r["model"], r["beams"]) for r in rows})
    counts = sorted({r["particles"] for r in rows})
    by = {(r["model"], r["beams"], r["particles"]): r for r in rows}
    head = ["particles"] + [f"{m} {b} beams (used {used_beams(rows, m, b)})" for m, b in series]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for n in counts:
        cells = [str(n)]
        for m, b in series:
            r = by.get((m, b, n))
            cells.append("-" if r is None else f"{r['median_s'] * 1e3:.2f} ms ({r['median_s'] / n * 1e6:.2f} us/particle)")
        lines.append("| " + " | ".join(cells) + " |")
    lines.append("")
    lines.append("median of the timed rounds; one update = motion model + sensor model + KLD resampling "
                 "+ clusters and estimate (`Amcl.on_scan`), one thread.")
    lines.append("beluga (C++, one thread, i9-9900), likelihood field, 100 beams: "
                 + ", ".join(f"{n} particles {t * 1e3:.1f} ms" for n, t in BELUGA_ANCHOR.items())
                 + f"; goal here: <= {GOAL[1] * 1e3:.0f} ms at {GOAL[0]} particles with 100 beams.")
    return "\n".join(lines)


def used_beams(rows, model, beams) -> str:
    used = {r.get("beams_used") for r in rows if r["model"] == model and r["beams"] == beams}
    return ",".join(str(u) for u in sorted(u for u in used if u is not None)) or "?"


def plot(rows: list[dict], path: Path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7.5, 5.0), dpi=120)
    styles = {"likelihood_field": "-", "beam": "--", "likelihood_field_prob": ":"}
    for model, beams in sorted({(r["model"], r["beams"]) for r in rows}):
        pts = sorted((r["particles"], r["median_s"]) for r in rows if r["model"] == model and r["beams"] == beams)
        ax.plot([p for p, _ in pts], [t * 1e3 for _, t in pts], styles.get(model, "-"), marker="o", ms=4,
                label=f"{model}, max_beams {beams}")
    ax.plot(list(BELUGA_ANCHOR), [t * 1e3 for t in BELUGA_ANCHOR.values()], "k*", ms=11,
            label="beluga (C++, i9-9900), likelihood field, 100 beams")
    ax.plot([GOAL[0]], [GOAL[1] * 1e3], "rv", ms=9, label="goal: <= 2 ms at 2000 particles, 100 beams")
    lo = min(r["particles"] for r in rows)
    hi = max(r["particles"] for r in rows)
    ref = next((r for r in rows if r["model"] == "likelihood_field" and r["beams"] == 100
                and r["particles"] == GOAL[0]), None)
    if ref is not None:  # linear growth through the measured 2000-particle point
        ax.plot([lo, hi], [ref["median_s"] * 1e3 * lo / GOAL[0], ref["median_s"] * 1e3 * hi / GOAL[0]], color="0.6",
                lw=0.8, label="linear in the particle count")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("particles")
    ax.set_ylabel("update latency [ms] (median)")
    ax.set_title("AMCL update latency (motion + sensor + resample), one thread")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7, loc="upper left")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path)
    plt.close(fig)


def write_report(rows: list[dict], out_dir: Path = RESULTS) -> tuple[Path, Path, Path]:
    out_dir.mkdir(parents=True, exist_ok=True)
    json_path, md_path, png_path = out_dir / JSON_NAME, out_dir / TABLE_NAME, out_dir / PNG_NAME
    json_path.write_text(json.dumps(rows, indent=1))
    md_path.write_text(table(rows) + "\n")
    plot(rows, png_path)
    return json_path, md_path, png_path


def main(argv: list[str]) -> int:
    path = Path(argv[0]) if argv else RESULTS / JSON_NAME
    rows = json.loads(path.read_text())
    print(table(rows))
    (path.parent / TABLE_NAME).write_text(table(rows) + "\n")
    plot(rows, path.parent / PNG_NAME)
    print(f"wrote {path.parent / TABLE_NAME} and {path.parent / PNG_NAME}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
