#!/usr/bin/env python3
"""Copies a `guidegraph test` golden folder with its statistical block means scaled in a region:
a known bias to measure what the statistical verdict detects (docs/testing.md, "Measurements").

    scripts/bias_golden.py SRC_CASE_DIR DST_CASE_DIR --scale 1.02 [--blocks x0,y0,x1,y1]

Every <output>.blocks file (layout in docs/testing.md) in SRC_CASE_DIR gets its per-block means
multiplied by SCALE in the blocks x0 <= x < x1, y0 <= y < y1 (default: all); the other files are
copied unchanged. Testing against DST is then testing an estimator biased by 1/SCALE there.
"""
import argparse
import shutil
import struct
from pathlib import Path


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("src")
    ap.add_argument("dst")
    ap.add_argument("--scale", type=float, required=True)
    ap.add_argument("--blocks", default="")
    args = ap.parse_args()
    src, dst = Path(args.src), Path(args.dst)
    if dst.exists():
        shutil.rmtree(dst)
    shutil.copytree(src, dst)
    for blocks in dst.glob("*.blocks"):
        data = bytearray(blocks.read_bytes())
        assert data[:8] == b"GGBLOCK1", blocks
        _, width, height, block, bx, by, seeds, _ = struct.unpack_from("<8I", data, 8)
        x0, y0, x1, y1 = (0, 0, bx, by)
        if args.blocks:
            x0, y0, x1, y1 = (int(v) for v in args.blocks.split(","))
        for y in range(y0, min(y1, by)):
            for x in range(x0, min(x1, bx)):
                at = 40 + 8 * (y * bx + x)
                (mean,) = struct.unpack_from("<d", data, at)
                struct.pack_into("<d", data, at, mean * args.scale)
        blocks.write_bytes(bytes(data))
        print(f"{blocks}: {bx}x{by} blocks of {block} px over {seeds} seeds; "
              f"means x{args.scale} in blocks [{x0},{x1}) x [{y0},{y1})")


if __name__ == "__main__":
    main()
