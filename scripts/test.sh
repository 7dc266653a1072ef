#!/usr/bin/env bash
# Set up, build, and run the whole test suite (every test with Vulkan validation on).
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
bash "$root/scripts/build.sh"
# The FLIP reference implementation (PyPI flip-evaluator) the metric tests compare against.
bash "$root/scripts/setup-python.sh"
build=${GUIDEGRAPH_BUILD_DIR:-$root/build}
# Lavapipe is the reference device for tests; a GPU run is opt-in.
export GUIDEGRAPH_DEVICE=${GUIDEGRAPH_DEVICE:-lavapipe}
ctest --test-dir "$build" --output-on-failure -j "$(nproc)" "$@"
# Each parser's fuzzer for a bounded time (GUIDEGRAPH_FUZZ_SECONDS each, 0 to skip), after
# replaying tests/fuzz/regressions/ through it; scripts/fuzz.sh runs them for longer.
fuzz_seconds=${GUIDEGRAPH_FUZZ_SECONDS:-10}
if ((fuzz_seconds > 0)); then
  GUIDEGRAPH_FUZZ_BUILD_DIR=${GUIDEGRAPH_FUZZ_BUILD_DIR:-$build-fuzz} \
    bash "$root/scripts/fuzz.sh" "$fuzz_seconds"
fi
