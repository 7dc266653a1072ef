#!/usr/bin/env bash
# The main job: set up, build, and show what path guiding does. It renders the default scene
# (cornell-indirect, lit almost only by a bright patch on its ceiling) unguided and guided, at
# 1 spp and after SVGF, beside a cached reference, and writes out/report.md (tables, FLIP maps,
# a zoomed crop, per-pass ms) and out/compare.png. Extra arguments go to
# `guidegraph bench-quality` (e.g. --device gpu).
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
bash "$root/scripts/build.sh"
# Crops and plots are drawn with the project's Python environment (matplotlib).
bash "$root/scripts/setup-python.sh"
build=${GUIDEGRAPH_BUILD_DIR:-$root/build}
out="$root/out"
mkdir -p "$out"
"$build/bin/guidegraph" bench-quality "$root/samples/bench/report.json" --out "$out" "$@" \
  >"$out/report.log"
cp "$out/report-cornell-indirect.png" "$out/compare.png.tmp"
mv "$out/compare.png.tmp" "$out/compare.png"
# The summary: each configuration's 1-spp error against unguided tracing (report.md's table).
echo "cornell-indirect, 160x90, 1 spp after 32 training frames (error of pt over each; > 1: less error):"
awk -F' *[|] *' '/^\| (pt|pg|pg-world|pt-svgf|pg-world-svgf) \|/ {
  printf "  %-14s FLIP %s, relMSE %s (1-spp FLIP %s, %s ms per frame)\n", $2, $8, $9, $5, $3 }' \
  "$out/report.md"
echo "report: $out/report.md   images: $out/compare.png, $out/report-cornell-indirect-crop.png"
