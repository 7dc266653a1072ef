#!/usr/bin/env python3
"""docs/results/equal-time.md's tables from bench-quality's efficiency CSVs: per size, each
scene's efficiency of each guided configuration over its unguided twin, with its interval,
its frame ratio and whether it pays at equal time.

usage: equal_time_summary.py OUT.md TITLE=RESULTS-efficiency.csv [TITLE=...]
"""
import csv
import os
import sys


def verdict(mean, low, high, n):
    if n <= 1:
        return "pays (one run)" if mean > 1 else "loses (one run)"
    if low > 1:
        return "pays"
    if high < 1:
        return "loses"
    return "even within noise"


def table(path):
    rows = list(csv.DictReader(open(path)))
    # A configuration that is another's baseline (pt, pt-svgf) is not itself scored.
    baselines = {r["baseline"] for r in rows}
    rows = [r for r in rows if r["config"] not in baselines]
    configs = list(dict.fromkeys(r["config"] for r in rows))
    scenes = list(dict.fromkeys(r["scene"] for r in rows))
    by = {(r["scene"], r["config"]): r for r in rows}
    out = ["| scene | " + " | ".join(configs) + " |", "|---|" + "---|" * len(configs)]
    for s in scenes:
        cells = []
        for c in configs:
            r = by.get((s, c))
            if not r:
                cells.append("")
                continue
            m, lo, hi, n = (float(r["efficiency"]), float(r["efficiency_low"]),
                            float(r["efficiency_high"]), int(r["seeds"]))
            cells.append(f"{m:.2f} [{lo:.2f}, {hi:.2f}], {float(r['time_ratio']):.2f}x: "
                         f"{verdict(m, lo, hi, n)}")
        out.append(f"| {s} | " + " | ".join(cells) + " |")
    return "\n".join(out), {r["baseline"] for r in rows}


def main(argv):
    if len(argv) < 3:
        sys.exit(__doc__)
    parts = []
    for spec in argv[2:]:
        title, path = spec.split("=", 1)
        text, baselines = table(path)
        parts.append(f"## {title}\n\nEach cell: efficiency over the configuration's baseline "
                     f"({', '.join(sorted(baselines))}), mean [95% interval] over the seeds; the "
                     f"guided frame's time over the baseline's (frames timed back to back); the "
                     f"verdict at equal time.\n\n{text}\n")
    with open(argv[1] + ".tmp", "w") as f:
        f.write("\n".join(parts))
    os.replace(argv[1] + ".tmp", argv[1])


if __name__ == "__main__":
    main(sys.argv)
