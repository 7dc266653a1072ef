#!/usr/bin/env bash
# Builds the libFuzzer harnesses (fuzz/, clang with -fsanitize=fuzzer,address,undefined) and
# the GPU-free unit tests under ASan+UBSan, runs those tests, replays tests/fuzz/regressions/
# through the harnesses, then fuzzes each for SECONDS.
#
#   scripts/fuzz.sh [SECONDS] [TARGET...]     default 60 s each, all four targets
#
# Targets: fuzz_graph fuzz_scene_description fuzz_gltf fuzz_image. Corpora grow in
# $GUIDEGRAPH_FUZZ_BUILD_DIR/corpus/<target> (default build-fuzz/), seeded from the shipped
# files and tests/fuzz/seeds/. A crash, leak, timeout or out-of-memory exits non-zero and
# leaves its input in $GUIDEGRAPH_FUZZ_BUILD_DIR/crashes/<target>/: copy it into
# tests/fuzz/regressions/<kind>/ once fixed. Needs clang and libclang-rt-14-dev
# (scripts/setup.sh installs them).
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
seconds=${1:-60}
shift || true
targets=("$@")
((${#targets[@]})) || targets=(fuzz_graph fuzz_scene_description fuzz_gltf fuzz_image)
build=${GUIDEGRAPH_FUZZ_BUILD_DIR:-$root/build-fuzz}
command -v clang++ >/dev/null || { echo "fuzz: clang++ not found (scripts/setup.sh)" >&2; exit 2; }

if [[ ! -f $build/build.ninja ]]; then
  CXX=clang++ cmake -G Ninja -S "$root/fuzz" -B "$build" >/dev/null
fi
ninja -C "$build" --quiet

kind_of() {
  case $1 in
    fuzz_graph) echo graph ;;
    fuzz_scene_description) echo scene ;;
    fuzz_gltf) echo gltf ;;
    fuzz_image) echo image ;;
  esac
}

seed() {  # corpus folder, then the shipped files of that kind
  local corpus=$1 kind=$2
  mkdir -p "$corpus"
  local files=()
  case $kind in
    graph) files=("$root"/graphs/*.json "$root"/tests/fuzz/regressions/graph/number-overflow.json) ;;
    scene) files=("$root"/samples/scenes/*.scene.json) ;;
    gltf) files=("$root"/samples/scenes/*/*.gltf "$root"/samples/scenes/*/*.glb) ;;
    image) files=("$root"/samples/scenes/*/*.png "$root"/samples/scenes/hdri/*.hdr) ;;
  esac
  if [[ -d $root/tests/fuzz/seeds/$kind ]]; then files+=("$root"/tests/fuzz/seeds/"$kind"/*); fi
  for f in "${files[@]}"; do
    [[ -f $f ]] && cp -n "$f" "$corpus/seed-$(basename "$f")"
  done
  return 0
}

export GUIDEGRAPH_FUZZ_SCRATCH=$build/scratch
trap 'rm -rf "$GUIDEGRAPH_FUZZ_SCRATCH"' EXIT
export ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=1:allocator_may_return_null=1}
export LSAN_OPTIONS=${LSAN_OPTIONS:-suppressions=$root/fuzz/lsan.supp}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}
status=0
# The unit tests that need no GPU, under the same sanitizers (but the BVH builds of Sponza and
# the shader ball: a minute under ASan, and their build-time bound is for optimised code).
if ! "$build/guidegraph_sanitized_tests" --gtest_brief=1 --gtest_filter='-Scenes/RealSceneBvh.*' \
    >"$build/sanitized_tests.log" 2>&1; then
  echo "fuzz: guidegraph_sanitized_tests failed (see $build/sanitized_tests.log)" >&2
  tail -20 "$build/sanitized_tests.log" >&2
  status=1
else
  echo "fuzz: guidegraph_sanitized_tests: $(grep -o '[0-9]* tests\? from [0-9]* test suites\? ran' "$build/sanitized_tests.log" | head -1) under ASan+UBSan, passed"
fi
for t in "${targets[@]}"; do
  kind=$(kind_of "$t")
  [[ -n $kind ]] || { echo "fuzz: unknown target $t" >&2; exit 2; }
  corpus=$build/corpus/$t
  crashes=$build/crashes/$t
  mkdir -p "$crashes"
  seed "$corpus" "$kind"
  # Every known bad input first: each must load or fail with guidegraph::Error.
  regressions=("$root"/tests/fuzz/regressions/"$kind"/*)
  if [[ -e ${regressions[0]} ]]; then
    if ! "$build/$t" -rss_limit_mb=4096 -timeout=30 "${regressions[@]}" >"$build/$t.replay.log" 2>&1; then
      echo "fuzz: $t: a regression input fails (see $build/$t.replay.log)" >&2
      status=1
      continue
    fi
  fi
  start=$(date +%s)
  if "$build/$t" "$corpus" -max_total_time="$seconds" -timeout=20 -rss_limit_mb=4096 \
      -max_len=262144 -print_final_stats=1 -artifact_prefix="$crashes/" \
      >"$build/$t.log" 2>&1; then
    runs=$(grep -o 'stat::number_of_executed_units: *[0-9]*' "$build/$t.log" | grep -o '[0-9]*$' || true)
    echo "fuzz: $t: no crash in $(($(date +%s) - start)) s, ${runs:-?} runs, corpus $(ls "$corpus" | wc -l)"
  else
    echo "fuzz: $t: FAILED after $(($(date +%s) - start)) s; input in $crashes/, log $build/$t.log" >&2
    grep -m5 -E "ERROR|SUMMARY|runtime error" "$build/$t.log" >&2 || true
    status=1
  fi
done
exit $status
