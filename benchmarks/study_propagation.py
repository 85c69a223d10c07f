"""Monte Carlo against first-order propagation: the double pendulum's modes under mass tolerances.

Both masses of ``double_pendulum`` are normal with a 1 % standard
deviation.  A study of ``--samples`` (default 1e4) samples on a local Dask
cluster gives the mean and standard deviation of the two pendulum mode
frequencies; the reference is the separate first-order propagation
``sigma_f^2 = sum_p (df/dp)^2 sigma_p^2`` with ``df/dp`` by central
differences of the mode finder at the nominal masses (and, for the mean,
``f(nominal)`` plus the second-order shift ``(1/2) sum_p f_pp sigma_p^2``,
also by differences).  The agreement is printed in units of the sampling
error: ``sigma_f / sqrt(N)`` for the mean, ``sigma_f / sqrt(2 (N - 1))`` for
the standard deviation.

Run: ``OPENBLAS_NUM_THREADS=1 python benchmarks/study_propagation.py``.
"""

from __future__ import annotations

import argparse
import math
import shutil
import tempfile
import time

import numpy as np

import e2esus
from e2esus.studies import parse_spec, read_results, run_study


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--samples", type=int, default=10_000)
    ap.add_argument("--workers", type=int, default=2)
    args = ap.parse_args()
    model = e2esus.load_model("double_pendulum")
    sig = {"m1": 0.01 * model.parameter_values["m1"], "m2": 0.01 * model.parameter_values["m2"]}
    spec = parse_spec({"study": {"samples": args.samples, "seed": 2026, "batch": 250},
                       "parameters": {k: {"distribution": "normal", "std": v} for k, v in sig.items()},
                       "quantity": [{"kind": "modes", "fmin": 0.1, "fmax": 5.0, "count": 2}]}, model)
    root = tempfile.mkdtemp(prefix="e2esus-prop-")
    try:
        t0 = time.perf_counter()
        res = run_study(model, spec, root, workers=args.workers)
        wall = time.perf_counter() - t0
        table = read_results(root)
    finally:
        shutil.rmtree(root, ignore_errors=True)
    n = table.num_rows
    status = table.column("status").to_pylist()
    print(f"{n} samples on {args.workers} workers in {wall:.1f} s ({n / wall:.1f} samples/s); "
          f"status: {dict((s, status.count(s)) for s in set(status))}; {res.manifest['state']}")
    f0 = model.modes(0.1, 5.0, shapes=False).frequencies
    var, shift = np.zeros(2), np.zeros(2)
    for k, s in sig.items():
        x = model.parameter_values[k]
        h = 1e-3 * x
        fp = model.modes(0.1, 5.0, params={k: x + h}, shapes=False).frequencies
        fm = model.modes(0.1, 5.0, params={k: x - h}, shapes=False).frequencies
        var += ((fp - fm) / (2 * h)) ** 2 * s ** 2
        shift += 0.5 * (fp - 2 * f0 + fm) / h ** 2 * s ** 2
    sd = np.sqrt(var)
    print(f"{'mode':>5} {'f0 Hz':>12} {'MC mean':>14} {'f0+shift':>14} {'dev/err':>8} "
          f"{'MC std':>11} {'1st order':>11} {'dev/err':>8}")
    worst = 0.0
    for j in range(2):
        v = np.asarray(table.column(f"modes.f{j + 1}"))
        m_err, s_err = sd[j] / math.sqrt(n), sd[j] / math.sqrt(2 * (n - 1))
        dm = (v.mean() - (f0[j] + shift[j])) / m_err
        ds = (v.std(ddof=1) - sd[j]) / s_err
        worst = max(worst, abs(dm), abs(ds))
        print(f"{j + 1:>5} {f0[j]:12.8f} {v.mean():14.10f} {f0[j] + shift[j]:14.10f} {dm:8.2f} "
              f"{v.std(ddof=1):11.4e} {sd[j]:11.4e} {ds:8.2f}")
        print(f"{'':>5} (first-order mean f0 alone: {(v.mean() - f0[j]) / m_err:+.2f} errors; "
              f"second-order shift {shift[j]:.2e} Hz)")
    print(f"largest deviation: {worst:.2f} sampling errors ({'OK' if worst < 4 else 'FAIL'}: within 4)")
    if worst >= 4:
        raise SystemExit(1)


if __name__ == "__main__":
    main()
