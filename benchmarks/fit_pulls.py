"""Pull study and cost of fitting the 1-D quad to synthetic measurements: exact Jacobian against finite differences.

``aligo_quad`` with four parameters off their design values (``TRUE``) is "measured" at three
transfer functions (top-mass actuator to top mass and to test mass, suspension point to test
mass; ``--points`` log-spaced frequencies 0.2-6 Hz less those within 1.5 % of a resonance), each
point with complex Gaussian noise of the stated 1-sigma ``--rel`` x |H| in its real and imaginary
part (the coherence-style error of a transfer-function estimate).  Each of ``--sets`` data sets
(seeds 0, 1, ...) is fitted from the design values twice, with the same data and tolerances:
with the exact Jacobian of ``Model.sensitivity`` and with scipy's forward differences
(``jac="2-point"``, only ``Model.frequency_response`` called).  Printed: per parameter the mean
and standard deviation of the pulls ``(p_fit - p_true) / sigma_fit`` (expected 0 and 1 within
``1/sqrt(n)`` and ``1/sqrt(2n)``), the scatter of the fitted values over the mean stated sigma,
the mean chi2/dof, and the time per fit (model evaluations per fit, wall time) of both, with
their ratio measured in the same run.  The first fit of each kind (building the evaluators) is
timed separately.

Run:  OPENBLAS_NUM_THREADS=1 python benchmarks/fit_pulls.py [--sets 200] [--backend compiled]
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np

import e2esus
from e2esus.analysis.fit import Measurements, fit

#: the "measured" suspension: design values of aligo_quad changed by 0.3 to 0.9 %
TRUE = {"m_top": 22.3, "m_uim": 21.65, "l_top": 0.4185, "l_uim": 0.2755}
PAIRS = [("top_mass.x", "force_top.x"), ("test_mass.x", "force_top.x"), ("test_mass.x", "top.x")]


def truth(model, points, backend):
    """Frequencies (Hz) and ``{pair: H}`` of the true suspension."""
    f = np.geomspace(0.2, 6.0, points)
    modes = [m.frequency for p in (None, TRUE) for m in model.modes(0.05, 12.0, params=p, shapes=False)]
    f = f[np.all(np.abs(np.log(f[:, None] / np.array(modes)[None, :])) > np.log(1.015), axis=1)]
    outs = list(dict.fromkeys(o for o, _ in PAIRS))
    ins = list(dict.fromkeys(i for _, i in PAIRS))
    H = model.frequency_response(f, outs, ins, backend=backend, params=TRUE)
    return f, {(o, i): H[:, outs.index(o), ins.index(i)] for o, i in PAIRS}


def data_set(model, f, H, rel, seed):
    """One noisy data set (stated sigma = rel |H_true|)."""
    rng = np.random.default_rng(seed)
    F, O, I, V, S = [], [], [], [], []
    for (o, i), h in H.items():
        sig = rel * np.abs(h)
        F.append(f)
        V.append(h + sig * (rng.standard_normal(len(h)) + 1j * rng.standard_normal(len(h))))
        S.append(sig)
        O += [o] * len(f)
        I += [i] * len(f)
    return Measurements.from_arrays(np.concatenate(F), O, I, np.concatenate(V), sigma=np.concatenate(S),
                                    source=f"seed {seed}", model=model)


def study(model, sets, f, H, rel, backend, jac):
    """Fit every data set; return the fits and the wall time of each (s)."""
    fits, times = [], []
    for s in range(sets):
        d = data_set(model, f, H, rel, s)
        t0 = time.perf_counter()
        fits.append(fit(model, d, list(TRUE), backend=backend, jac=jac))
        times.append(time.perf_counter() - t0)
    return fits, np.array(times)


def report(label, fits, times, n):
    print(f"{label}: {sum(r.success for r in fits)}/{len(fits)} converged; per fit: "
          f"{np.mean([r.model_calls for r in fits]):.1f} model evaluations, {np.mean([r.nfev for r in fits]):.1f} "
          f"solver iterations, {np.mean(times) * 1e3:.1f} ms mean, {np.median(times) * 1e3:.1f} ms median; "
          f"mean chi2/dof {np.mean([r.reduced_chi2 for r in fits]):.4f} (dof {fits[0].dof})")
    print(f"  {'parameter':<8} {'true':>8} {'pull mean':>10} {'pull std':>9} {'scatter/sigma':>14} {'sigma/true':>11}")
    for k, v in TRUE.items():
        vals = np.array([r.values[k] for r in fits])
        sig = np.array([r.sigma[k] for r in fits])
        pulls = (vals - v) / sig
        print(f"  {k:<8} {v:8.5g} {pulls.mean():+10.3f} {pulls.std(ddof=1):9.3f} {vals.std(ddof=1) / sig.mean():14.3f} "
              f"{sig.mean() / v:11.2e}")
    print(f"  (statistical errors: pull mean {1 / math.sqrt(n):.3f}, pull std and scatter/sigma "
          f"{1 / math.sqrt(2 * (n - 1)):.3f})")


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sets", type=int, default=200, help="synthetic data sets (default 200)")
    ap.add_argument("--points", type=int, default=100, help="log-spaced frequencies per pair before the cuts")
    ap.add_argument("--rel", type=float, default=0.01, help="stated relative 1-sigma of the data (default 0.01)")
    ap.add_argument("--backend", default="compiled", choices=["compiled", "casadi"])
    args = ap.parse_args()
    model = e2esus.load_model("aligo_quad")
    f, H = truth(model, args.points, args.backend)
    print(f"aligo_quad, free {', '.join(TRUE)}; {len(PAIRS)} pairs x {len(f)} frequencies, sigma = "
          f"{args.rel:g} |H|; {args.sets} data sets; backend {args.backend}")
    warm = {}
    for jac in ("exact", "2-point"):
        t0 = time.perf_counter()
        fit(model, data_set(model, f, H, args.rel, 10**6), list(TRUE), backend=args.backend, jac=jac)
        warm[jac] = time.perf_counter() - t0
    print(f"first fit (evaluators built, or loaded from the cache): exact {warm['exact']:.1f} s, "
          f"2-point {warm['2-point']:.1f} s")
    exact, t_exact = study(model, args.sets, f, H, args.rel, args.backend, "exact")
    fd, t_fd = study(model, args.sets, f, H, args.rel, args.backend, "2-point")
    report("exact Jacobian (Model.sensitivity)", exact, t_exact, args.sets)
    report("finite differences (jac='2-point')", fd, t_fd, args.sets)
    diff = max(abs(a.values[k] - b.values[k]) / a.sigma[k] for a, b in zip(exact, fd) for k in TRUE)
    print(f"exact vs 2-point: largest difference of the fitted values {diff:.2e} sigma; time per fit ratio "
          f"2-point/exact {np.mean(t_fd) / np.mean(t_exact):.2f} (mean), {np.median(t_fd) / np.median(t_exact):.2f} "
          f"(median); model evaluations ratio "
          f"{np.mean([r.model_calls for r in fd]) / np.mean([r.model_calls for r in exact]):.2f}")


if __name__ == "__main__":
    main()
