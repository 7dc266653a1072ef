#!/usr/bin/env python3
"""Plot for `guidegraph bench-flicker`: reads its CSV, writes <prefix>.png beside the report.

Rows of the figure: temporal error (tone-mapped, frame against previous frame), relMSE and
FLIP against the reference, over frames; one column per scene. Solid lines are the graph's
denoised output, dashed lines its unfiltered 1-spp input.
"""
import csv
import sys
from collections import defaultdict

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

METRICS = [
    ("temporal_ldr", "baseline_temporal_ldr", "temporal error (LDR)"),
    ("relmse", "baseline_relmse", "relMSE"),
    ("flip", "baseline_flip", "FLIP"),
]


def value(text):
    return float(text) if text not in ("", None) else None


def main(csv_path, out_prefix):
    series = defaultdict(list)  # (scene, graph) -> rows
    with open(csv_path, newline="") as f:
        for row in csv.DictReader(f):
            series[(row["scene"], row["graph"])].append(row)
    scenes = sorted({scene for scene, _ in series})
    fig, axes = plt.subplots(
        len(METRICS), len(scenes), figsize=(4.6 * len(scenes), 3.0 * len(METRICS)), squeeze=False
    )
    for column, scene in enumerate(scenes):
        for row, (metric, baseline, label) in enumerate(METRICS):
            ax = axes[row][column]
            for (s, graph), rows in sorted(series.items()):
                if s != scene:
                    continue
                rows.sort(key=lambda r: int(r["frame"]))
                for key, style, suffix in ((metric, "-", ""), (baseline, "--", " (1 spp)")):
                    points = [(int(r["frame"]), value(r[key])) for r in rows]
                    points = [p for p in points if p[1] is not None]
                    if points:
                        ax.plot([p[0] for p in points], [p[1] for p in points], style,
                                label=graph + suffix)
            ax.set_yscale("log")
            ax.set_title(f"{scene}: {label}")
            ax.set_xlabel("frame")
            ax.grid(True, which="both", alpha=0.3)
            ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(out_prefix + ".png", dpi=110)


if __name__ == "__main__":
    if len(sys.argv) != 3:
        sys.exit("usage: plot_flicker.py FLICKER.csv OUT_PREFIX")
    main(sys.argv[1], sys.argv[2])
