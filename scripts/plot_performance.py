#!/usr/bin/env python3
"""Plot for `guidegraph bench --peer mitsuba`: reads <out>-peer.csv, writes <out>.png.

Left: path samples/s against pixel count per scene (ours solid, Mitsuba 3 dashed).
Right: at 320x180 (else the first size), path samples/s and camera rays/s against triangle count.
"""
import csv
import sys
from collections import defaultdict

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import matplotlib.ticker  # noqa: E402


def main(csv_path, png_path):
    with open(csv_path, newline="") as f:
        rows = list(csv.DictReader(f))
    if not rows:
        raise SystemExit(f"plot_performance: {csv_path}: no rows")
    by_scene = defaultdict(list)
    for r in rows:
        by_scene[r["scene"]].append(r)
    fig, (left, right) = plt.subplots(1, 2, figsize=(12, 6))
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for i, (scene, items) in enumerate(by_scene.items()):
        items.sort(key=lambda r: int(r["pixels"]))
        px = [int(r["pixels"]) for r in items]
        c = colours[i % len(colours)]
        left.plot(px, [float(r["ours_samples_s"]) * 1e-6 for r in items], "o-", color=c,
                  label=f"{scene}: ours")
        left.plot(px, [float(r["mitsuba_samples_s"]) * 1e-6 for r in items], "s--", color=c,
                  label=f"{scene}: Mitsuba")
    left.set_xscale("log")
    left.set_yscale("log")
    left.set_xticks([int(r["pixels"]) for r in rows], [r["size"] for r in rows])
    left.xaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
    left.set_xlabel("image size (pixels, log scale)")
    left.set_ylabel("M path samples/s")
    left.set_title("cost against pixel count")
    # Below the axes: with several scenes a legend inside would hide their lines.
    left.legend(fontsize=7, ncol=2, loc="upper center", bbox_to_anchor=(0.5, -0.14))

    sizes = [r["size"] for r in rows]
    at = "320x180" if "320x180" in sizes else sizes[0]
    chosen = sorted((r for r in rows if r["size"] == at), key=lambda r: int(r["triangles"]))
    tris = [max(int(r["triangles"]), 1) for r in chosen]
    right.plot(tris, [float(r["ours_samples_s"]) * 1e-6 for r in chosen], "o-",
               label="ours: path samples/s")
    right.plot(tris, [float(r["mitsuba_samples_s"]) * 1e-6 for r in chosen], "s--",
               label="Mitsuba: path samples/s")
    right.plot(tris, [float(r["camera_mrays_s"]) for r in chosen], "^:",
               label="ours: camera rays/s")
    right.plot(tris, [float(r["incoherent_mrays_s"]) for r in chosen], "v:",
               label="ours: incoherent rays/s")
    right.plot(tris, [float(r["mitsuba_camera_mrays_s"]) for r in chosen], "^-.",
               label="Mitsuba: camera rays/s")
    right.plot(tris, [float(r["mitsuba_incoherent_mrays_s"]) for r in chosen], "v-.",
               label="Mitsuba: incoherent rays/s")
    for r, t in zip(chosen, tris):
        right.annotate(r["scene"], (t, float(r["ours_samples_s"]) * 1e-6), fontsize=7,
                       textcoords="offset points", xytext=(3, 3))
    right.set_xscale("log")
    right.set_yscale("log")
    right.set_xlabel("triangles")
    right.set_ylabel("M per second")
    right.set_title(f"cost against triangle count ({at})")
    right.legend(fontsize=7, ncol=2, loc="upper center", bbox_to_anchor=(0.5, -0.14))
    fig.tight_layout()
    fig.savefig(png_path, dpi=110)


if __name__ == "__main__":
    if len(sys.argv) != 3:
        raise SystemExit("usage: plot_performance.py PEER_CSV OUT_PNG")
    main(sys.argv[1], sys.argv[2])
