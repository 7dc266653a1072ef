#!/usr/bin/env python3
"""Every command example in README.md and docs/*.md is a test (issue 31).

    tests/doc_commands.py --bin BUILD/bin [--list] [--only SUBSTRING]

The examples are found in the Markdown itself, so a new one is covered without touching this
file: every line of a fenced code block that starts with a command (guidegraph,
guidegraph-view, build/bin/..., bash, python3, xvfb-run; `\\` continues a line), and every
inline code span that starts with guidegraph. Each is then one of:

- a usage synopsis (it has `[`, `|`, `...` or a placeholder such as G, S, SPEC, FILE.json,
  WxH): the command's `--help` must exit 0 and list every flag the synopsis names;
- an example: it runs as a process from the source folder on lavapipe and must exit 0, with
  `--validate` added to guidegraph's commands (any validation message fails), made small
  (`--size 32x18 --frames 2`; the viewer `--width 64 --height 36 --frames 2 --screenshot`),
  every `--out` sent to a temporary folder, and the viewer under the caller's DISPLAY
  (ctest runs this script under xvfb-run);
- skipped, only when SKIP below names it with its reason (too slow, needs what the suite
  does not have, or is a prose mention rather than an example).

A skip entry that no longer matches an example fails too, so the list cannot rot.
"""
import argparse
import os
import re
import shlex
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent

# Exact command text as extracted (whitespace collapsed) -> why it does not run here.
SKIP = {
    "bash scripts/run.sh": "builds, then renders four graphs against a reference: about 2 minutes",
    "bash scripts/test.sh": "the whole suite (about 14 minutes), of which this test is a part",
    "python3 samples/scenes/generate_scenes.py":
        "rewrites the scenes in the checkout; the --out D form beside it runs instead",
    "xvfb-run -a -s \"-screen 0 1024x768x24\" build/bin/guidegraph_tests "
    "--gtest_filter='ViewerTest.*'": "the ctest viewer_under_xvfb runs exactly this",
    "build/bin/guidegraph bench --peer mitsuba --scenes cornell-box,cornell-indirect,ajar-door,"
    "glossy-floor,shaderball,sponza,sponza-glossy --sizes 160x90,320x180,640x360 --no-guiding "
    "--frames 5 --warmup 2": "needs Mitsuba 3 in .venv and takes about an hour",
    "build/bin/guidegraph bench --peer mitsuba --no-guiding": "needs Mitsuba 3 in .venv; minutes",
    "build/bin/guidegraph bench-quality samples/bench/pt-baseline.json --out docs/results":
        "renders references and minutes of error-against-time curves",
    "build/bin/guidegraph bench-quality samples/bench/guiding.json --out docs/results":
        "renders references and minutes of error-against-time curves",
    "build/bin/guidegraph bench-ceiling samples/bench/ceiling.json --out docs/results":
        "fits guiding ceilings over many frames: minutes",
    "build/bin/guidegraph bench-quality samples/bench/guiding-world.json --out docs/results":
        "renders references and minutes of error-against-time curves",
    "guidegraph bench": "a mention in prose; the default bench renders every scene for minutes",
    "guidegraph bench-ceiling": "a mention in prose without its spec argument",
    "guidegraph compare": "a mention in prose without its two images",
    "guidegraph export-scene": "a mention in prose without --scene and --out",
    "guidegraph graph": "a mention in prose without a graph",
    "guidegraph graph --dot": "a mention in prose without a graph",
    "guidegraph render": "a mention in prose without a graph",
    "guidegraph reference --spp 256": "a mention in prose of one flag, without --scene and --out",
    "guidegraph test": "a mention in prose without a manifest",
    "build/bin/guidegraph test tests/graphs/manifest.json --repeat 100 --seed-base 100000 "
    "--filter pt-cornell-box": "the false-alarm measurement: 100 runs, minutes",
    "build/bin/guidegraph test tests/graphs/manifest.json --repeat 100 --seed-base 100000 "
    "--filter pg-cornell-indirect": "the false-alarm measurement: 100 runs, minutes",
    "build/bin/guidegraph test tests/graphs/manifest.json --repeat 5 --seed-base 7000 --validate":
        "five seed bases of the whole manifest: minutes; each ctest graphs.* case runs one",
    "build/bin/guidegraph test tests/graphs/.power-manifest.json --filter pt-cornell-box "
    "--repeat 10 --seed-base 300000": "needs the manifest scripts/bias_golden.py writes; 10 runs",
}

COMMAND_START = re.compile(r"^(?:build/bin/)?(?:guidegraph|guidegraph-view)(?:\s|$)|"
                           r"^(?:bash|python3|xvfb-run)\s")
