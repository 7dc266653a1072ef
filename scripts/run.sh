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
# The labelled grid: reference, then each configuration's 1-spp frame and FLIP map with its
# numbers and equal-time verdict.
"$root/.venv/bin/python" "$root/scripts/compare_grid.py" "$out/report-cornell-indirect.png" \
  "$out/report-cornell-indirect-panels.json" "$out/compare.png"
# The summary leads with the equal-time verdicts (report.md's first section), then the 1-spp
# errors of each configuration.
echo "Equal time (efficiency = (relMSE x ms) of the baseline over each configuration's; > 1: less error in the same time):"
sed -n '/^## Equal time/,/^#/p' "$out/report.md" | grep '^- ' | sed 's/^- /  /'
echo "cornell-indirect, 160x90, 1 spp after 32 training frames (error of pt over each; > 1: less error):"
awk -F' *[|] *' '/^\| (pt|pg|pg-world|pt-svgf|pg-world-svgf) \|/ && NF > 12 {
  printf "  %-14s FLIP %s, relMSE %s (1-spp FLIP %s, %s ms per frame)\n", $2, $8, $9, $5, $3 }' \
  "$out/report.md"
echo "report: $out/report.md   images: $out/compare.png, $out/report-cornell-indirect-crop.png"
