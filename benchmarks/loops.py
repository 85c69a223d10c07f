"""Benchmark of feedback loops: a gain scan that never recompiles, and the closed loop's cost.

Measures, in one run, for the damped double pendulum (``double_pendulum_damped``) and, with
``--quad``, the damped 3-D quad (``aligo_quad_3d_damped``, its top-mass longitudinal loop):

* the first closed-loop sweep through the compiled backend (generate + compile + load, a fresh cache);
* a scan of ``--gains`` loop gains, each a sweep of ``--points`` frequencies: seconds, and the number
  of evaluators built and libraries compiled during the scan (both must be zero);
* per-point cost of the closed loop against the plant (loops open by their gains, same evaluator) and
  against the mechanical model without loop rows;
* the largest relative difference of the compiled closed loop from the numpy reference.

Usage::

    python benchmarks/loops.py [--gains 50] [--points 10000] [--quad]
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time

import numpy as np




def scan(model, loop, output, inp, gains, points, label):
    from e2esus.backends import compiled as C
    from e2esus.backends import library_cache

    f = np.geomspace(0.05, 100.0, points)
    gname = f"{loop}_gain"
    t0 = time.perf_counter()
    H0 = model.frequency_response(f, [output], [inp])
    t_first = time.perf_counter() - t0
    built = []
    orig_sel = C.selection_evaluator

    def count_sel(*a, **k):
        built.append(1)
        return orig_sel(*a, **k)

    compiles0 = library_cache.compiled_count()
    C.selection_evaluator = count_sel
    try:
        t0 = time.perf_counter()
        peaks = []
        for g in np.linspace(0.0, 2.0, gains) * model.parameter_values[gname]:
            H = model.frequency_response(f, [output], [inp], params={gname: g})
            peaks.append(float(np.max(np.abs(H))))
        t_scan = time.perf_counter() - t0
    finally:
        C.selection_evaluator = orig_sel
    compiled = [1] * (library_cache.compiled_count() - compiles0)
    ref = model.frequency_response(f[:: max(1, points // 200)], [output], [inp], backend="numpy")
    err = float(np.max(np.abs(H0[:: max(1, points // 200)] - ref) / np.abs(ref)))
    print(f"{label}: first compiled sweep {t_first:.1f} s; scan of {gains} gains x {points} points: "
          f"{t_scan:.2f} s ({t_scan / (gains * points) * 1e6:.2f} us/point), evaluators built during the scan: "
          f"{len(built)}, libraries compiled: {len(compiled)}; compiled vs numpy {err:.1e}; "
          f"peak |{output}/{inp}| from {peaks[0]:.3g} (open) to {peaks[-1]:.3g} (2x gain)")
    return t_scan / (gains * points)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--gains", type=int, default=50)
    ap.add_argument("--points", type=int, default=10_000)
    ap.add_argument("--quad", action="store_true", help="also the damped 3-D quad (a long compile)")
    args = ap.parse_args(argv)
    from e2esus.modelfile import load_model

    print(f"machine: {os.cpu_count()} cores, python {sys.version.split()[0]}")
    with tempfile.TemporaryDirectory() as tmp:
        os.environ["XDG_CACHE_HOME"] = os.path.join(tmp, "cache")      # a cold compile
        m = load_model("double_pendulum_damped")
        per = scan(m, "damp", "mass2.x", "top.x", args.gains, args.points, "damped double pendulum")
        f = np.geomspace(0.05, 100.0, args.points)
        plant = m.plant
        plant.frequency_response(f[:10], ["mass2.x"], ["top.x"])
        t0 = time.perf_counter()
        for _ in range(5):
            plant.frequency_response(f, ["mass2.x"], ["top.x"])
        per_plant = (time.perf_counter() - t0) / (5 * args.points)
        print(f"  closed loop {per * 1e6:.2f} us/point against the mechanical model's {per_plant * 1e6:.2f} "
              f"us/point: ratio {per / per_plant:.2f}")
        if args.quad:
            q = load_model("aligo_quad_3d_damped")
            scan(q, "damp_x", "tm.x", "sensor_noise.top_x", args.gains, args.points, "damped 3-D quad")


if __name__ == "__main__":
    main()
