#!/usr/bin/env python3
"""Generated mutants, sampled (issue 31): `scripts/mutate.py --generate ...` runs this.

    scripts/mutate.py --generate [--sample N] [--seed S] [--time-box SECONDS] [--suite]
                      [--only-files GLOB] [--max-objects K] [--list] [--out FILE.md]
                      [--json FILE.json] [--build DIR]

1. Generation: every C++ (.cpp, .h) and GLSL (.comp, .vert, .frag, .glsl) source under
   rendergraph/ and passes/, line by line (comments, preprocessor lines, strings and raw
   strings skipped), with these rules, one change per mutant:
     - relational swaps  < <=, > >=, == !=  (both ways; binary operators written with spaces,
       as clang-format writes them, so template brackets and << are left alone)
     - arithmetic swaps  + -, * /           (binary, with spaces)
     - logical swaps     && ||
     - constants         0 -> 1, 1 -> 0, n -> n + 1 (integers; floats 0.0 <-> 1.0, x -> x + 1)
     - negation          if (c) / while (c) -> if (!(c)) / while (!(c))
     - deletion          an expression statement on one line (assignment, call, ++/--)
2. A random sample (--seed) is drawn in turn until --sample mutants have been tested or the
   --time-box is spent. Each drawn mutant is first checked:
     - C++: the objects compiled from the file (compile_commands.json; for a header, ninja's
       deps) are rebuilt; a compile error makes it "invalid", objects identical to the
       unmutated ones once debug info is stripped make it "equivalent (identical object code)".
       A file compiled into more than --max-objects objects is "skipped" (the cost).
     - GLSL: glslangValidator compiles each shader that is or includes the file, without and
       with the file's #ifdef macros defined; a compile error where the original compiles
       makes it "invalid", identical SPIR-V in every variant "equivalent (identical SPIR-V)".
   Neither invalid nor equivalent mutants count or use a test run.
3. The others are tested: first the tests nearest the file (the suites of the test sources
   that name the pass folder or the file), with --gtest_fail_fast so a mutant stops at its
   first failing test; if they all pass and --suite is given, the whole ctest suite with
   --stop-on-failure. Killed: a test failed; survived: none did; timeout: the tests ran past
   --timeout (not counted: slow tests or a hang, no evidence either way).
4. tests/mutants-equivalent.json lists survivors judged equivalent by hand, each with a
   one-line reason; they are reported as "equivalent (judged)" and do not count.
The score (killed / (killed + survived)) is printed per folder and per file, and the table
and JSON written with --out and --json. Every source is restored (with its time stamp, and
each object file, so nothing recompiles) after each mutant, also on Ctrl-C.
"""
import argparse
import fnmatch
import hashlib
import json
import os
import random
import re
import shutil
import subprocess
import sys
import tempfile
import time
from collections import defaultdict
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
CPP = (".cpp", ".h")
GLSL = (".comp", ".vert", ".frag", ".glsl")
STAGES = (".comp", ".vert", ".frag")
EQUIVALENT_FILE = ROOT / "tests" / "mutants-equivalent.json"


# ---- generation ------------------------------------------------------------------------------

def mask_strings(line):
    """The line with string and char literals and a trailing // comment blanked (same length),
    so that operators inside them are never mutated."""
    out, i, quote = [], 0, None
    while i < len(line):
        c = line[i]
        if quote:
            if c == "\\":
                out.append("  ")
                i += 2
                continue
            out.append(" " if c != quote else c)
            if c == quote:
                quote = None
        elif c in "\"'":
            quote = c
            out.append(c)
        elif line.startswith("//", i):
            out.append(" " * (len(line) - i))
            break
        else:
            out.append(c)
        i += 1
    return "".join(out)[:len(line)].ljust(len(line))


