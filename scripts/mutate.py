#!/usr/bin/env python3
"""Mutation testing: apply one-line mutants in turn, run the tests on each, report a table.

    scripts/mutate.py [--build DIR] [--full] [--only ID,...] [--out FILE.md] [MUTANTS.json]
    scripts/mutate.py --generate [--sample N] [--seed S] [--time-box SECONDS] [--suite]
                      [--only-files GLOB] [--out FILE.md] [--json FILE.json]

--generate: mutants are generated from every C++ and GLSL source under rendergraph/ and
passes/ (scripts/mutate_generate.py has the rules and the details).

Each mutant in tests/mutants.json names a file, an exact text that must occur once in it,
its replacement, and the tests that are expected to notice ("filter", a gtest filter). By
default each mutant runs its filter (fast); --full runs the whole ctest suite on every mutant
instead. A mutant is "killed" when the tests fail, "survived" when they pass, and "invalid"
when the build fails (it is then no evidence either way). The source file is restored after
each mutant, also when the script is interrupted.
"""
import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def run(cmd, env=None, timeout=None):
    start = time.time()
    try:
        p = subprocess.run(cmd, cwd=ROOT, env=env, stdout=subprocess.PIPE,
                           stderr=subprocess.STDOUT, text=True, timeout=timeout)
        return p.returncode, p.stdout, time.time() - start
    except subprocess.TimeoutExpired:
        return 124, "", time.time() - start


def main():
    if "--generate" in sys.argv[1:]:
        sys.path.insert(0, str(Path(__file__).resolve().parent))
        import mutate_generate
        sys.exit(mutate_generate.main([a for a in sys.argv[1:] if a != "--generate"]))
    ap = argparse.ArgumentParser()
    ap.add_argument("mutants", nargs="?", default=str(ROOT / "tests" / "mutants.json"))
    ap.add_argument("--build", default=os.environ.get("GUIDEGRAPH_BUILD_DIR", str(ROOT / "build")))
    ap.add_argument("--full", action="store_true", help="run the whole ctest suite per mutant")
    ap.add_argument("--only", default="", help="comma-separated mutant ids")
    ap.add_argument("--out", default="", help="also write the table to this Markdown file")
    ap.add_argument("--timeout", type=int, default=1800, help="seconds per test run")
    args = ap.parse_args()

    mutants = json.loads(Path(args.mutants).read_text())
    if args.only:
        wanted = set(args.only.split(","))
        mutants = [m for m in mutants if m["id"] in wanted]
    env = dict(os.environ, GUIDEGRAPH_DEVICE=os.environ.get("GUIDEGRAPH_DEVICE", "lavapipe"))
    tests = str(Path(args.build) / "bin" / "guidegraph_tests")

    code, out, _ = run(["ninja", "-C", args.build])
    if code != 0:
        sys.exit("mutate: the unmutated tree does not build:\n" + out[-3000:])

    rows = []
    for m in mutants:
        path = ROOT / m["file"]
        original = path.read_text()
        if original.count(m["old"]) != 1:
            rows.append((m, "not applied", 0.0, f"text occurs {original.count(m['old'])} times"))
            print(f"{m['id']}: not applied", flush=True)
            continue
        try:
            path.write_text(original.replace(m["old"], m["new"]))
            code, out, _ = run(["ninja", "-C", args.build])
            if code != 0:
                rows.append((m, "invalid", 0.0, "does not build"))
                print(f"{m['id']}: invalid (does not build)", flush=True)
                continue
            if args.full:
                cmd = ["ctest", "--test-dir", args.build, "-j", str(os.cpu_count() or 2)]
            else:
                cmd = [tests, "--gtest_filter=" + m["filter"]]
            code, out, seconds = run(cmd, env=env, timeout=args.timeout)
            failed = [l.split("]", 1)[1].split(" (")[0].strip() for l in out.splitlines()
                      if l.startswith("[  FAILED  ]") and "listed below" not in l]
            failed += [l.split(" - ", 1)[1].split(" (")[0].strip() for l in out.splitlines()
                       if " - " in l and l.rstrip().endswith("(Failed)")]
            if code == 124:
                status, detail = "killed", "timed out"
            elif code != 0:
                status, detail = "killed", ", ".join(sorted(set(failed))[:3]) or f"exit {code}"
            else:
                status, detail = "survived", ""
            rows.append((m, status, seconds, detail))
            print(f"{m['id']}: {status} ({seconds:.0f} s) {detail}", flush=True)
        finally:
            path.write_text(original)
    run(["ninja", "-C", args.build])  # back to the unmutated build

    counted = [r for r in rows if r[1] in ("killed", "survived")]
    killed = sum(r[1] == "killed" for r in counted)
    lines = ["| id | file | mutation | result | s | failing tests |", "|---|---|---|---|---|---|"]
    for m, status, seconds, detail in rows:
        what = m.get("what", "")
        lines.append(f"| {m['id']} | {m['file']} | {what} | {status} | {seconds:.0f} | {detail} |")
    rate = 100.0 * killed / len(counted) if counted else 0.0
    lines.append("")
    lines.append(f"Killed {killed} of {len(counted)} ({rate:.0f}%)"
                 f"{' with the whole suite' if args.full else ' with each mutant filter'}.")
    table = "\n".join(lines)
    print("\n" + table)
    if args.out:
        Path(args.out).write_text(table + "\n")
    sys.exit(0 if killed == len(counted) else 1)


if __name__ == "__main__":
    main()
