"""Every shipped model's mode table on the compiled path against the reference path, 0.1-1000 Hz.

For each model in ``e2esus models``: the number of lines, the multiplicities, the largest relative
difference of the frequencies and of the Q factors over the matched lines, the labels that differ, the
lines whose two roots differ by more than their error estimates, and both paths' times.  A model either path refuses (a band with too many wire modes, a search that does not
converge) is reported with its message.

Run: ``OPENBLAS_NUM_THREADS=1 python benchmarks/modes_paths.py [--fmax 1000] [--only NAME ...]``.
"""

from __future__ import annotations

import argparse
import math
import time

import e2esus
from e2esus.errors import E2esusError
from e2esus.modelfile import shipped_models


def table(model, fmax, backend):
    t0 = time.perf_counter()
    try:
        tab = model.modes(0.1, fmax, backend=backend)
    except E2esusError as exc:
        return None, time.perf_counter() - t0, str(exc).splitlines()[0]
    return tab, time.perf_counter() - t0, None


def compare(a, b):
    if len(a) != len(b) or [x.multiplicity for x in a] != [y.multiplicity for y in b]:
        return None
    df = max((abs(x.frequency / y.frequency - 1) for x, y in zip(a, b)), default=0.0)
    dq = max((abs(x.q / y.q - 1) for x, y in zip(a, b) if math.isfinite(x.q) and math.isfinite(y.q)), default=0.0)
    labels = sum(x.label != y.label for x, y in zip(a, b))
    # lines whose roots differ by more than the two roots' error estimates (and the rounding of s)
    outside = sum(abs(x.s - y.s) > x.error + y.error + 4e-16 * abs(x.s) for x, y in zip(a, b))
    return df, dq, labels, outside


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--fmax", type=float, default=1000.0)
    ap.add_argument("--only", nargs="*", default=None)
    ap.add_argument("--skip", nargs="*", default=(), help="models left out")
    args = ap.parse_args(argv)
    names = [n for n in (args.only or sorted(shipped_models())) if n not in args.skip]
    print("| model | lines | max df/f | max dQ/Q | labels differing | roots apart by more than their estimates "
          "| compiled [s] | reference [s] |")
    print("|---|---|---|---|---|---|---|---|")
    for name in names:
        m = e2esus.load_model(name)
        a, ta, ea = table(m, args.fmax, "compiled")
        b, tb, eb = table(e2esus.load_model(name), args.fmax, "numpy")
        if a is None or b is None:
            print(f"| {name} | compiled: {ea or len(a)}; reference: {eb or len(b)} | | | | | {ta:.2f} | {tb:.2f} |",
                  flush=True)
            continue
        c = compare(a, b)
        if c is None:
            print(f"| {name} | {len(a)} against {len(b)} (multiplicities {[x.multiplicity for x in a]} against "
                  f"{[y.multiplicity for y in b]}) | | | | | {ta:.2f} | {tb:.2f} |", flush=True)
            continue
        print(f"| {name} | {len(a)} | {c[0]:.1e} | {c[1]:.1e} | {c[2]} | {c[3]} | {ta:.2f} | {tb:.2f} |", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