SWAPS = [
    (" <= ", " < ", "relational"), (" < ", " <= ", "relational"),
    (" >= ", " > ", "relational"), (" > ", " >= ", "relational"),
    (" == ", " != ", "relational"), (" != ", " == ", "relational"),
    (" + ", " - ", "arithmetic"), (" - ", " + ", "arithmetic"),
    (" * ", " / ", "arithmetic"), (" / ", " * ", "arithmetic"),
    (" && ", " || ", "logical"), (" || ", " && ", "logical"),
]
INT = re.compile(r"(?<![\w.])(\d+)([uU]?)(?![\w.])")
FLOAT = re.compile(r"(?<![\w.])(\d+\.\d*)(f?)(?![\w.])")
CONDITION = re.compile(r"\b(if|while) \(")
# An expression statement: a name (with members, indexing or ->) followed by an assignment,
# ++/-- or a call, ending the line with ";". A second word before "=" would be a declaration.
STATEMENT = re.compile(r"^\s*(?:\+\+|--)?[A-Za-z_][\w.]*(?:\[[^\]]*\]|->\w+|\.\w+)*\s*"
                       r"(?:[-+*/|&^]?=(?!=)|\+\+|--|\()")
NOT_STATEMENT = re.compile(r"^\s*(return|break|continue|case|default|goto|throw|else|do|for|"
                           r"if|while|switch|using|typedef|namespace|template|static_assert)\b")


def matching_paren(text, open_at):
    depth = 0
    for k in range(open_at, len(text)):
        if text[k] == "(":
            depth += 1
        elif text[k] == ")":
            depth -= 1
            if depth == 0:
                return k
    return -1


def line_mutants(line):
    """(rule, new line, what) for one source line."""
    masked = mask_strings(line)
    found = []
    for old, new, rule in SWAPS:
        start = 0
        while True:
            k = masked.find(old, start)
            if k < 0:
                break
            start = k + 1
            # "a - -b", "x * *p", "<< " and ">> " stay as they are.
            before = masked[:k].rstrip()
            if not before or before[-1] in "(,=<>!&|?:+-*/%^~[{":
                continue
            if old.strip() in ("<", ">") and (masked[k - 1:k] in "<>" or masked[k + 2:k + 3] in "<>="):
                continue
            found.append((rule, line[:k] + new + line[k + len(old):],
                          f"'{old.strip()}' -> '{new.strip()}'"))
    for m in FLOAT.finditer(masked):
        value = float(m.group(1))
        text = "1.0" if value == 0.0 else "0.0" if value == 1.0 else repr(value + 1.0)
        found.append(("constant", line[:m.start(1)] + text + line[m.end(1):],
                      f"{m.group(1)} -> {text}"))
    for m in INT.finditer(masked):
        value = int(m.group(1))
        if m.group(1).startswith("0") and len(m.group(1)) > 1:
            continue  # octal or padded
        text = "1" if value == 0 else "0" if value == 1 else str(value + 1)
        found.append(("constant", line[:m.start(1)] + text + line[m.end(1):],
                      f"{value} -> {text}"))
    for m in CONDITION.finditer(masked):
        open_at = m.end() - 1
        close = matching_paren(masked, open_at)
        if close < 0:
            continue
        found.append(("negation", line[:open_at + 1] + "!(" + line[open_at + 1:close] + ")" +
                      line[close:], f"{m.group(1)} condition negated"))
    stripped = masked.rstrip()
    if (stripped.endswith(";") and STATEMENT.match(masked) and not NOT_STATEMENT.match(masked)
            and masked.count("(") == masked.count(")") and "{" not in masked
            and "}" not in masked):
        indent = line[:len(line) - len(line.lstrip())]
        found.append(("deletion", indent + ";", "statement deleted"))
    return found


def source_files(patterns=None):
    files = []
    for top in ("rendergraph", "passes"):
        for path in sorted((ROOT / top).rglob("*")):
            if path.suffix in CPP + GLSL and path.is_file():
                rel = str(path.relative_to(ROOT))
                if not patterns or any(fnmatch.fnmatch(rel, p) for p in patterns):
                    files.append(rel)
    return files


def generate(files):
    mutants = []
    for rel in files:
        lines = (ROOT / rel).read_text().split("\n")
        block_comment = raw_string = False
        for number, line in enumerate(lines, start=1):
            s = line.strip()
            if raw_string:
                raw_string = ')"' not in line
                continue
            if block_comment:
                block_comment = "*/" not in line
                continue
            if s.startswith("/*"):
                block_comment = "*/" not in s
                continue
            if 'R"(' in line and ')"' not in line[line.index('R"('):]:
                raw_string = True
                continue
            if not s or s.startswith("//") or s.startswith("#") or s.startswith("*"):
                continue
            for k, (rule, new, what) in enumerate(line_mutants(line)):
                if new == line:
                    continue
                mutants.append({"id": f"{rel}:{number}:{rule}:{k}", "file": rel, "line": number,
                                "rule": rule, "what": what, "old": line, "new": new})
    return mutants


