"""What a channel selection costs: per-selection libraries against one library per structure.

For each model, in empty cache directories:

* **old** (``build_evaluator(..., outputs=, inputs=)``, what
  ``Model.frequency_response`` used before): build time of a first 1x1
  selection, of a second, different 1x1 selection (which compiles again)
  and of the whole map, and of a new evaluator of the first selection
  finding its library in the cache ("reload": translation, code
  generation, hash, ``dlopen``);
* **new** (``StructureEvaluator``, what it uses now): build time of one
  solve direction alone (forward, transposed; each a library of every
  output and input), of the first 1x1 selection (which builds both, two
  compiler processes), of a second 1x1 selection and of the whole map
  (which build nothing), and of a new evaluator finding both libraries
  through their index files ("reload": no translation);
* microseconds per frequency point (best of ``--repeat``, one thread) of a
  1x1 selection and of the whole map, old and new, and whether old and new
  give bit-identical values.

Usage::

    OPENBLAS_NUM_THREADS=1 python benchmarks/selection.py            # the three models
    python benchmarks/selection.py --models los_mirror --points 20000 --repeat 5
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import e2esus  # noqa: E402
from e2esus.backends.compiled import DIRECTIONS, StructureEvaluator, build_evaluator  # noqa: E402

MODELS = ("los_mirror", "cella_chain", "aligo_quad")


def _timed(fn):
    t0 = time.perf_counter()
    out = fn()
    return out, time.perf_counter() - t0


def _per_point(ev, f, p, repeat):
    """Best wall time per point (microseconds) of ``ev(f, p)`` over ``repeat`` runs."""
    ev(f[:256], p)  # warm the sweep buffers
    best = np.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        ev(f, p)
        best = min(best, time.perf_counter() - t0)
    return 1e6 * best / f.size


def _same_bits(a, b):
    return a.shape == b.shape and np.array_equal(a.view(np.uint64), b.view(np.uint64))


def measure(name, points, repeat):
    """One model's numbers as a dict (seconds, and microseconds per point)."""
    model = e2esus.load_model(str(ROOT / "models" / f"{name}.toml"))
    asm = model.assembly.for_numerics()
    p = np.asarray(model.parameter_vector(), dtype=float)
    f = np.logspace(-1, np.log10(2000.0), points)
    o1, i1 = [asm.outputs[0]], [asm.inputs[0]]
    o2, i2 = [asm.outputs[-1]], [asm.inputs[-1]]
    row = {"model": name, "n": asm.T.rows, "outputs": len(asm.outputs), "inputs": len(asm.inputs)}
    with tempfile.TemporaryDirectory() as old, tempfile.TemporaryDirectory() as new:
        # old: one library per selection
        sel1, row["old first"] = _timed(lambda: build_evaluator(asm, cache_dir=old, outputs=o1, inputs=i1))
        _, row["old second"] = _timed(lambda: build_evaluator(asm, cache_dir=old, outputs=o2, inputs=i2))
        whole_old, row["old whole"] = _timed(lambda: build_evaluator(asm, cache_dir=old))
        _, row["old reload"] = _timed(lambda: build_evaluator(asm, cache_dir=old, outputs=o1, inputs=i1))
        # new: one direction alone, each in an empty cache
        for d in DIRECTIONS:
            with tempfile.TemporaryDirectory() as alone:
                _, row[f"new {d}"] = _timed(lambda d=d, alone=alone: StructureEvaluator(asm, cache_dir=alone)
                                            .prepare([d]))
        # new: the first selection builds both directions, later ones nothing
        st = StructureEvaluator(asm, cache_dir=new)
        one = st.select(o1, i1)
        _, row["new first"] = _timed(lambda: one(f[:1], p))
        row["new first builds"] = st.builds
        _, row["new second"] = _timed(lambda: st.select(o2, i2)(f[:1], p))
        whole = st.select()
        _, row["new whole"] = _timed(lambda: whole(f[:1], p))
        row["new later builds"] = st.builds - row["new first builds"]
        row["whole direction"] = whole.direction
        again, row["new reload"] = _timed(lambda: StructureEvaluator(asm, cache_dir=new).prepare())
        row["reload generated"] = again.generated
        # per point
        row["us old 1x1"] = _per_point(sel1, f, p, repeat)
        row["us new 1x1"] = _per_point(one, f, p, repeat)
        row["us old whole"] = _per_point(whole_old, f, p, repeat)
        row["us new whole"] = _per_point(whole, f, p, repeat)
        row["same 1x1"] = _same_bits(sel1(f, p), one(f, p))
        row["same whole"] = _same_bits(whole_old(f, p), whole(f, p))
    return row


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--models", nargs="+", default=list(MODELS), help="model names under models/")
    ap.add_argument("--points", type=int, default=20000, help="frequency points of the per-point timing")
    ap.add_argument("--repeat", type=int, default=5, help="timed runs per evaluator (best is kept)")
    args = ap.parse_args(argv)
    print(f"# {platform.machine()}, {os.cpu_count()} CPUs, Python {platform.python_version()}, "
          f"load average {os.getloadavg()[0]:.1f} at start")
    rows = [measure(m, args.points, args.repeat) for m in args.models]
    print(f"# load average {os.getloadavg()[0]:.1f} at the end")
    print()
    print("Build seconds, empty cache (reload: a new evaluator, libraries in the cache)")
    print()
    print("| model | n | out x in | old 1st 1x1 | old 2nd 1x1 | old whole | old reload "
          "| new forward | new transposed | new 1st 1x1 (both) | new 2nd 1x1 | new whole | new reload |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        print(f"| {r['model']} | {r['n']} | {r['outputs']} x {r['inputs']} "
              f"| {r['old first']:.2f} | {r['old second']:.2f} | {r['old whole']:.2f} | {r['old reload']:.2f} "
              f"| {r['new forward']:.2f} | {r['new transposed']:.2f} | {r['new first']:.2f} "
              f"| {r['new second']:.3f} | {r['new whole']:.3f} | {r['new reload']:.3f} |")
    print()
    for r in rows:
        print(f"* {r['model']}: new libraries compiled by the first selection {r['new first builds']}, "
              f"by the later ones {r['new later builds']}; reload generated {r['reload generated']} functions; "
              f"the whole map is solved {r['whole direction']}")
    print()
    print(f"Microseconds per point ({args.points} points 0.1 Hz - 2 kHz, best of {args.repeat}, one thread)")
    print()
    print("| model | old 1x1 | new 1x1 | old whole | new whole | bit-identical 1x1 | bit-identical whole |")
    print("|---|---|---|---|---|---|---|")
    for r in rows:
        print(f"| {r['model']} | {r['us old 1x1']:.3f} | {r['us new 1x1']:.3f} | {r['us old whole']:.3f} "
              f"| {r['us new whole']:.3f} | {r['same 1x1']} | {r['same whole']} |")


if __name__ == "__main__":
    main()
