"""The compiled backend, old design beside new, in one run: unrolled elimination vs the fixed kernel.

For each case (a model and a selection) both designs are built from an empty cache directory and
measured on the same frequencies:

* cold build (s): old = generate + compile + load of the unrolled design's libraries
  (``compiled.selection_evaluator`` of a small model, ``compiled.build_evaluator`` of the selection of a
  large one, which ``Model.frequency_response`` used before the kernel); new = the structure's
  entries library + the kernel (compiled once per machine; its own build is timed separately) +
  the selection's program;
* the libraries' size (MB; the new design's includes the kernel) and the largest child process so
  far (MB: the compiler's peak memory, a running maximum over the run);
* per point (us), one thread and two (the best of three sweeps after a first), and the largest difference from the numpy reference,
  normwise per frequency (``||H - H_np|| / ||H_np||``).

Usage::

    python benchmarks/kernel.py [--points 100000] [--cases quad,cella,cella_top,los,mirror]
"""

from __future__ import annotations

import argparse
import os
import resource
import sys
import tempfile
import time

import numpy as np


def _maxrss_children():
    return resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024.0


def _cases(m_of):
    def quad():
        m = m_of("aligo_quad_3d")
        num = m.assembly.for_numerics()
        return m, num, None, [i for i, n in enumerate(num.inputs) if n.startswith("susp")]

    def cella():
        m = m_of("cella_chain")
        return m, m.assembly.for_numerics(), None, None

    def cella_top():
        m = m_of("cella_chain")
        num = m.assembly.for_numerics()
        outs = [i for i, n in enumerate(num.outputs) if n.endswith(".x")][:9]
        return m, num, outs, [0]

    def los():
        m = m_of("los_mirror")
        return m, m.assembly.for_numerics(), None, None

    def mirror():
        m = m_of("mirror_two_loops")
        return m, m.assembly.for_numerics(), None, None

    return {"quad": quad, "cella": cella, "cella_top": cella_top, "los": los, "mirror": mirror}


def _err(H, R):
    num = np.linalg.norm((H - R).reshape(len(H), -1), axis=1)
    den = np.linalg.norm(R.reshape(len(R), -1), axis=1)
    return float(np.max(num / np.where(den > 0, den, 1.0)))


def _time(ev, f, pv, threads, repeat=3):
    """Best of ``repeat`` sweeps after a first one (which pays the page faults of the output array)."""
    ev(f, pv, threads=threads)
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        ev(f, pv, threads=threads)
        best = min(best, time.perf_counter() - t0)
    return best / len(f) * 1e6


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--points", type=int, default=100_000)
    ap.add_argument("--cases", default="quad,cella,cella_top,los,mirror")
    args = ap.parse_args(argv)

    from e2esus.backends import compiled as C
    from e2esus.backends.kernel import KernelStructure, kernel_library
    from e2esus.backends.numpy_backend import NumpyEvaluator
    from e2esus.modelfile import load_model

    print(f"machine: {os.cpu_count()} cores, python {sys.version.split()[0]}, "
          f"OPENBLAS_NUM_THREADS={os.environ.get('OPENBLAS_NUM_THREADS', '-')}")
    with tempfile.TemporaryDirectory() as kcache:
        t0 = time.perf_counter()
        kernel_library(cache_dir=kcache)
        print(f"kernel library (once per machine): {time.perf_counter() - t0:.1f} s")
    cases = _cases(load_model)
    f = np.geomspace(0.1, 1000.0, args.points)
    fn = f[:: max(1, len(f) // 200)]
    print("| case | design | cold build (s) | libraries (MB) | peak child (MB) | us/point 1 thread | 2 threads | max err vs numpy |")
    print("|---|---|---|---|---|---|---|---|")
    for name in args.cases.split(","):
        m, num, outs, ins = cases[name]()
        pv = np.asarray(m.parameter_vector(), dtype=float)
        ref = NumpyEvaluator(num)(fn, pv)
        ref = ref[:, outs if outs is not None else slice(None)][:, :, ins if ins is not None else slice(None)]
        # old: the selection evaluator of today's compiled backend
        with tempfile.TemporaryDirectory() as cache:
            t0 = time.perf_counter()
            if C.whole_map_cost(num) > C.WHOLE_MAP_LIMIT:     # today a large model routes to the kernel
                old = C.build_evaluator(num, "compiled", source=name, inputs=ins, outputs=outs, cache_dir=cache)
            else:
                old = C.selection_evaluator(num, "compiled", source=name, inputs=ins, outputs=outs, cache_dir=cache)
            old(fn[:8], pv)
            t_old = time.perf_counter() - t0
            size_old = sum(os.path.getsize(os.path.join(cache, p)) for p in os.listdir(cache) if p.endswith(".so"))
            rss_old = _maxrss_children()
            us_old = (_time(old, f, pv, 1), _time(old, f, pv, 2))
            e_old = _err(old(fn, pv), ref)
        # new: entries + kernel + program
        with tempfile.TemporaryDirectory() as cache:
            kernel_library(cache_dir=cache)           # the per-machine part, not counted
            t0 = time.perf_counter()
            ks = KernelStructure(num, source=name, cache_dir=cache)
            new = ks.evaluator(outs, ins)
            new(fn[:8], pv)
            t_new = time.perf_counter() - t0
            rss_new = _maxrss_children()
            size_new = sum(os.path.getsize(os.path.join(cache, p)) for p in os.listdir(cache) if p.endswith(".so"))
            us_new = (_time(new, f, pv, 1), _time(new, f, pv, 2))
            e_new = _err(new(fn, pv), ref)
        print(f"| {name} | old | {t_old:.1f} | {size_old / 1e6:.2f} | {rss_old:.0f} | {us_old[0]:.2f} | {us_old[1]:.2f} | "
              f"{e_old:.1e} |")
        print(f"| {name} | kernel ({new.program.n_ops} ops) | {t_new:.1f} | {size_new / 1e6:.2f} | {rss_new:.0f} | "
              f"{us_new[0]:.2f} | {us_new[1]:.2f} | {e_new:.1e} |", flush=True)


if __name__ == "__main__":
    main()