# ---- applying, with time stamps kept -----------------------------------------------------------

class Applied:
    """Replaces one line of a file; restores the text and the time stamp on exit."""

    def __init__(self, mutant):
        self.path = ROOT / mutant["file"]
        self.mutant = mutant

    def __enter__(self):
        self.original = self.path.read_bytes()
        self.stat = self.path.stat()
        lines = self.original.decode().split("\n")
        assert lines[self.mutant["line"] - 1] == self.mutant["old"], self.mutant["id"]
        lines[self.mutant["line"] - 1] = self.mutant["new"]
        self.path.write_text("\n".join(lines))
        return self

    def __exit__(self, *exc):
        self.path.write_bytes(self.original)
        os.utime(self.path, ns=(self.stat.st_atime_ns, self.stat.st_mtime_ns))
        return False


def run(cmd, timeout=None, env=None, cwd=ROOT):
    start = time.time()
    try:
        p = subprocess.run(cmd, cwd=cwd, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                           text=True, timeout=timeout)
        return p.returncode, p.stdout, time.time() - start
    except subprocess.TimeoutExpired as e:
        out = e.stdout.decode(errors="replace") if isinstance(e.stdout, bytes) else (e.stdout or "")
        return 124, out, time.time() - start


# ---- C++: objects and their code ---------------------------------------------------------------

class CppObjects:
    def __init__(self, build):
        self.build = Path(build)
        self.by_source = defaultdict(list)
        for entry in json.loads((self.build / "compile_commands.json").read_text()):
            m = re.search(r"\s-o\s+(\S+)", entry["command"])
            if m:
                self.by_source[str(Path(entry["file"]).resolve())].append(m.group(1))
        self._deps = None
        self.cache = Path(tempfile.mkdtemp(prefix="mutate-objects-"))

    def objects_of(self, rel):
        path = str((ROOT / rel).resolve())
        if rel.endswith(".cpp"):
            return self.by_source.get(path, [])
        if self._deps is None:  # header: every object whose depfile names it
            self._deps = defaultdict(list)
            code, out, _ = run(["ninja", "-C", str(self.build), "-t", "deps"])
            current = None
            for line in out.splitlines():
                if line and not line.startswith(" "):
                    current = line.split(":")[0]
                elif current and line.strip():
                    dep = line.strip()
                    full = str((self.build / dep).resolve()) if not dep.startswith("/") else dep
                    self._deps[full].append(current)
        return sorted(set(self._deps.get(path, [])))

    def code(self, obj):
        """The object's bytes without debug info (the code, data and symbols)."""
        stripped = self.cache / (hashlib.sha1(obj.encode()).hexdigest() + ".o")
        code, out, _ = run(["objcopy", "--strip-debug", str(self.build / obj), str(stripped)])
        return stripped.read_bytes() if code == 0 else None


# ---- GLSL: SPIR-V -----------------------------------------------------------------------------

INCLUDE = re.compile(r'^\s*#\s*include\s+"([^"]+)"', re.M)
IFDEF = re.compile(r"^\s*#\s*(?:ifdef|ifndef|if|elif)\b(.*)$", re.M)


def stage_files():
    out = []
    for top in (ROOT / "passes", ROOT / "tests" / "shaders"):
        out += [p for p in sorted(top.rglob("*")) if p.suffix in STAGES]
    return out


def includes_of(path, seen=None):
    seen = set() if seen is None else seen
    for name in INCLUDE.findall(path.read_text()):
        for base in (path.parent, ROOT / "passes", ROOT / "tests" / "shaders"):
            candidate = (base / name).resolve()
            if candidate.exists():
                if candidate not in seen:
                    seen.add(candidate)
                    includes_of(candidate, seen)
                break
    return seen


def shaders_using(rel, limit=4):
    target = (ROOT / rel).resolve()
    if target.suffix in STAGES:
        return [target]
    users = [s for s in stage_files() if target in includes_of(s)]
    return users[:limit]


def macro_variants(rel):
    text = (ROOT / rel).read_text()
    names = set()
    for expr in IFDEF.findall(text):
        for name in re.findall(r"\b[A-Z][A-Z0-9_]{2,}\b", expr):
            if not name.endswith("_GLSL") and name != "defined":
                names.add(name)
    return [[], sorted(names)] if names else [[]]


