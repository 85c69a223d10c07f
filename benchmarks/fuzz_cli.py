"""A hostile user's fuzz of the command line: mutated shipped models and bad options, one process each.

Every case runs ``e2esus`` in its own process with a timeout and a memory cap, from an empty
directory, and is classed:

* ``ok``: exit 0;
* ``refused``: exit 2 with one line on stderr and no traceback (what bad input must get);
* ``crash``: any other exit status, or a traceback;
* ``hang``: the timeout;
* ``killed``: ended by a signal (the memory cap, the OOM killer).

Model mutations edit one ``key = value`` line of a shipped model's text (a key of ``[parameters]`` or of
an element): delete it, or set it to 0, a negative number, NaN, infinity, 1e+-300, a power tower, a huge
expression, text, a list, a table, a boolean, a unit slip (the value times 1000 or 1e-6).  Command-line
cases give the commands bad bands, point counts, channels, drives, options and files.

    python benchmarks/fuzz_cli.py [--cases 2000] [--seed 0] [--timeout 30] [--memory-gb 4] [--models a,b]
"""

from __future__ import annotations

import argparse
import collections
import os
import random
import re
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
MODELS = ["simple_pendulum", "double_pendulum", "double_pendulum_damped", "double_pendulum_3d", "triple_pendulum",
          "aligo_quad", "cella_chain", "los_mirror"]
_LINE = re.compile(r"^(\s*)([A-Za-z_][A-Za-z0-9_]*)(\s*=\s*)(.+?)\s*(#.*)?$")


def _values(rng, old):
    """Replacement texts for a value ``old`` (TOML)."""
    num = None
    try:
        num = float(old.strip().strip('"'))
    except ValueError:
        pass
    out = ["0", "-1", "nan", "inf", "-inf", "1e300", "1e-300", "5e-324", '"10**10**10"', '"9**9**9"',
           '"' + "+".join(["1"] * 3000) + '"', '"abc"', "[1, 2]", "{ a = 1 }", "true", '""', '"__import__"',
           '"' + "(" * 200 + "1" + ")" * 200 + '"']
    if num is not None:
        out += [repr(num * 1000.0), repr(num * 1e-6), repr(num * 1e6), repr(-num)]
    return rng.choice(out)


def _mutate(rng, text):
    """One mutation of a model text: ``(new text, description)``."""
    lines = text.splitlines()
    depth = 0
    candidates = []
    for k, line in enumerate(lines):
        opened = line.count("[") - line.count("]")
        if depth == 0 and not line.lstrip().startswith("[") and _LINE.match(line):
            candidates.append(k)
        depth = max(0, depth + (opened if not line.lstrip().startswith("[") else 0))
    k = rng.choice(candidates)
    m = _LINE.match(lines[k])
    if rng.random() < 0.12:
        del lines[k]
        return "\n".join(lines) + "\n", f"delete {m.group(2)}"
    new = _values(rng, m.group(4))
    lines[k] = f"{m.group(1)}{m.group(2)}{m.group(3)}{new}"
    return "\n".join(lines) + "\n", f"{m.group(2)} = {new[:40]}"


def _command(rng, model_path, out):
    """A command on a (mutated) model: info, a short numpy sweep, or the mode table."""
    kind = rng.choice(["info", "sweep", "modes", "modes"])
    if kind == "info":
        return ["info", model_path]
    if kind == "sweep":
        return ["sweep", model_path, "--out", out, "--points", "40", "--backend", "numpy", "--quiet"]
    return ["modes", model_path, "--fmax", "100", "--quiet"]


