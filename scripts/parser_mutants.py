#!/usr/bin/env python3
"""Structured mutants of the shipped graphs and scene descriptions through the sanitized
parsers: deep nesting, extreme numbers, type swaps, duplicate keys and truncation.

    scripts/parser_mutants.py [--count 1500] [--seed 1] [--build build-fuzz]

Needs the fuzz harnesses (scripts/fuzz.sh builds them into build-fuzz/). Each mutant is one
file; the harness runs them all (a crash, sanitizer report or an input taking over 10 s stops
it with a non-zero exit). Prints the counts per operation and exits non-zero on any crash or
hang.
"""
import argparse
import json
import os
import random
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent

EXTREME = ["1e999", "-1e999", "1e39", "-1e39", "1e308", "3.5e38", "-0.0", "1e-320",
           "18446744073709551616", "-9223372036854775809", "9223372036854775807", "NaN",
           "Infinity", "\"nan\"", "0x10"]


def paths(value, prefix=()):
    """Every (path, value) in a JSON document."""
    yield prefix, value
    if isinstance(value, dict):
        for k, v in value.items():
            yield from paths(v, prefix + (k,))
    elif isinstance(value, list):
        for i, v in enumerate(value):
            yield from paths(v, prefix + (i,))


def replace(doc, path, new):
    if not path:
        return new
    doc = json.loads(json.dumps(doc))
    node = doc
    for p in path[:-1]:
        node = node[p]
    node[path[-1]] = new
    return doc


MARK = "\u0000MUTANT\u0000"


def with_raw(doc, path, raw):
    """The document's text with the value at `path` replaced by raw JSON text."""
    return json.dumps(replace(doc, path, MARK)).replace(json.dumps(MARK), raw)


def mutate(text, rng):
    doc = json.loads(text)
    spots = list(paths(doc))
    path, value = rng.choice(spots)
    op = rng.choice(["deep", "extreme", "swap", "duplicate", "truncate", "bytes"])
    if op == "deep":
        depth = rng.choice([127, 128, 129, 1000, 20000, 60000])
        opener = rng.choice(["[", "{\"a\":"])
        closer = "]" if opener == "[" else "}"
        inner = "1" if opener != "[" else ""
        return op, with_raw(doc, path, opener * depth + inner + closer * depth)
    if op == "extreme":
        return op, with_raw(doc, path, rng.choice(EXTREME))
    if op == "swap":
        new = rng.choice([None, True, 0, -1, 4.5, "", "x" * 1000, [], {}, [1, 2, 3], {"a": 1}])
        return op, json.dumps(replace(doc, path, new))
    if op == "duplicate":
        objects = [(p, v) for p, v in spots if isinstance(v, dict) and v]
        if objects:
            p, v = rng.choice(objects)
            key = rng.choice(list(v))
            body = with_raw(doc, p, MARK)
            inner = json.dumps(v)[:-1] + ", " + json.dumps(key) + ": " + json.dumps(v[key]) + "}"
            return op, body.replace(MARK, inner) if MARK in body else body
        return op, text
    if op == "truncate":
        return op, text[: rng.randrange(0, len(text))]
    data = bytearray(text.encode())
    for _ in range(rng.randrange(1, 8)):
        data[rng.randrange(len(data))] = rng.randrange(256)
    return op, bytes(data)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--count", type=int, default=1500)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--build", default=os.environ.get("GUIDEGRAPH_FUZZ_BUILD_DIR", str(ROOT / "build-fuzz")))
    args = ap.parse_args()
    rng = random.Random(args.seed)
    kinds = {
        "fuzz_graph": sorted((ROOT / "graphs").glob("*.json")),
        "fuzz_scene_description": sorted((ROOT / "samples" / "scenes").glob("*.scene.json")),
    }
    env = dict(os.environ, ASAN_OPTIONS="detect_leaks=1:allocator_may_return_null=1",
               UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1")
    failures = 0
    with tempfile.TemporaryDirectory(prefix="guidegraph-parser-mutants-") as tmp:
        env["GUIDEGRAPH_FUZZ_SCRATCH"] = str(Path(tmp) / "scratch")
        for target, sources in kinds.items():
            binary = Path(args.build) / target
            if not binary.exists():
                sys.exit(f"parser_mutants: {binary} missing (run scripts/fuzz.sh 0 first)")
            folder = Path(tmp) / target
            folder.mkdir()
            counts = {}
            for i in range(args.count // len(kinds)):
                source = rng.choice(sources)
                op, mutant = mutate(source.read_text(), rng)
                counts[op] = counts.get(op, 0) + 1
                data = mutant if isinstance(mutant, bytes) else mutant.encode()
                (folder / f"{i:05d}-{op}-{source.stem}.json").write_bytes(data)
            files = sorted(str(p) for p in folder.iterdir())
            p = subprocess.run([str(binary), "-timeout=10", "-rss_limit_mb=4096"] + files,
                               env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                               errors="replace")
            ran = p.stdout.count("Executed ")
            status = "0 crashes, 0 hangs" if p.returncode == 0 else f"FAILED (exit {p.returncode})"
            print(f"{target}: {len(files)} mutants ({', '.join(f'{k} {v}' for k, v in sorted(counts.items()))}); "
                  f"{ran} executed: {status}")
            if p.returncode != 0:
                failures += 1
                keep = Path(args.build) / "parser-mutant-failures" / target
                keep.mkdir(parents=True, exist_ok=True)
                for line in p.stdout.splitlines():
                    if line.startswith("Running: "):
                        last = line.split("Running: ", 1)[1]
                shutil.copy(last, keep)
                print("\n".join(p.stdout.splitlines()[-30:]))
    sys.exit(1 if failures else 0)


if __name__ == "__main__":
    main()