def spirv(shader, defines, out_dir):
    """The shader's SPIR-V as the library compiles it (Vulkan 1.3, #include on, `defines`), or
    None when it does not compile on its own. Without -g the SPIR-V holds no line numbers."""
    key = hashlib.sha1((str(shader) + repr(defines)).encode()).hexdigest()
    out = Path(out_dir) / (key + ".spv")
    lines = shader.read_text().split("\n")
    at = next((i + 1 for i, l in enumerate(lines) if l.startswith("#version")), 0)
    lines[at:at] = ["#extension GL_GOOGLE_include_directive : require"] + \
        [f"#define {d} 1" for d in defines]
    wrapper = Path(out_dir) / (key + shader.suffix)
    wrapper.write_text("\n".join(lines))
    if out.exists():
        out.unlink()
    cmd = ["glslangValidator", "-V", "--target-env", "vulkan1.3", "-I" + str(shader.parent),
           "-I" + str(ROOT / "passes"), "-I" + str(ROOT / "tests" / "shaders"), "-o", str(out),
           str(wrapper)]
    code, _, _ = run(cmd, timeout=120)
    return out.read_bytes() if code == 0 and out.exists() else None


# ---- nearest tests -----------------------------------------------------------------------------

SUITE = re.compile(r"^\s*(?:TEST|TEST_F|TEST_P|TYPED_TEST)\(\s*(\w+)\s*,", re.M)
# Core files whose name does not appear in the tests that exercise them.
NEAREST = {
    "rendergraph/src/json_text": "GraphLimits.*:InputLimits.*:GraphErrors.*:FuzzRegressions.*",
    "rendergraph/src/graph": "GraphCompile*.*:GraphErrors.*:History*.*:Passes.*",
    "rendergraph/src/resource": "GraphCompile*.*:History*.*:Passes.*",
    "rendergraph/src/image_io": "ImageIo.*:InputLimits.*:AtomicOutputs.*",
    "rendergraph/src/params": "Params.*:GraphErrors.*",
    "rendergraph/src/device": "GraphCompile*.*:Embed*.*",
    "rendergraph/scene/": "InputLimits.*:Gltf*.*:Generated*.*:SceneErrors*.*:Bvh*.*:MirroredNormalMap.*",
}


def nearest_filter(rel):
    for prefix, flt in NEAREST.items():
        if rel.startswith(prefix):
            return flt
    words = []
    parts = Path(rel).parts
    if parts[0] == "passes" and len(parts) > 2 and parts[1] != "common":
        words.append(parts[1])
    words.append(Path(rel).stem)
    suites = set()
    tests = sorted((ROOT / "tests").rglob("*.cpp"))
    for word in words:
        hits = [t for t in tests if re.search(r"\b" + re.escape(word) + r"\b", t.read_text())]
        if 0 < len(hits) <= 8:
            for t in hits:
                suites.update(SUITE.findall(t.read_text()))
            break
    # GLSL under common/: the harness shaders that include it name their tests' files.
    if not suites and rel.endswith(GLSL):
        for shader in shaders_using(rel, limit=50):
            name = shader.name
            for t in tests:
                if name in t.read_text():
                    suites.update(SUITE.findall(t.read_text()))
    return ":".join(sorted(s + ".*" for s in suites))


# ---- the run -----------------------------------------------------------------------------------

def folder_of(rel):
    parts = Path(rel).parts
    return "/".join(parts[:2]) if parts[0] == "passes" else "/".join(parts[:-1])