# Placeholders of a usage synopsis: G, S, SPEC, FILE.json, OUT.png, G2, WxH, your.so.
# A parameter's placeholder value counts too: trace.maxBounces=N.
PLACEHOLDER = re.compile(r"^(?:.*=)?(?:[A-Z][A-Z0-9]*|WxH|your)(?:\.[a-z]+)?$")


def collapse(text):
    return " ".join(text.split())


def extract(path):
    """(line, text) of every command example in one Markdown file."""
    lines = path.read_text().split("\n")
    found, prose, fenced = [], [], False
    i = 0
    while i < len(lines):
        line = lines[i]
        if line.strip().startswith("```"):
            fenced = not fenced
            prose.append("")  # keeps inline spans from joining across a block
            i += 1
            continue
        prose.append("" if fenced else line)  # blanks keep the inline spans' line numbers
        if not fenced:
            i += 1
            continue
        start, text = i + 1, line.strip()
        while text.endswith("\\") and i + 1 < len(lines):
            i += 1
            prose.append("")
            text = text[:-1] + " " + lines[i].strip()
        # A synopsis wraps its optional flags onto indented lines that start with "[".
        while i + 1 < len(lines) and re.match(r"^\s+\[", lines[i + 1]) and COMMAND_START.match(text):
            i += 1
            prose.append("")
            text += " " + lines[i].strip()
        if COMMAND_START.match(text):
            # A shell comment after the command ("# rewrites ...") is not part of it.
            text = re.sub(r"\s+#\s.*$", "", text)
            found.append((start, collapse(text)))
        i += 1
    # Inline spans may wrap across lines of a paragraph; their line is the span's first.
    joined = "\n".join(prose)
    for m in re.finditer(r"(?<!`)`([^`]+)`(?!`)", joined):
        text = collapse(m.group(1))
        if re.match(r"^(?:build/bin/)?guidegraph(?:-view)? ", text):
            found.append((joined.count("\n", 0, m.start()) + 1, text))
    return found


def is_synopsis(words):
    return any(w.startswith("[") or "|" in w or w.endswith("...") or w == "..." or
               PLACEHOLDER.match(w) for w in words[1:])


def resolve_program(word, bindir):
    name = os.path.basename(word)
    if name in ("guidegraph", "guidegraph-view"):
        return str(bindir / name)
    return word


def set_flag(words, flag, value):
    """Replaces the value of `flag` in words, or appends it."""
    if flag in words:
        k = words.index(flag)
        if k + 1 < len(words):
            words[k + 1] = value
            return words
    return words + [flag, value]


HELP = {}


def help_text(cmd, env):
    """`cmd` (a --help command line) run once; its exit status and text."""
    key = tuple(cmd)
    if key not in HELP:
        p = subprocess.run(cmd, cwd=ROOT, env=env, stdout=subprocess.PIPE,
                           stderr=subprocess.STDOUT, text=True, timeout=60)
        HELP[key] = (p.returncode, p.stdout)
    return HELP[key]


def example_command(words, bindir, tmp, env):
    """The example made small and safe to run: guidegraph's commands validated (where the
    command has --validate: export-scene uses no device) and small."""
    words = list(words)
    words[0] = resolve_program(words[0], bindir)
    name = os.path.basename(words[0])
    if name == "guidegraph" and len(words) > 1:
        sub = words[1]
        if sub == "view":  # runs guidegraph-view with the same arguments
            name = "guidegraph-view"
        elif sub in ("render", "reference"):
            words = set_flag(words, "--size", "32x18")
            if sub == "render":
                words = set_flag(words, "--frames", "2")
            else:
                words = set_flag(words, "--spp", "2")
        if name == "guidegraph" and "--validate" in help_text(help_command(words, bindir), env)[1]:
            words.append("--validate")
    if name == "guidegraph-view":
        words = set_flag(words, "--width", "64")
        words = set_flag(words, "--height", "36")
        words = set_flag(words, "--frames", "2")
        words = set_flag(words, "--screenshot", str(tmp / "screenshot"))
        words.append("--validate")
    return words


