"""The closed-loop roots found all at once (e2esus.analysis.closed_loop_pencil) on the platform models.

For each model and band: the compiled and the reference path's mode tables (lines, the largest relative
difference of the frequencies and of 1/Q over the lines matched in order), the largest ``Re s`` (stability),
the largest error estimate relative to ``|s|``, the number of closed-loop poles in the right half-plane by
the Nyquist criterion (:func:`e2esus.analysis.nyquist.nyquist_count` from 600 and from 1200 starting
points, independent of the mode finder), and the times.

Run: ``OPENBLAS_NUM_THREADS=1 python benchmarks/closed_loop_pencil.py [--cases NAME:FMAX ...]``.
"""

from __future__ import annotations

import argparse
import time

import e2esus
from e2esus.analysis.nyquist import nyquist_count
from e2esus.errors import E2esusError

CASES = ["aligo_quad_3d_on_platform:20", "active_platform:100", "active_platform:1000"]


def table(name, fmax, backend):
    m = e2esus.load_model(name)
    t0 = time.perf_counter()
    try:
        tab = m.modes(0.1, fmax, backend=backend, shapes=False)
    except E2esusError as exc:
        return None, time.perf_counter() - t0, str(exc).splitlines()[0]
    return tab, time.perf_counter() - t0, None


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", nargs="*", default=CASES, help="NAME:FMAX (the band from 0.1 Hz)")
    ap.add_argument("--nyquist", action="store_true", help="also the Nyquist count (a minute per model)")
    args = ap.parse_args(argv)
    print("| model | band [Hz] | lines | max df/f | max d(1/Q) | max Re s [rad/s] | max error/|s| | Nyquist RHP "
          "| compiled [s] | reference [s] |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for case in args.cases:
        name, fmax = case.split(":")
        fmax = float(fmax)
        a, ta, ea = table(name, fmax, "compiled")
        b, tb, eb = table(name, fmax, "numpy")
        nyq = ""
        if args.nyquist:
            # at two starting grids: a grid too coarse can miss a whole turn that no step shows
            # (the platform at 400 points: -2.004)
            nm = e2esus.load_model(name)
            nyq = " / ".join(f"{nyquist_count(nm, fmin=1e-6, fmax=1e4, points=p)['unstable']:.3f}"
                             for p in (600, 1200))
        if a is None or b is None:
            print(f"| {name} | 0.1-{fmax:g} | compiled: {ea or len(a)}; reference: {eb or len(b)} | | | | | {nyq} "
                  f"| {ta:.1f} | {tb:.1f} |", flush=True)
            continue
        if len(a) != len(b):
            print(f"| {name} | 0.1-{fmax:g} | {len(a)} against {len(b)} | | | | | {nyq} | {ta:.1f} | {tb:.1f} |",
                  flush=True)
            continue
        df = max((abs(x.frequency / y.frequency - 1) for x, y in zip(a, b)), default=0.0)
        dq = max((abs(-2 * x.s.real / abs(x.s) + 2 * y.s.real / abs(y.s)) for x, y in zip(a, b)), default=0.0)
        re = max(max(x.s.real for x in a), max(y.s.real for y in b))
        err = max(max(x.error / abs(x.s) for x in a), max(y.error / abs(y.s) for y in b))
        print(f"| {name} | 0.1-{fmax:g} | {len(a)} | {df:.1e} | {dq:.1e} | {re:.3g} | {err:.1e} | {nyq} "
              f"| {ta:.1f} | {tb:.1f} |", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
