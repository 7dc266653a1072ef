#!/usr/bin/env python3
"""Zoomed crops from a bench-quality strip (reference, then each configuration's 1-spp frame
and FLIP map side by side), like the paper's Figure 3 insets.

usage: crop_panels.py STRIP.png PANEL_W PANEL_H X Y W H SCALE OUT.png [PANEL ...]
PANEL indices count from 0 (the reference); default: every panel.
"""
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.image as mpimg  # noqa: E402
import numpy as np  # noqa: E402


def main(argv):
    if len(argv) < 10:
        sys.exit(__doc__)
    strip = mpimg.imread(argv[1])
    pw, ph, x, y, w, h, scale = (int(v) for v in argv[2:9])
    out = argv[9]
    count = strip.shape[1] // pw
    panels = [int(p) for p in argv[10:]] or list(range(count))
    if strip.shape[0] < ph or x + w > pw or y + h > ph:
        sys.exit(f"{argv[1]}: crop {x},{y} {w}x{h} does not fit a {pw}x{ph} panel")
    crops = []
    for p in panels:
        if not 0 <= p < count:
            sys.exit(f"{argv[1]}: panel {p} out of range (0..{count - 1})")
        crop = strip[y:y + h, p * pw + x:p * pw + x + w]
        crops.append(np.repeat(np.repeat(crop, scale, axis=0), scale, axis=1))
    gap = np.ones((h * scale, 2, crops[0].shape[2]), dtype=crops[0].dtype)
    row = crops[0]
    for c in crops[1:]:
        row = np.concatenate([row, gap, c], axis=1)
    mpimg.imsave(out, row)


if __name__ == "__main__":
    main(sys.argv)
