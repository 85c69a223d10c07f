"""Cost of exact response sensitivities against the plain response sweep, measured in one run.

The nine-stage chain (``cella_chain``), ten parameters (masses, lengths, a wire diameter), the sweep
benchmark's selection (every stage's displacement from the suspension point), 1e4 frequencies, compiled
backend.  Both evaluators are built first; the sweeps are timed round-robin, best of ``--repeat``, so that a
change of the machine's load affects both alike.  Also the forward and the adjoint (reverse) elimination, and
the build times.

    OPENBLAS_NUM_THREADS=1 python benchmarks/sensitivity.py
"""

from __future__ import annotations

import argparse
import time

import numpy as np

import e2esus

PARAMS = ["m1", "m3", "m5", "m7", "m9", "l2", "l4", "l6", "l8", "d9"]


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--model", default="cella_chain")
    ap.add_argument("--points", type=int, default=10_000)
    ap.add_argument("--repeat", type=int, default=7)
    ap.add_argument("--input", default="top.x")
    args = ap.parse_args(argv)

    model = e2esus.load_model(args.model)
    f = np.geomspace(0.1, 2000.0, args.points)
    inputs = [args.input]
    rows = []
    t0 = time.perf_counter()
    model.frequency_response(f[:8], inputs=inputs)
    rows.append(("response", time.perf_counter() - t0, lambda: model.frequency_response(f, inputs=inputs)))
    for mode in ("auto", "forward", "reverse"):
        t0 = time.perf_counter()
        model.sensitivity(f[:8], PARAMS, inputs=inputs, mode=mode)
        rows.append((f"sensitivity, {len(PARAMS)} parameters, {mode}", time.perf_counter() - t0,
                     lambda mode=mode: model.sensitivity(f, PARAMS, inputs=inputs, mode=mode)))
    best = [np.inf] * len(rows)
    for _ in range(args.repeat):
        for i, (_, _, run) in enumerate(rows):
            t0 = time.perf_counter()
            run()
            best[i] = min(best[i], time.perf_counter() - t0)
    n_out = len(model.outputs)
    print(f"{args.model}: {n_out} outputs x 1 input, {args.points} frequencies, best of {args.repeat}")
    print(f"{'':44s} {'build s':>8s} {'us/point':>9s} {'ratio':>6s}")
    for (label, build, _), t in zip(rows, best):
        print(f"{label:44s} {build:8.1f} {t / args.points * 1e6:9.3f} {t / best[0]:6.2f}")
    H, dH = model.sensitivity(f, PARAMS, inputs=inputs, with_response=True)
    print(f"sensitivity's H vs the response: {np.max(np.abs(H - model.frequency_response(f, inputs=inputs))):.1e}"
          " (absolute, m/m)")


if __name__ == "__main__":
    main()