def help_command(words, bindir):
    program = resolve_program(words[0], bindir)
    if os.path.basename(program) == "guidegraph-view":
        return [program, "--help"]
    if os.path.basename(program) == "guidegraph":
        if len(words) > 1 and words[1] == "view":
            return [str(bindir / "guidegraph-view"), "--help"]
        sub = words[1] if len(words) > 1 and not words[1].startswith("-") else None
        return [program] + ([sub] if sub else []) + ["--help"]
    return None


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--bin", required=True, help="the build's bin folder (guidegraph, guidegraph-view)")
    ap.add_argument("--list", action="store_true", help="print each example and what is done with it")
    ap.add_argument("--only", default="", help="run only examples containing this text")
    ap.add_argument("--timeout", type=int, default=120, help="seconds per example")
    args = ap.parse_args()
    bindir = Path(args.bin).resolve()

    examples = []
    for md in [ROOT / "README.md"] + sorted((ROOT / "docs").glob("*.md")):
        for line, text in extract(md):
            examples.append((f"{md.relative_to(ROOT)}:{line}", text))
    if not examples:
        sys.exit("doc_commands: no command examples found (has the Markdown moved?)")

    failures, used_skips, done = [], set(), {}
    env = dict(os.environ, GUIDEGRAPH_DEVICE=os.environ.get("GUIDEGRAPH_DEVICE", "lavapipe"))
    total_start = time.time()
    with tempfile.TemporaryDirectory(prefix="doc-commands-") as tmpdir:
        # One SPIR-V cache for all examples: each compiles the shaders once, not per process.
        env.setdefault("GUIDEGRAPH_CACHE_DIR", str(Path(tmpdir) / "cache"))
        for n, (where, text) in enumerate(examples):
            if text in SKIP:
                used_skips.add(text)
                print(f"skip  {where}: {text}\n      ({SKIP[text]})", flush=True)
                continue
            if args.only and args.only not in text:
                continue
            words = shlex.split(text)
            tmp = Path(tmpdir) / f"example-{n}"
            tmp.mkdir()
            # Nothing writes into the checkout; "--out D" is then no placeholder either.
            if "--out" in words[:-1]:
                words[words.index("--out") + 1] = str(tmp / "out")
            if is_synopsis(words):
                cmd = help_command(words, bindir)
                kind = "flags"
                if cmd is None:
                    failures.append(f"{where}: a synopsis of something other than guidegraph: {text}")
                    continue
            else:
                cmd = example_command(words, bindir, tmp, env)
                kind = "run"
            if args.list:
                print(f"{kind:5} {where}: {text}\n      -> {shlex.join(cmd)}")
                continue
            needs_viewer = any(os.path.basename(w) == "guidegraph-view" for w in cmd[:1]) or \
                cmd[1:2] == ["view"]
            if needs_viewer and not (bindir / "guidegraph-view").exists():
                print(f"skip  {where}: {text}\n      (the viewer is not built here)", flush=True)
                continue
            if needs_viewer and kind == "run" and not os.environ.get("DISPLAY"):
                print(f"skip  {where}: {text}\n      (no DISPLAY; ctest runs this under xvfb-run)",
                      flush=True)
                continue
            start = time.time()
            # The same command in several places runs once (temporary paths aside).
            key = (kind, text)
            if kind == "flags":
                code, out = help_text(cmd, env)
            elif key in done:
                code, out = done[key]
            else:
                try:
                    p = subprocess.run(cmd, cwd=ROOT, env=env, stdout=subprocess.PIPE,
                                       stderr=subprocess.STDOUT, text=True, timeout=args.timeout)
                    code, out = p.returncode, p.stdout
                except subprocess.TimeoutExpired as e:
                    code, out = "timeout", (e.stdout or b"").decode(errors="replace")
                done[key] = (code, out)
            seconds = time.time() - start
            problem = ""
            if code != 0:
                problem = f"exit {code}"
            elif kind == "run" and re.search(r"^validation ", out, re.M):
                problem = "validation messages"
            elif kind == "flags":
                missing = [f for w in words for f in re.findall(r"--[a-z][a-z0-9-]*", w)
                           if not re.search(re.escape(f) + r"\b", out)]
                if missing:
                    problem = "flags missing from --help: " + ", ".join(sorted(set(missing)))
            print(f"{'FAIL' if problem else 'ok':5} {kind:5} {seconds:5.1f} s  {where}: {text}",
                  flush=True)
            if problem:
                failures.append(f"{where}: {text}\n  {shlex.join(cmd)}\n  {problem}\n" +
                                "\n".join("    " + l for l in out.splitlines()[-15:]))
    stale = sorted(set(SKIP) - used_skips)
    for text in stale:
        failures.append(f"skip-list entry matches no example any more: {text}")
    print(f"doc_commands: {len(examples)} examples, {len(used_skips)} skipped, "
          f"{time.time() - total_start:.1f} s")
    if failures:
        print("\n" + "\n".join(failures))
        sys.exit(1)


if __name__ == "__main__":
    main()