def main(argv):
    ap = argparse.ArgumentParser(prog="mutate.py --generate")
    ap.add_argument("--build", default=os.environ.get("GUIDEGRAPH_BUILD_DIR", str(ROOT / "build")))
    ap.add_argument("--sample", type=int, default=30, help="mutants to test (after dropping)")
    ap.add_argument("--seed", type=int, default=31)
    ap.add_argument("--time-box", type=float, default=3600, help="seconds for the whole run")
    ap.add_argument("--suite", action="store_true",
                    help="run the whole ctest suite on mutants the nearest tests miss")
    ap.add_argument("--only-files", default="", help="comma-separated globs of sources")
    ap.add_argument("--max-objects", type=int, default=4,
                    help="skip C++ files compiled into more objects than this")
    ap.add_argument("--timeout", type=int, default=600, help="seconds per test run")
    ap.add_argument("--list", action="store_true", help="print the counts of generated mutants")
    ap.add_argument("--out", default="", help="Markdown report")
    ap.add_argument("--json", default="", help="every drawn mutant and its result")
    args = ap.parse_args(argv)

    files = source_files([p for p in args.only_files.split(",") if p] or None)
    mutants = generate(files)
    by_rule = defaultdict(int)
    for m in mutants:
        by_rule[m["rule"]] += 1
    print(f"generated {len(mutants)} mutants from {len(files)} files: " +
          ", ".join(f"{k} {v}" for k, v in sorted(by_rule.items())), flush=True)
    if args.list:
        return 0
    judged = {}
    if EQUIVALENT_FILE.exists():
        judged = {e["id"]: e["reason"] for e in json.loads(EQUIVALENT_FILE.read_text())}

    build = Path(args.build)
    tests = str(build / "bin" / "guidegraph_tests")
    env = dict(os.environ, GUIDEGRAPH_DEVICE=os.environ.get("GUIDEGRAPH_DEVICE", "lavapipe"))
    code, out, _ = run(["ninja", "-C", str(build)])
    if code != 0:
        print("mutate: the unmutated tree does not build:\n" + out[-3000:])
        return 2
    objects = CppObjects(build)
    spv_dir = tempfile.mkdtemp(prefix="mutate-spirv-")
    os.makedirs(spv_dir + "/o")
    os.makedirs(spv_dir + "/m")
    original_spirv = {}

    order = list(mutants)
    random.Random(args.seed).shuffle(order)
    start = time.time()
    results = []
    tested = 0
    relink_pending = False
    for m in order:
        if tested >= args.sample or time.time() - start > args.time_box:
            break
        t0 = time.time()
        status, detail, stage = None, "", ""
        rel = m["file"]
        backups = []
        originals = {}
        if rel.endswith(GLSL):  # the unmutated SPIR-V, once per shader and macro variant
            for shader in shaders_using(rel):
                for defines in macro_variants(rel):
                    key = (shader, tuple(defines))
                    if key not in original_spirv:
                        original_spirv[key] = spirv(shader, defines, spv_dir + "/o")
                    originals[key] = original_spirv[key]
        try:
            with Applied(m):
                if rel.endswith(CPP):
                    objs = objects.objects_of(rel)
                    if not objs:
                        status, detail = "skipped", "compiled into no object of this build"
                    elif len(objs) > args.max_objects:
                        status, detail = "skipped", f"rebuilds {len(objs)} objects"
                    else:
                        baseline = {}
                        for o in objs:
                            baseline[o] = objects.code(o)
                            copy = objects.cache / (hashlib.sha1(o.encode()).hexdigest() + ".orig")
                            shutil.copy2(build / o, copy)
                            backups.append((o, copy))
                        code, out, _ = run(["ninja", "-C", str(build)] + objs)
                        if code != 0:
                            status, detail = "invalid", "does not compile"
                        elif all(objects.code(o) == baseline[o] for o in objs):
                            status, detail = "equivalent", "identical object code"
                        else:
                            code, out, _ = run(["ninja", "-C", str(build)])
                            if code != 0:
                                status, detail = "invalid", "does not link"
                else:
                    compared = differs = 0
                    for (shader, defines), original in originals.items():
                        if original is None:
                            continue  # does not compile on its own (needs a pass's defines)
                        mutated = spirv(shader, list(defines), spv_dir + "/m")
                        if mutated is None:
                            status, detail = "invalid", f"does not compile ({shader.name})"
                            break
                        compared += 1
                        differs += original != mutated
                    if not status and compared and not differs:
                        status, detail = "equivalent", "identical SPIR-V"
                if not status:
                    if m["id"] in judged:
                        status, detail = "equivalent", "judged: " + judged[m["id"]]
                if not status and relink_pending and rel.endswith(GLSL):
                    run(["ninja", "-C", str(build)])  # the last C++ mutant's binaries go
                    relink_pending = False
                if not status:
                    # The tests: nearest first, stopping at the first failure.
                    tested += 1
                    flt = nearest_filter(rel)
                    stage = "nearest"
                    if flt:
                        code, out, _ = run([tests, "--gtest_filter=" + flt, "--gtest_fail_fast",
                                            "--gtest_brief=1"], timeout=args.timeout, env=env)
                    else:
                        code, out = 0, ""
                    failed = [l.split("]", 1)[1].split(" (")[0].strip() for l in out.splitlines()
                              if l.startswith("[  FAILED  ]") and "listed below" not in l]
                    if code == 0 and args.suite and time.time() - start < args.time_box:
                        stage = "suite"
                        code, out, _ = run(["ctest", "--test-dir", str(build), "-j",
                                            str(os.cpu_count() or 2), "--stop-on-failure"],
                                           timeout=max(args.timeout, 3600), env=env)
                        failed = [l.split(" - ", 1)[1].split(" (")[0].strip()
                                  for l in out.splitlines()
                                  if " - " in l and l.rstrip().endswith(")") and "Failed" in l]
                    if code == 124:
                        # Slow tests or a hang: no evidence either way, and not counted.
                        status, detail = "timeout", f"tests ran past --timeout ({stage})"
                    elif code != 0:
                        status, detail = "killed", (failed[0] if failed else f"exit {code}")
                    else:
                        status = "survived"
                        detail = "nearest tests pass" + ("" if flt else " (none found)") + \
                                 (", suite passes" if stage == "suite" else ", suite not run")
        finally:
            # Objects back as they were. Once linked, they are stamped new so that what linked
            # the mutant's code relinks (the source has its old time stamp: nothing
            # recompiles); the relink waits for the next build or the next GLSL mutant's tests.
            linked = status in ("killed", "survived", "timeout", None) or detail == "does not link"
            for o, copy in backups:
                shutil.copy2(copy, build / o)
                if linked:
                    os.utime(build / o)
            relink_pending = relink_pending or (bool(backups) and linked)
        seconds = time.time() - t0
        results.append(dict(m, status=status, detail=detail, stage=stage, seconds=round(seconds, 1)))
        print(f"[{tested}/{args.sample}] {m['id']} ({m['what']}): {status} {detail} "
              f"[{seconds:.0f} s]", flush=True)
    total = time.time() - start
    code, out, _ = run(["ninja", "-C", str(build)])  # the unmutated build

    report = summarize(results, total, args)
    print("\n" + report)
    if args.out:
        Path(args.out).write_text(report + "\n")
    if args.json:
        Path(args.json).write_text(json.dumps(results, indent=1) + "\n")
    return 0


