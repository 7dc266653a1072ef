#!/usr/bin/env python3
"""A labelled comparison grid from a bench-quality strip: the reference, then one row per
configuration (its 1-spp frame and its FLIP map), each labelled with its name and numbers,
and a FLIP colour scale; readable without the report.

usage: compare_grid.py STRIP.png PANELS.json OUT.png [SCALE]
PANELS.json (written by bench-quality beside the strip): {"width", "height", "scene",
"device", "configs": [{"name", "frameMs", "relMse", "flip", "efficiency", "efficiencyLow",
"efficiencyHigh", "baseline", "verdict"}]}.
"""
import json
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.image as mpimg  # noqa: E402
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib import cm, colors  # noqa: E402


def label(c):
    text = f"{c['name']}: {c['frameMs']:.1f} ms, relMSE {c['relMse']:.3g}, FLIP {c['flip']:.3f}"
    if c["name"] != c["baseline"]:
        eff = f"{c['efficiency']:.2f}"
        if c["efficiencyHigh"] > c["efficiencyLow"]:
            eff += f" [{c['efficiencyLow']:.2f}, {c['efficiencyHigh']:.2f}]"
        text += f"\nefficiency over {c['baseline']}: {eff} ({c['verdict']})"
    return text


def main(argv):
    if len(argv) < 4:
        sys.exit(__doc__)
    strip = mpimg.imread(argv[1])
    with open(argv[2]) as f:
        spec = json.load(f)
    scale = float(argv[4]) if len(argv) > 4 else 2.0
    w, h = spec["width"], spec["height"]
    configs = spec["configs"]
    if strip.shape[1] < w * (1 + 2 * len(configs)) or strip.shape[0] < h:
        sys.exit(f"{argv[1]}: expected {1 + 2 * len(configs)} panels of {w}x{h}")

    def panel(i):
        return strip[:h, i * w:(i + 1) * w]

    rows = 1 + len(configs)
    inch = scale * w / 100.0
    fig, axes = plt.subplots(rows, 2, figsize=(2 * inch + 0.8, rows * (inch * h / w + 0.55)),
                             squeeze=False)
    for ax in axes.flat:
        ax.set_xticks([])
        ax.set_yticks([])
    axes[0][0].imshow(panel(0), interpolation="nearest")
    axes[0][0].set_title(f"reference ({spec.get('scene', '')})", fontsize=8)
    axes[0][1].axis("off")
    axes[0][1].text(0.0, 0.5, f"{spec.get('scene', '')}, {w}x{h}, 1 spp\n{spec.get('device', '')}",
                    fontsize=7, va="center")
    for r, c in enumerate(configs, start=1):
        axes[r][0].imshow(panel(1 + 2 * (r - 1)), interpolation="nearest")
        axes[r][1].imshow(panel(2 + 2 * (r - 1)), interpolation="nearest")
        axes[r][0].set_title(label(c), fontsize=6.5, loc="left")
        axes[r][1].set_title("FLIP error map", fontsize=6.5)
    fig.colorbar(cm.ScalarMappable(norm=colors.Normalize(0, 1), cmap="magma"), ax=axes[:, 1],
                 shrink=0.6, label="FLIP")
    tmp = argv[3] + ".tmp.png"
    fig.savefig(tmp, dpi=100, bbox_inches="tight")
    os.replace(tmp, argv[3])


if __name__ == "__main__":
    main(sys.argv)
