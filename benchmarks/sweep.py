"""Frequency-sweep benchmark of the numeric backends.

Prints one row per backend: model, points, backend, build time (translation,
code generation and compilation into an empty cache), microseconds per
frequency point (best of ``--repeat`` runs), the speed-up over the numpy
reference measured in the same run, and the largest normwise relative
difference ``||H - H_numpy|| / ||H_numpy||`` over the sweep.

Every row evaluates the form ``Model.frequency_response`` evaluates,
``model.assembly.for_numerics()`` (the conditioned form); ``--joint-form``
adds a compiled row on the joint-form ``T`` of the note's eq. (33) for
comparison.

The numpy reference is the package's numpy backend (``sympy.lambdify`` with
shared sub-expressions, batched ``numpy.linalg.solve`` over chunks of 4096
frequencies) restricted to the requested input columns; the row
``numpy (all inputs)`` is the same backend computing every input column.

Usage::

    python benchmarks/sweep.py                      # nine-stage chain, 1e5 points
    python benchmarks/sweep.py --threads 2 --smith --embedding   # more rows
"""

from __future__ import annotations

import argparse
import platform
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import e2esus  # noqa: E402
from e2esus.backends.compiled import build_evaluator  # noqa: E402
from e2esus.backends.numpy_backend import NumpyEvaluator  # noqa: E402


def numpy_reference(asm, cols, chunk=4096):
    """The numpy backend restricted to the input columns ``cols``: ``(f, p) -> H``."""
    ev = NumpyEvaluator(asm, chunk=chunk)

    def run(f, values):
        H = np.empty((f.size, len(asm.outputs), len(cols)), dtype=complex)
        for a in range(0, f.size, chunk):
            sl = slice(a, min(a + chunk, f.size))
            M = ev.matrices(2j * np.pi * f[sl], values)
            X = np.linalg.solve(M["T"], M["A"][:, :, cols])
            H[sl] = M["C_R"] @ X + M["C_X"][:, :, cols]
        return H

    return ev, run


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--model", default=str(ROOT / "models" / "cella_chain.toml"))
    ap.add_argument("--points", type=int, default=100_000)
    ap.add_argument("--fmin", type=float, default=0.1)
    ap.add_argument("--fmax", type=float, default=2000.0)
    ap.add_argument("--input", action="append", default=None, help="input channel(s); default top.x")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--threads", type=int, default=1, help="also time the compiled backend with this many threads")
    ap.add_argument("--embedding", action="store_true",
                    help="also time the real block embedding solved with CasADi's Linsol 'qr'")
    ap.add_argument("--embedding-sx", action="store_true",
                    help="also time the real block embedding solved by casadi.solve on SX (builds for minutes)")
    ap.add_argument("--smith", action="store_true",
                    help="also time the compiled LU with Smith's algorithm for every pivot")
    ap.add_argument("--joint-form", action="store_true",
                    help="also time the compiled evaluator on the joint-form T (no conditioning)")
    args = ap.parse_args(argv)

    model = e2esus.load_model(args.model)
    asm = model.assembly.for_numerics()
    values = np.asarray(model.parameter_vector(), dtype=float)
    inputs = args.input or ["top.x"]
    cols = [asm.inputs.index(i) for i in inputs]
    f = np.logspace(np.log10(args.fmin), np.log10(args.fmax), args.points)
    name = Path(args.model).stem
    t0 = time.perf_counter()
    ev_np, run_np = numpy_reference(asm, cols)
    build_np = time.perf_counter() - t0
    # (label, build seconds, run callable); all rows are timed round-robin, best of --repeat,
    # so that a change of the machine's load affects every row alike
    runs = [("numpy", build_np, lambda: run_np(f, values)),
            ("numpy (all inputs)", build_np, lambda: ev_np(f, values))]

    variants = [("casadi VM", "casadi", "lu", 1, True, asm), ("compiled", "compiled", "lu", 1, True, asm)]
    if args.threads > 1:
        variants.append((f"compiled, {args.threads} threads", "compiled", "lu", args.threads, True, asm))
    if args.smith:
        variants.append(("compiled, Smith for every pivot", "compiled", "lu", 1, False, asm))
    if args.joint_form:
        variants.append(("compiled, joint-form T", "compiled", "lu", 1, True, model.assembly))
    if args.embedding:
        variants.append(("compiled, real embedding, Linsol qr", "compiled", "embed-qr", 1, True, asm))
    if args.embedding_sx:
        variants.append(("compiled, real embedding, SX solve", "compiled", "embed-sx", 1, True, asm))
    with tempfile.TemporaryDirectory() as cache:
        for label, backend, solver, threads, fast, form in variants:
            # an empty cache per row: the build time includes the compilation
            sub = Path(cache) / f"{solver}-{backend}-{threads}-{fast}-{id(form)}"
            t0 = time.perf_counter()
            ev = build_evaluator(form, backend, cache_dir=sub, inputs=inputs, solver=solver, source=args.model,
                                 fast_pivots=fast)
            build = time.perf_counter() - t0
            ev(f[:1000], values, threads=threads)  # warm up
            runs.append((label, build, (lambda ev=ev, th=threads: ev(f, values, threads=th))))
        t0 = time.perf_counter()
        build_evaluator(asm, "compiled", cache_dir=Path(cache) / f"lu-compiled-1-True-{id(asm)}", inputs=inputs)
        cached = time.perf_counter() - t0

    best = [np.inf] * len(runs)
    results = [None] * len(runs)
    for _ in range(args.repeat):
        for i, (_, _, run) in enumerate(runs):
            t0 = time.perf_counter()
            out = run()
            best[i] = min(best[i], time.perf_counter() - t0)
            results[i] = out
    H_np = results[0]
    t_np = best[0]
    rows = [(label, build, best[i], results[i] if label != "numpy (all inputs)" else None)
            for i, (label, build, _) in enumerate(runs)]

    print(f"# {platform.processor() or platform.machine()}, Python {platform.python_version()}, "
          f"{args.points} log points {args.fmin:g}-{args.fmax:g} Hz, inputs {', '.join(inputs)} "
          f"-> {len(asm.outputs)} outputs, best of {args.repeat}")
    head = f"| {'model':<12} | {'points':>7} | {'backend':<36} | {'build s':>7} | {'us/point':>8} | " \
           f"{'vs numpy':>8} | {'max rel diff':>12} |"
    print(head)
    print("|" + "|".join("-" * (len(c)) for c in head.split("|")[1:-1]) + "|")
    for label, build, t, H in rows:
        us = t / f.size * 1e6
        ratio = t_np / t
        if H is None:
            diff = "-"
        else:
            d = np.linalg.norm(H - H_np, axis=(1, 2)) / np.linalg.norm(H_np, axis=(1, 2))
            diff = f"{d.max():.1e}"
        print(f"| {name:<12} | {f.size:>7} | {label:<36} | {build:>7.2f} | {us:>8.3f} | {ratio:>7.1f}x | {diff:>12} |")
    print(f"# loading the cached compiled evaluator (translation + code generation + dlopen): {cached:.2f} s")


if __name__ == "__main__":
    main()