def _bad_command(rng, out):
    """A bad command line on a shipped model."""
    m = rng.choice(MODELS)
    choices = [
        ["sweep", m, "--out", out, "--fmin", "-1"], ["sweep", m, "--out", out, "--fmax", "1e30"],
        ["sweep", m, "--out", out, "--points", "0"], ["sweep", m, "--out", out, "--points", "1e12"],
        ["sweep", m, "--out", out, "--points", "abc"], ["sweep", m, "--out", out, "--output", "nope.x"],
        ["sweep", m, "--out", out, "--drive", "nope"], ["sweep", m, "--out", "/dev/null/x"],
        ["sweep", m, "--out", out, "--set", "nope=1"], ["sweep", m, "--out", out, "--set", "=1"],
        ["sweep", m, "--out", out, "--set", "g=abc"], ["modes", m, "--fmin", "10", "--fmax", "1"],
        ["modes", m, "--fmax", "1e9"], ["modes", m, "--max-modes", "0"], ["modes", "/dev/urandom"],
        ["modes", "/nonexistent.toml"], ["info", "/etc"], ["tf", m, "--output", "x", "--input", "y"],
        ["noise", m, "--output", "nope.x", "--out", out], ["codegen", m, "--out", out, "--name", "1bad"],
        ["report", m, "--out", out, "--pair", "a:b"], ["loops", m, "--out", out],
        ["sweep", m, "--out", out, "--threads", "-3"], ["cache", "--dir", "/nonexistent"],
        ["sweep", m, "--out", out, "--plugin", "/nonexistent.py"],
    ]
    return rng.choice(choices)


def _limits(memory_gb):
    def apply():
        cap = int(memory_gb * 2**30)
        resource.setrlimit(resource.RLIMIT_AS, (cap, cap))
    return apply


def _run(argv, cwd, timeout, memory_gb):
    t0 = time.perf_counter()
    try:
        r = subprocess.run([sys.executable, "-m", "e2esus.cli", *argv], cwd=cwd, capture_output=True, text=True,
                           timeout=timeout, preexec_fn=_limits(memory_gb),
                           env={**os.environ, "OPENBLAS_NUM_THREADS": "1", "MPLBACKEND": "Agg"})
    except subprocess.TimeoutExpired:
        return "hang", "", time.perf_counter() - t0
    err = r.stderr.strip()
    if r.returncode < 0:
        return "killed", err[-200:], time.perf_counter() - t0
    if "Traceback" in err:
        return "crash", err.splitlines()[-1][:200], time.perf_counter() - t0
    if r.returncode == 0:
        return "ok", "", time.perf_counter() - t0
    lines = [ln for ln in err.splitlines() if not ln.startswith("e2esus: warning:")]
    if r.returncode == 2 and len(lines) == 1:
        return "refused", lines[0][:200], time.perf_counter() - t0
    return "crash", f"exit {r.returncode}: {(lines or [''])[-1][:200]}", time.perf_counter() - t0


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", type=int, default=2000)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--timeout", type=float, default=30.0)
    ap.add_argument("--memory-gb", type=float, default=4.0)
    ap.add_argument("--models", default=",".join(MODELS))
    ap.add_argument("--command-share", type=float, default=0.1, help="share of bad command lines")
    args = ap.parse_args(argv)
    rng = random.Random(args.seed)
    models = {m: (ROOT / "models" / f"{m}.toml").read_text() for m in args.models.split(",")}
    counts = collections.Counter()
    bad = []
    t_start = time.perf_counter()
    for case in range(args.cases):
        with tempfile.TemporaryDirectory() as d:
            if rng.random() < args.command_share:
                argv_ = _bad_command(rng, os.path.join(d, "out"))
                what = " ".join(argv_)[:120]
            else:
                name = rng.choice(list(models))
                text, what = _mutate(rng, models[name])
                path = os.path.join(d, f"{name}.toml")
                Path(path).write_text(text)
                argv_ = _command(rng, path, os.path.join(d, "out"))
                what = f"{name}: {what}: {argv_[0]}"
            cls, detail, dt = _run(argv_, d, args.timeout, args.memory_gb)
        counts[cls] += 1
        if cls in ("crash", "hang", "killed"):
            bad.append((cls, what, detail, dt))
            print(f"[{case}] {cls}: {what} -> {detail}", flush=True)
    total = time.perf_counter() - t_start
    print(f"\n{args.cases} cases in {total:.0f} s (seed {args.seed}, timeout {args.timeout:g} s, "
          f"memory cap {args.memory_gb:g} GiB): " + ", ".join(f"{k} {v}" for k, v in sorted(counts.items())))
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
