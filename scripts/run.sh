#!/usr/bin/env bash
# The main job: set up, build, and render the default scene (Sponza, sun and sky) through the
# path-guiding graph to out/ (extra arguments are passed to `guidegraph render`).
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
bash "$root/scripts/build.sh"
build=${GUIDEGRAPH_BUILD_DIR:-$root/build}
"$build/bin/guidegraph" render --graph "$root/graphs/pg.json" \
  --scene "$root/samples/scenes/sponza.scene.json" --frames 16 --size 320x180 \
  --param tonemap.exposure=1.5 --out "$root/out" "$@"