def summarize(results, total, args):
    def score(rows):
        k = sum(r["status"] == "killed" for r in rows)
        s = sum(r["status"] == "survived" for r in rows)
        return k, s, (f"{100.0 * k / (k + s):.0f}%" if k + s else "-")

    lines = [f"Generated mutants, seed {args.seed}, sample {args.sample}: {len(results)} drawn "
             f"in {total:.0f} s.", ""]
    counts = defaultdict(int)
    for r in results:
        counts[r["status"]] += 1
    lines.append(", ".join(f"{k}: {v}" for k, v in sorted(counts.items())))
    tested = [r for r in results if r["status"] in ("killed", "survived")]
    if tested:
        per = sum(r["seconds"] for r in tested) / len(tested)
        lines.append(f"Mean time per tested mutant: {per:.0f} s (with its build).")
    k, s, rate = score(results)
    lines += ["", f"Score: killed {k} of {k + s} ({rate}).", ""]
    for title, key in (("folder", folder_of), ("file", lambda rel: rel)):
        groups = defaultdict(list)
        for r in results:
            groups[key(r["file"])].append(r)
        lines += [f"| {title} | killed | survived | score | invalid | equivalent | skipped | timeout |",
                  "|---|---|---|---|---|---|---|---|"]
        for name in sorted(groups):
            rows = groups[name]
            k, s, rate = score(rows)
            n = lambda st: sum(r["status"] == st for r in rows)
            lines.append(f"| {name} | {k} | {s} | {rate} | {n('invalid')} | {n('equivalent')} | "
                         f"{n('skipped')} | {n('timeout')} |")
        lines.append("")
    lines += ["| mutant | change | result | s | detail |", "|---|---|---|---|---|"]
    for r in results:
        lines.append(f"| {r['id']} | {r['what']} | {r['status']} | {r['seconds']:.0f} | "
                     f"{r['detail']} |")
    return "\n".join(lines)


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
