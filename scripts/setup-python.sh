#!/usr/bin/env bash
# Creates .venv with the FLIP reference (flip-evaluator) that tests/flip_reference_test.cpp
# compares the ErrorMeasure pass against, and the JSON Schema validator (jsonschema) that
# tests/json_schema_test.cpp checks docs/schema with, and Mitsuba 3 (the peer renderer of
# `guidegraph bench --peer mitsuba`, scripts/mitsuba_peer.py). Idempotent and quiet when nothing
# is missing.
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
venv="$root/.venv"
if [[ ! -x "$venv/bin/python" ]]; then
  echo "setup-python: creating $venv"
  python3 -m venv "$venv"
fi
if ! "$venv/bin/python" -c "import flip_evaluator, numpy, matplotlib, jsonschema" 2>/dev/null; then
  echo "setup-python: installing flip-evaluator==1.7 numpy matplotlib jsonschema==4.23.0"
  "$venv/bin/python" -m pip install --quiet --disable-pip-version-check \
    "flip-evaluator==1.7" numpy matplotlib "jsonschema==4.23.0"
fi
# Pinned so that the peer's samples/s in docs/results/performance.md compare across runs.
mitsuba_version=3.6.4
if ! "$venv/bin/python" -c "import importlib.metadata as m, sys; \
sys.exit(m.version('mitsuba') != '$mitsuba_version')" 2>/dev/null; then
  echo "setup-python: installing mitsuba==$mitsuba_version"
  "$venv/bin/python" -m pip install --quiet --disable-pip-version-check "mitsuba==$mitsuba_version"
fi
