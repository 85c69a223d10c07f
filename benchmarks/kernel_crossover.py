"""Where the fixed kernel overtakes the unrolled elimination: per-point time of both designs against model size.

Each case's whole map (every output from every input) is built both ways from an empty cache directory:
the unrolled design (``compiled.selection_evaluator`` with its size-dependent flags) and the kernel
(``KernelStructure(...).evaluator()``, entries point by point).  The x-axis is the whole map's cost that
the route compares with ``route.KERNEL_THRESHOLD`` (complex multiply-adds of the unrolled elimination per
point, ``compiled.whole_map_cost``).  Cases: wire-and-mass chains of 3 to ``--max-stages`` stages and
the shipped models.  Printed: a table (cost, build and us/point of both, their ratio); drawn:
``docs/img/kernel_crossover.png``.  The two designs of a case are timed alternately (best of
``--repeat``), so that a change of the machine's load affects both alike.

    OPENBLAS_NUM_THREADS=1 python benchmarks/kernel_crossover.py [--points 20000] [--max-stages 28]
"""

from __future__ import annotations

import argparse
import math
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
SHIPPED = ["double_pendulum", "triple_pendulum", "aligo_quad", "cella_chain", "los_mirror", "mirror_two_loops",
           "double_pendulum_3d", "aligo_quad_3d"]


def _chain(n):
    sys.path.insert(0, str(ROOT / "tests"))
    from chainmodels import CELLA_DIAMETERS_MM, CELLA_MASSES, chain_assembly

    asm, _ = chain_assembly(n)
    ms = [CELLA_MASSES[k % len(CELLA_MASSES)] for k in range(n)]
    ds = [CELLA_DIAMETERS_MM[k % len(CELLA_DIAMETERS_MM)] for k in range(n)]
    rhos = [8.0e3 * math.pi * (d * 1e-3 / 2) ** 2 for d in ds]
    return f"chain{n}", asm.for_numerics(), np.array(ms + [1.0] * n + rhos + [9.81, 0.1])


def _shipped(name):
    from e2esus.modelfile import load_model

    m = load_model(name)
    return name, m.assembly.for_numerics(), np.asarray(m.parameter_vector(), dtype=float)


def _best(ev, f, pv, repeat):
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        ev(f, pv)
        best = min(best, time.perf_counter() - t0)
    return best / len(f) * 1e6


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--points", type=int, default=20_000)
    ap.add_argument("--max-stages", type=int, default=28)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--plot", default=str(ROOT / "docs" / "img" / "kernel_crossover.png"))
    args = ap.parse_args(argv)

    from e2esus.backends import compiled as C
    from e2esus.backends.kernel import KernelStructure
    from e2esus.backends.route import KERNEL_THRESHOLD

    f = np.geomspace(0.1, 1000.0, args.points)
    cases = [lambda n=n: _chain(n) for n in (3, 6, 9, 14, 20, args.max_stages) if n <= args.max_stages]
    cases += [lambda n=n: _shipped(n) for n in SHIPPED]
    rows = []
    print("| case | whole-map cost | unrolled build (s) | kernel build (s) | unrolled us/pt | kernel us/pt | kernel / unrolled |")
    print("|---|---|---|---|---|---|---|")
    for make in cases:
        name, num, pv = make()
        cost = C.whole_map_cost(num)
        with tempfile.TemporaryDirectory() as cache:
            t0 = time.perf_counter()
            old = C.selection_evaluator(num, "compiled", source=name, cache_dir=cache)
            old(f[:8], pv)
            b_old = time.perf_counter() - t0
            t0 = time.perf_counter()
            new = KernelStructure(num, source=name, cache_dir=cache).evaluator()
            new(f[:8], pv)
            b_new = time.perf_counter() - t0
            old(f, pv)
            new(f, pv)
            u_old, u_new = float("inf"), float("inf")
            for _ in range(args.repeat):
                u_old = min(u_old, _best(old, f, pv, 1))
                u_new = min(u_new, _best(new, f, pv, 1))
        rows.append((name, cost, b_old, b_new, u_old, u_new))
        print(f"| {name} | {cost} | {b_old:.1f} | {b_new:.1f} | {u_old:.2f} | {u_new:.2f} | {u_new / u_old:.2f} |",
              flush=True)
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax, bx) = plt.subplots(1, 2, figsize=(11, 4.2), layout="constrained")
    cost = np.array([r[1] for r in rows], dtype=float)
    for k, (label, col) in enumerate((("unrolled", "C0"), ("kernel", "C3"))):
        ax.loglog(cost, [r[4 + k] for r in rows], "o", color=col, label=label)
        bx.loglog(cost, [r[2 + k] for r in rows], "o", color=col, label=label)
    for r in rows:
        ax.annotate(r[0], (r[1], r[5]), fontsize=7, xytext=(3, 3), textcoords="offset points")
    for a in (ax, bx):
        a.axvline(KERNEL_THRESHOLD, color="0.5", ls="--", lw=1, label=f"route.KERNEL_THRESHOLD = {KERNEL_THRESHOLD}")
        a.set_xlabel("whole-map cost (complex multiply-adds per point, unrolled)")
        a.grid(True, which="both", alpha=0.3)
        a.legend(fontsize=8)
    ax.set_ylabel("us per point, whole map, 1 thread")
    bx.set_ylabel("cold build (s)")
    ax.set_title("per-point time")
    bx.set_title("build time")
    Path(args.plot).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(args.plot, dpi=110)
    print(f"plot: {args.plot}")


if __name__ == "__main__":
    main()
