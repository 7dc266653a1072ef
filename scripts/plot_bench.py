#!/usr/bin/env python3
"""Plots for `guidegraph bench-quality`: reads its CSV, writes PNGs beside the report.

  error_vs_time: error of the accumulated mean against GPU time, per scene and configuration
  error_over_frames: error of each 1-spp frame, static and moving camera
  light_change: relMSE of each frame after the light moved (when the spec has a lightChange)
"""
import csv
import sys
from collections import defaultdict

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def main(csv_path, out_prefix, metric="flip"):
    accumulated = defaultdict(list)  # (scene, config) -> [(time_ms, error)]
    frames = defaultdict(list)  # (scene, config, camera) -> [(frame, error)]
    changes = defaultdict(list)  # (scene, config) -> [(frame after the change, relMSE)]
    with open(csv_path, newline="") as f:
        for row in csv.DictReader(f):
            key = (row["scene"], row["config"])
            if row["kind"] == "accumulated":
                accumulated[key].append((float(row["time_ms"]), float(row[metric])))
            elif row["kind"] == "light-change":
                changes[key].append((int(row["frame"]) + 1, float(row["relmse"])))
            else:
                frames[key + (row["camera"],)].append((int(row["frame"]), float(row[metric])))
    scenes = sorted({k[0] for k in accumulated} | {k[0] for k in frames})

    if scenes:
        fig, axes = plt.subplots(1, len(scenes), figsize=(4.2 * len(scenes), 3.6), squeeze=False)
        for ax, scene in zip(axes[0], scenes):
            for (s, config), points in sorted(accumulated.items()):
                if s != scene:
                    continue
                points.sort()
                ax.loglog([p[0] for p in points], [p[1] for p in points], marker="o", ms=3, label=config)
            ax.set_title(scene)
            ax.set_xlabel("GPU time (ms)")
            ax.set_ylabel(metric)
            ax.grid(True, which="both", alpha=0.3)
            ax.legend(fontsize=7)
        fig.suptitle(f"{metric} of the accumulated mean against time")
        fig.tight_layout()
        fig.savefig(out_prefix + "-error-vs-time.png", dpi=110)

        fig, axes = plt.subplots(2, len(scenes), figsize=(4.2 * len(scenes), 6.4), squeeze=False)
        for column, scene in enumerate(scenes):
            for row, camera in enumerate(["static", "moving"]):
                ax = axes[row][column]
                for (s, config, c), points in sorted(frames.items()):
                    if s != scene or c != camera:
                        continue
                    points.sort()
                    ax.plot([p[0] for p in points], [p[1] for p in points], marker=".", label=config)
                ax.set_title(f"{scene}, {camera} camera")
                ax.set_xlabel("frame")
                ax.set_ylabel(f"{metric} (1 spp)")
                ax.grid(True, alpha=0.3)
                if ax.get_legend_handles_labels()[0]:  # a scene and camera with no curves: none
                    ax.legend(fontsize=7)
        fig.tight_layout()
        fig.savefig(out_prefix + "-error-over-frames.png", dpi=110)

    if changes:
        fig, ax = plt.subplots(figsize=(5.2, 3.6))
        for (scene, config), points in sorted(changes.items()):
            points.sort()
            ax.semilogy([p[0] for p in points], [p[1] for p in points], marker=".", label=config)
            ax.set_title(f"after the light moved ({scene})")
        ax.set_xlabel("frames since the change")
        ax.set_ylabel("relMSE (1 spp)")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=7)
        fig.tight_layout()
        fig.savefig(out_prefix + "-light-change.png", dpi=110)


if __name__ == "__main__":
    if len(sys.argv) < 3:
        sys.exit("usage: plot_bench.py REPORT.csv OUT_PREFIX [metric]")
    main(sys.argv[1], sys.argv[2], *sys.argv[3:4])
